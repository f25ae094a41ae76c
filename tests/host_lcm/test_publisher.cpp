// GoogleTest of amb::lcm::Publisher (host/lcm): what arrives on memq://, decimation, LCM logs,
// bad URLs and rates. Never opens udpm:// (test_lcm_log.py does, inside a private network namespace).
#include <gtest/gtest.h>

#include <amb/counters_t.hpp>
#include <amb/signals_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "lcm/publisher.h"
#include "lcm/sample_csv.h"
#include "lcm/signals.h"

namespace {

using amb::lcm::CounterSample;
using amb::lcm::Decimator;
using amb::lcm::LcmError;
using amb::lcm::Publisher;
using amb::lcm::SignalSample;

constexpr int64_t kSampleClocks = static_cast<int64_t>(amb::contract::kSampleClocks);  // Ts = 50 us at 100 MHz

// Collects what arrives on a memq:// instance shared with the publisher.
struct Receiver {
  std::shared_ptr<::lcm::LCM> lcm = std::make_shared<::lcm::LCM>("memq://");
  std::vector<amb::signals_t> signals;
  std::vector<amb::counters_t> counters;

  Receiver() {
    lcm->subscribe(amb::lcm::kSignalsChannel, &Receiver::on_signals, this);
    lcm->subscribe(amb::lcm::kCountersChannel, &Receiver::on_counters, this);
  }
  void on_signals(const ::lcm::ReceiveBuffer*, const std::string&, const amb::signals_t* m) { signals.push_back(*m); }
  void on_counters(const ::lcm::ReceiveBuffer*, const std::string&, const amb::counters_t* m) {
    counters.push_back(*m);
  }
  // memq queues every publish; hand them all to the handlers.
  void drain() {
    while (lcm->handleTimeout(0) > 0) {
    }
  }
};

// Every field different, so a swapped or dropped field shows.
SignalSample distinct_signal_sample(int64_t clock) {
  SignalSample s;
  s.clock = clock;
  s.sample = clock / kSampleClocks;
  double v = 0.5;
  auto next = [&v] { return v += 1.25; };
  for (auto* a : {&s.sensor_position_um, &s.sensor_position_pu, &s.bearing_position_um, &s.bearing_position_pu,
                  &s.current_reference_a, &s.coil_current_a, &s.bearing_force_n, &s.modal_weighting_x_um,
                  &s.modal_weighting_x_pu, &s.modal_weighting_y_um, &s.modal_weighting_y_pu}) {
    for (double& x : *a) x = next();
  }
  s.disturbance_force_n = {next(), -next()};
  s.has_float_controller = true;
  s.float_current_reference_a = {next(), next(), std::numeric_limits<double>::quiet_NaN(), -0.0};
  return s;
}

CounterSample distinct_counter_sample(int64_t clock) {
  CounterSample c;
  c.clock = clock;
  c.samples = clock / kSampleClocks + 1;
  c.compute_clocks = 1007;
  c.compute_clocks_max = 1011;
  c.adc_to_dac_latency_clocks = 317;
  c.adc_to_dac_latency_max_clocks = 321;
  c.overruns = 3;
  c.saturations = 40000000000LL;  // beyond 32 bits
  c.touchdown = true;
  c.real_time_factor = 0.0625;
  c.wall_time_s = 12.5;
  return c;
}

// Bit-for-bit equality, NaN included.
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <size_t N>
void expect_same(const std::array<double, N>& sent, const double (&got)[N], const char* name) {
  for (size_t i = 0; i < N; ++i) {
    EXPECT_TRUE(same_bits(sent[i], got[i])) << name << "[" << i << "]: sent " << sent[i] << ", got " << got[i];
  }
}

// One-line message that names `url` and says what to do.
void expect_one_line_naming(const LcmError& e, const std::string& url, const std::string& fix) {
  const std::string what = e.what();
  std::printf("  LcmError for '%s': %s\n", url.c_str(), what.c_str());
  EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  EXPECT_NE(what.find(url), std::string::npos) << "message does not name the URL: " << what;
  EXPECT_NE(what.find(fix), std::string::npos) << "message does not say '" << fix << "': " << what;
}

std::string expect_lcm_error(const std::string& url) {
  try {
    Publisher publisher(url, 1000.0);
    ADD_FAILURE() << "no LcmError for '" << url << "'";
  } catch (const LcmError& e) {
    return e.what();
  }
  return {};
}

std::filesystem::path temp_dir() {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("amb_host_lcm_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// --------------------------------------------------------------------------------- memq://

TEST(Publisher, MemqDeliversEveryFieldOfBothMessages) {
  Receiver rx;
  Publisher publisher(rx.lcm, 1000.0);
  const int64_t clock = 123456789;  // not a whole microsecond: utime floors
  const SignalSample s = distinct_signal_sample(clock);
  const CounterSample c = distinct_counter_sample(clock);
  publisher.publish_now(s);
  publisher.publish_now(c);
  rx.drain();
  ASSERT_EQ(rx.signals.size(), 1u);
  ASSERT_EQ(rx.counters.size(), 1u);

  const amb::signals_t& m = rx.signals[0];
  EXPECT_EQ(m.utime, 1234567);  // floor(clock / 100) us
  EXPECT_EQ(m.cycle, clock);
  EXPECT_EQ(m.sample, s.sample);
  EXPECT_DOUBLE_EQ(m.time_s, 1.23456789);
  expect_same(s.sensor_position_um, m.sensor_position_um, "sensor_position_um");
  expect_same(s.sensor_position_pu, m.sensor_position_pu, "sensor_position_pu");
  expect_same(s.bearing_position_um, m.bearing_position_um, "bearing_position_um");
  expect_same(s.bearing_position_pu, m.bearing_position_pu, "bearing_position_pu");
  expect_same(s.current_reference_a, m.current_reference_a, "current_reference_a");
  expect_same(s.coil_current_a, m.coil_current_a, "coil_current_a");
  expect_same(s.bearing_force_n, m.bearing_force_n, "bearing_force_n");
  expect_same(s.disturbance_force_n, m.disturbance_force_n, "disturbance_force_n");
  expect_same(s.modal_weighting_x_um, m.modal_weighting_x_um, "modal_weighting_x_um");
  expect_same(s.modal_weighting_x_pu, m.modal_weighting_x_pu, "modal_weighting_x_pu");
  expect_same(s.modal_weighting_y_um, m.modal_weighting_y_um, "modal_weighting_y_um");
  expect_same(s.modal_weighting_y_pu, m.modal_weighting_y_pu, "modal_weighting_y_pu");
  EXPECT_EQ(m.has_float_controller, 1);
  expect_same(s.float_current_reference_a, m.float_current_reference_a, "float_current_reference_a");

  const amb::counters_t& n = rx.counters[0];
  EXPECT_EQ(n.utime, 1234567);
  EXPECT_EQ(n.cycle, clock);
  EXPECT_EQ(n.samples, c.samples);
  EXPECT_EQ(n.compute_cycles, 1007);
  EXPECT_EQ(n.compute_cycles_max, 1011);
  EXPECT_EQ(n.adc_to_dac_latency_clocks, 317);
  EXPECT_EQ(n.adc_to_dac_latency_max_clocks, 321);
  EXPECT_EQ(n.overruns, 3);
  EXPECT_EQ(n.saturations, 40000000000LL);
  EXPECT_EQ(n.touchdown, 1);
  EXPECT_EQ(n.real_time_factor, 0.0625);
  EXPECT_EQ(n.wall_time_s, 12.5);
  EXPECT_EQ(publisher.signals_published(), 1u);
  EXPECT_EQ(publisher.counters_published(), 1u);
}

TEST(Publisher, UnsetFieldsArriveAsNaNAndFalse) {
  Receiver rx;
  Publisher publisher(rx.lcm, 1000.0);
  publisher.publish_now(SignalSample{});
  rx.drain();
  ASSERT_EQ(rx.signals.size(), 1u);
  EXPECT_TRUE(std::isnan(rx.signals[0].sensor_position_um[0]));
  EXPECT_TRUE(std::isnan(rx.signals[0].modal_weighting_y_pu[3]));
  EXPECT_EQ(rx.signals[0].has_float_controller, 0);
}

// Published clocks for samples every kSampleClocks over `samples` samples at `rate_hz`.
std::vector<int64_t> published_clocks(double rate_hz, int64_t samples, bool counters = false) {
  Receiver rx;
  Publisher publisher(rx.lcm, counters ? 20000.0 : rate_hz, counters ? rate_hz : 0.0);
  int64_t returned_true = 0;
  for (int64_t k = 0; k < samples; ++k) {
    const bool sent = counters ? publisher.publish(distinct_counter_sample(k * kSampleClocks))
                               : publisher.publish(distinct_signal_sample(k * kSampleClocks));
    returned_true += sent ? 1 : 0;
  }
  rx.drain();
  std::vector<int64_t> clocks;
  if (counters) {
    for (const auto& m : rx.counters) clocks.push_back(m.cycle);
  } else {
    for (const auto& m : rx.signals) clocks.push_back(m.cycle);
  }
  EXPECT_EQ(returned_true, static_cast<int64_t>(clocks.size()));
  EXPECT_EQ(counters ? publisher.counters_published() : publisher.signals_published(), clocks.size());
  return clocks;
}

// Independent reference with integer arithmetic: first sample of each period of 1e8/rate clocks.
std::vector<int64_t> expected_clocks(int64_t rate_hz, int64_t samples) {
  std::vector<int64_t> clocks;
  std::set<int64_t> periods;
  for (int64_t k = 0; k < samples; ++k) {
    const int64_t clock = k * kSampleClocks;
    if (periods.insert(clock * rate_hz / 100000000).second) clocks.push_back(clock);
  }
  return clocks;
}

TEST(Decimation, OneKilohertzFromTwentyKilohertzSamples) {
  // 2000 samples = 0.1 s of simulated time at 1 kHz: one message every 20 samples, 100 in all.
  const auto clocks = published_clocks(1000.0, 2000);
  std::printf("  1 kHz of 20 kHz samples over 0.1 s: expected 100, got %zu\n", clocks.size());
  ASSERT_EQ(clocks.size(), 100u);
  for (size_t i = 0; i < clocks.size(); ++i) EXPECT_EQ(clocks[i], static_cast<int64_t>(i) * 100000);
}

TEST(Decimation, RatesThatDoNotDivideTheSampleRate) {
  for (int64_t rate : {1, 7, 300, 333, 6000, 19999}) {
    const auto clocks = published_clocks(static_cast<double>(rate), 4000);
    const auto expected = expected_clocks(rate, 4000);
    std::printf("  %lld Hz over 0.2 s: expected %zu, got %zu\n", static_cast<long long>(rate), expected.size(),
                clocks.size());
    EXPECT_EQ(clocks, expected) << rate << " Hz";
  }
}

TEST(Decimation, RateAboveTheSampleRatePublishesEverySample) {
  EXPECT_EQ(published_clocks(40000.0, 500).size(), 500u);
  EXPECT_EQ(published_clocks(1e8, 500).size(), 500u);
}

TEST(Decimation, CountersHaveTheirOwnRate) {
  const auto clocks = published_clocks(100.0, 2000, /*counters=*/true);
  std::printf("  counters at 100 Hz over 0.1 s: expected 10, got %zu\n", clocks.size());
  EXPECT_EQ(clocks, expected_clocks(100, 2000));
  EXPECT_EQ(clocks.size(), 10u);
}

TEST(Decimation, ResetStartsOverAndPublishNowDoesNotMoveIt) {
  Decimator d(1000.0);
  EXPECT_TRUE(d.due(0));
  EXPECT_FALSE(d.due(5000));
  EXPECT_FALSE(d.due(99999));
  EXPECT_TRUE(d.due(100000));
  EXPECT_TRUE(d.due(0));  // the bench was reset: clock went back
  EXPECT_FALSE(d.due(5000));
  d.reset();
  EXPECT_TRUE(d.due(5000));

  Receiver rx;
  Publisher publisher(rx.lcm, 1000.0);
  EXPECT_TRUE(publisher.publish(distinct_signal_sample(0)));
  publisher.publish_now(distinct_signal_sample(5000));
  EXPECT_FALSE(publisher.publish(distinct_signal_sample(10000)));
  EXPECT_TRUE(publisher.publish(distinct_signal_sample(100000)));
  rx.drain();
  ASSERT_EQ(rx.signals.size(), 3u);
  EXPECT_EQ(rx.signals[1].cycle, 5000);
}

// --------------------------------------------------------------------------------- file://

TEST(Publisher, FileUrlWritesAnLcmLogClosedOnDestruction) {
  const auto dir = temp_dir();
  const std::string path = (dir / "run.lcm").string();
  {
    Publisher publisher(Publisher::log_url(path), 1000.0, 100.0);
    EXPECT_EQ(publisher.url(), "file://" + path + "?mode=w");
    for (int64_t k = 0; k < 200; ++k) {
      publisher.publish(distinct_signal_sample(k * kSampleClocks));
      publisher.publish(distinct_counter_sample(k * kSampleClocks));
    }
  }  // destruction closes the log
  ::lcm::LogFile log(path, "r");
  ASSERT_TRUE(log.good());
  int signals = 0, counters = 0;
  for (const ::lcm::LogEvent* e = log.readNextEvent(); e; e = log.readNextEvent()) {
    if (e->channel == amb::lcm::kSignalsChannel) {
      amb::signals_t m;
      ASSERT_EQ(m.decode(e->data, 0, e->datalen), e->datalen);
      const SignalSample sent = distinct_signal_sample(m.cycle);
      EXPECT_EQ(m.cycle, signals * 100000);
      expect_same(sent.bearing_force_n, m.bearing_force_n, "bearing_force_n");
      ++signals;
    } else if (e->channel == amb::lcm::kCountersChannel) {
      amb::counters_t m;
      ASSERT_EQ(m.decode(e->data, 0, e->datalen), e->datalen);
      EXPECT_EQ(m.saturations, 40000000000LL);
      ++counters;
    } else {
      ADD_FAILURE() << "unexpected channel " << e->channel;
    }
  }
  // 200 samples = 10 ms: 10 signals (1 kHz), 1 counters (100 Hz).
  EXPECT_EQ(signals, 10);
  EXPECT_EQ(counters, 1);
  std::filesystem::remove_all(dir);
}

TEST(Publisher, CsvMirrorHasOneRowPerPublishedMessage) {
  const auto dir = temp_dir();
  Receiver rx;
  Publisher publisher(rx.lcm, 1000.0, 100.0);
  publisher.mirror_to_csv((dir / "s.csv").string(), (dir / "c.csv").string());
  for (int64_t k = 0; k < 200; ++k) {
    publisher.publish(distinct_signal_sample(k * kSampleClocks));
    publisher.publish(distinct_counter_sample(k * kSampleClocks));
  }
  publisher.close();
  EXPECT_FALSE(publisher.is_open());
  auto lines = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::vector<std::string> out;
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
  };
  const auto s = lines(dir / "s.csv");
  const auto c = lines(dir / "c.csv");
  ASSERT_EQ(s.size(), 11u);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(s[0], amb::lcm::signals_csv_header());
  EXPECT_EQ(s[1], amb::lcm::signals_csv_row(distinct_signal_sample(0)));
  EXPECT_EQ(s[10], amb::lcm::signals_csv_row(distinct_signal_sample(900000)));
  EXPECT_EQ(c[0], amb::lcm::counters_csv_header());
  // Header and row have the same number of cells: 4 + 11 x 4 + 2 + 1 + 4 = 55 signal columns.
  EXPECT_EQ(std::count(s[0].begin(), s[0].end(), ','), 54);
  EXPECT_EQ(std::count(s[1].begin(), s[1].end(), ','), 54);
  EXPECT_EQ(std::count(c[0].begin(), c[0].end(), ','), 11);
  EXPECT_NE(s[1].find(",nan,"), std::string::npos);  // the NaN float reference
  std::filesystem::remove_all(dir);
}

// --------------------------------------------------------------------------------- errors

TEST(Errors, BadUrlsThrowOneLineNamingTheUrlAndTheFix) {
  const std::string missing = "file:///nonexistent_amb_folder/run.lcm?mode=w";
  const struct {
    std::string url, fix;
  } cases[] = {
      {"foo", "--lcm-log FILE or memq://"},
      {"memq:/", "--lcm-log FILE or memq://"},
      {"bogus://x", "unknown provider 'bogus'"},
      {missing, "does not exist: create it or choose another --lcm-log FILE"},
      {"file://run.lcm", "add ?mode=w"},
      {"file://run.lcm?mode=r", "add ?mode=w"},
      {"file://?mode=w", "file://FILE?mode=w"},
      {"tcpq://127.0.0.1:1", "--lcm-log FILE or memq://"},  // no server there: LCM cannot connect
  };
  for (const auto& c : cases) {
    try {
      Publisher publisher(c.url, 1000.0);
      ADD_FAILURE() << "no LcmError for '" << c.url << "'";
    } catch (const LcmError& e) {
      expect_one_line_naming(e, c.url, c.fix);
    }
  }
  const std::string empty = expect_lcm_error("");
  EXPECT_NE(empty.find("no LCM URL given"), std::string::npos) << empty;
}

TEST(Errors, ControlCharactersInAUrlStayOnOneLine) {
  const std::string what = expect_lcm_error("fo\no");
  EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  EXPECT_NE(what.find("fo?o"), std::string::npos) << what;
}

TEST(Errors, BadRatesThrow) {
  for (double rate : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity(), 2e8}) {
    try {
      Publisher publisher("memq://", rate);
      ADD_FAILURE() << "no LcmError for rate " << rate;
    } catch (const LcmError& e) {
      const std::string what = e.what();
      std::printf("  LcmError for rate %g: %s\n", rate, what.c_str());
      EXPECT_NE(what.find("Hz of simulated time"), std::string::npos) << what;
    }
  }
  EXPECT_THROW(Publisher("memq://", 1000.0, -5.0), LcmError);
  EXPECT_THROW(Decimator(0.0), LcmError);
}

TEST(Errors, SharedInstanceMustBeOpenAndClosedPublisherRefuses) {
  EXPECT_THROW(Publisher(std::shared_ptr<::lcm::LCM>(), 1000.0), LcmError);
  EXPECT_THROW(Publisher(std::make_shared<::lcm::LCM>("bogus://x"), 1000.0), LcmError);

  Publisher publisher("memq://", 1000.0);
  publisher.close();
  publisher.close();  // idempotent
  EXPECT_THROW(publisher.publish_now(SignalSample{}), LcmError);

  Publisher moved_to = std::move(publisher);
  EXPECT_THROW(publisher.publish_now(CounterSample{}), LcmError);  // NOLINT(bugprone-use-after-move)
}

TEST(Errors, CsvMirrorInAMissingFolder) {
  Publisher publisher("memq://", 1000.0);
  try {
    publisher.mirror_to_csv("/nonexistent_amb_folder/s.csv", "");
    ADD_FAILURE() << "no LcmError";
  } catch (const LcmError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_amb_folder/s.csv"), std::string::npos) << e.what();
  }
}

TEST(Urls, DefaultAndLogUrls) {
  const char* saved = std::getenv("LCM_DEFAULT_URL");
  const std::string saved_value = saved ? saved : "";
  unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(Publisher::default_url(), "udpm://239.255.76.67:7667?ttl=0");
  setenv("LCM_DEFAULT_URL", "memq://", 1);
  EXPECT_EQ(Publisher::default_url(), "memq://");
  if (saved) {
    setenv("LCM_DEFAULT_URL", saved_value.c_str(), 1);
  } else {
    unsetenv("LCM_DEFAULT_URL");
  }
  EXPECT_EQ(Publisher::log_url("build/run.lcm"), "file://build/run.lcm?mode=w");
  EXPECT_THROW(Publisher::log_url(""), LcmError);
  EXPECT_THROW(Publisher::log_url("a?b.lcm"), LcmError);
}

}  // namespace
