// amb::lcm::Publisher (see publisher.h). The only translation unit of the project that includes
// LCM headers (besides tests/host_lcm, which checks what arrives).
#include "lcm/publisher.h"

#include <amb/counters_t.hpp>
#include <amb/signals_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <utility>
#include <vector>

#include "lcm/sample_csv.h"

namespace amb::lcm {
namespace {

// What every "cannot publish here" message ends with.
constexpr const char* kUseInstead = "use --lcm-log FILE or memq://";

// A URL in an error message stays on one line whatever it holds.
std::string printable(const std::string& text) {
  std::string out = text;
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  }
  return out;
}

std::string format_number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

struct ParsedUrl {
  std::string provider, target;
  std::vector<std::pair<std::string, std::string>> options;
  std::string option(const std::string& key) const {
    for (const auto& [k, v] : options) {
      if (k == key) return v;
    }
    return {};
  }
  bool has_option(const std::string& key) const {
    for (const auto& kv : options) {
      if (kv.first == key) return true;
    }
    return false;
  }
};

// LCM's URL form: provider://target?key=value&key=value (lcm_parse_url in LCM's lcm.c).
ParsedUrl parse_url(const std::string& url) {
  const std::string shown = "LCM URL '" + printable(url) + "'";
  if (url.empty()) {
    throw LcmError(std::string("no LCM URL given: pass one (memq://, file://FILE?mode=w or ") + kDefaultUrl +
                   "), or Publisher::default_url() for $LCM_DEFAULT_URL");
  }
  const size_t sep = url.find("://");
  if (sep == std::string::npos || sep == 0) {
    throw LcmError("'" + printable(url) + "' is not an LCM URL (provider://address?options); " + kUseInstead + ", or " +
                   kDefaultUrl + " with a multicast route");
  }
  ParsedUrl parsed;
  parsed.provider = url.substr(0, sep);
  const std::string rest = url.substr(sep + 3);
  const size_t query = rest.find('?');
  parsed.target = rest.substr(0, query);
  if (query != std::string::npos) {
    std::stringstream options(rest.substr(query + 1));
    std::string item;
    while (std::getline(options, item, '&')) {
      if (item.empty()) continue;
      const size_t eq = item.find('=');
      parsed.options.emplace_back(item.substr(0, eq), eq == std::string::npos ? "" : item.substr(eq + 1));
    }
  }
  static const char* const known[] = {"udpm", "mpudpm", "memq", "file", "tcpq"};
  bool is_known = false;
  for (const char* k : known) is_known = is_known || parsed.provider == k;
  if (!is_known) {
    throw LcmError(shown + ": unknown provider '" + printable(parsed.provider) +
                   "' (LCM knows udpm, mpudpm, memq, file, tcpq); " + kUseInstead);
  }
  return parsed;
}

// file:// checks LCM would only report on stderr as "Failed to open ...".
void check_log_target(const std::string& url, const ParsedUrl& parsed) {
  const std::string shown = "LCM URL '" + printable(url) + "'";
  if (parsed.target.empty()) {
    throw LcmError(shown + " names no file: use file://FILE?mode=w (--lcm-log FILE)");
  }
  const std::string mode = parsed.option("mode");
  if (mode != "w" && mode != "a") {
    throw LcmError(shown + (parsed.has_option("mode") ? " has mode '" + printable(mode) + "'" : " has no mode") +
                   ", which opens a log for reading: add ?mode=w to write one (what --lcm-log FILE does)");
  }
  const std::filesystem::path folder = std::filesystem::path(parsed.target).parent_path();
  std::error_code ec;
  if (!folder.empty() && !std::filesystem::is_directory(folder, ec)) {
    throw LcmError(shown + ": folder '" + printable(folder.string()) +
                   "' does not exist: create it or choose another --lcm-log FILE");
  }
}

void check_rate(double rate_hz, const char* what) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0 || rate_hz > static_cast<double>(contract::kClockHz)) {
    throw LcmError(std::string(what) + " must be a number of Hz of simulated time in (0, 1e8] (got " +
                   format_number(rate_hz) + "): e.g. 1000 for 1 kHz");
  }
}

template <size_t N>
void copy(const std::array<double, N>& from, double (&to)[N]) {
  for (size_t i = 0; i < N; ++i) to[i] = from[i];
}

amb::signals_t to_message(const SignalSample& s) {
  amb::signals_t m{};
  m.utime = utime_of_clock(s.clock);
  m.cycle = s.clock;
  m.sample = s.sample;
  m.time_s = time_s_of_clock(s.clock);
  copy(s.sensor_position_um, m.sensor_position_um);
  copy(s.sensor_position_pu, m.sensor_position_pu);
  copy(s.bearing_position_um, m.bearing_position_um);
  copy(s.bearing_position_pu, m.bearing_position_pu);
  copy(s.current_reference_a, m.current_reference_a);
  copy(s.coil_current_a, m.coil_current_a);
  copy(s.bearing_force_n, m.bearing_force_n);
  copy(s.disturbance_force_n, m.disturbance_force_n);
  copy(s.modal_weighting_x_um, m.modal_weighting_x_um);
  copy(s.modal_weighting_x_pu, m.modal_weighting_x_pu);
  copy(s.modal_weighting_y_um, m.modal_weighting_y_um);
  copy(s.modal_weighting_y_pu, m.modal_weighting_y_pu);
  m.has_float_controller = s.has_float_controller ? 1 : 0;
  copy(s.float_current_reference_a, m.float_current_reference_a);
  return m;
}

amb::counters_t to_message(const CounterSample& s) {
  amb::counters_t m{};
  m.utime = utime_of_clock(s.clock);
  m.cycle = s.clock;
  m.samples = s.samples;
  m.compute_cycles = s.compute_clocks;
  m.compute_cycles_max = s.compute_clocks_max;
  m.adc_to_dac_latency_clocks = s.adc_to_dac_latency_clocks;
  m.adc_to_dac_latency_max_clocks = s.adc_to_dac_latency_max_clocks;
  m.overruns = s.overruns;
  m.saturations = s.saturations;
  m.touchdown = s.touchdown ? 1 : 0;
  m.real_time_factor = s.real_time_factor;
  m.wall_time_s = s.wall_time_s;
  return m;
}

// One CSV mirror file.
class CsvMirror {
 public:
  CsvMirror() = default;
  CsvMirror(const CsvMirror&) = delete;
  CsvMirror& operator=(const CsvMirror&) = delete;
  ~CsvMirror() { close(); }

  void open(const std::string& path, const std::string& header) {
    close();
    if (path.empty()) return;
    file_ = std::fopen(path.c_str(), "w");
    if (!file_) {
      throw LcmError("cannot create CSV mirror '" + printable(path) +
                     "': check that its folder exists and is writable, or choose another file");
    }
    path_ = path;
    write(header);
  }
  void write(const std::string& line) {
    if (!file_) return;
    if (std::fputs(line.c_str(), file_) < 0 || std::fputc('\n', file_) == EOF) {
      throw LcmError("writing CSV mirror '" + printable(path_) + "' failed: check the disk space");
    }
  }
  void close() {
    if (file_) std::fclose(file_);
    file_ = nullptr;
  }

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
};

}  // namespace

// ---------------------------------------------------------------------------------- Decimator

Decimator::Decimator(double rate_hz) : rate_hz_(rate_hz) { check_rate(rate_hz, "LCM publish rate"); }

bool Decimator::due(int64_t clock) {
  // Period index floor(clock * rate / f_clk): exact for whole-Hz rates (the product of two integers
  // below 2^53 and one correctly rounded division); for other rates the boundary may move by one
  // clock, which decimation does not care about.
  const int64_t period =
      static_cast<int64_t>(std::floor(static_cast<double>(clock) * rate_hz_ / static_cast<double>(contract::kClockHz)));
  if (have_last_ && clock >= last_clock_ && period == last_period_) return false;
  have_last_ = true;
  last_clock_ = clock;
  last_period_ = period;
  return true;
}

// ---------------------------------------------------------------------------------- Publisher

struct Publisher::Impl {
  Impl(const std::string& url_in, double rate, double counters_rate)
      : url(url_in), signals_decimator(rate), counters_decimator(counters_rate) {}

  void require_open() const {
    if (!lcm) throw LcmError("LCM publisher for '" + printable(url) + "' is closed: create a new one");
  }
  template <class Message>
  void send(const char* channel, const Message& message) {
    require_open();
    // The bytes of the event as an LCM log holds it: a 28-byte header (sync word, event number,
    // timestamp, channel and data lengths), the channel name and the encoded message.
    event_bytes += 28 + std::strlen(channel) + static_cast<uint64_t>(message.getEncodedSize());
    if (lcm->publish(channel, &message) != 0) {
      throw LcmError("publishing on " + std::string(channel) + " to LCM URL '" + printable(url) +
                     "' failed: check the disk space (file://) or the network (udpm://), or " + kUseInstead);
    }
  }

  std::string url;
  Decimator signals_decimator, counters_decimator;
  std::shared_ptr<::lcm::LCM> lcm;
  CsvMirror signals_csv, counters_csv;
  uint64_t signals_published = 0, counters_published = 0;
  uint64_t event_bytes = 0;
};

Publisher::Publisher(const std::string& url, double rate_hz, double counters_rate_hz) {
  check_rate(rate_hz, "LCM publish rate");
  if (counters_rate_hz != 0.0) check_rate(counters_rate_hz, "LCM counters publish rate");
  const ParsedUrl parsed = parse_url(url);
  if (parsed.provider == "file") check_log_target(url, parsed);

  impl_ = std::make_unique<Impl>(url, rate_hz, counters_rate_hz == 0.0 ? rate_hz : counters_rate_hz);
  impl_->lcm = std::make_shared<::lcm::LCM>(url);
  if (!impl_->lcm->good()) {
    const std::string shown = "cannot open LCM URL '" + printable(url) + "'";
    if (parsed.provider == "udpm" || parsed.provider == "mpudpm") {
      throw LcmError(shown + " (no multicast route, or the socket failed): " + kUseInstead +
                     ", or add a multicast route (e.g. ip route add 239.0.0.0/8 dev lo)");
    }
    if (parsed.provider == "file") {
      throw LcmError(shown + " (the log file could not be created): check the folder's permissions or "
                             "choose another --lcm-log FILE");
    }
    throw LcmError(shown + ": check the address and options, or " + kUseInstead);
  }
}

Publisher::Publisher(std::shared_ptr<::lcm::LCM> instance, double rate_hz, double counters_rate_hz) {
  check_rate(rate_hz, "LCM publish rate");
  if (counters_rate_hz != 0.0) check_rate(counters_rate_hz, "LCM counters publish rate");
  if (!instance || !instance->good()) {
    throw LcmError("the shared LCM instance given to the publisher is null or not open: create it with a URL "
                   "that works (e.g. memq://), or pass the URL itself");
  }
  impl_ = std::make_unique<Impl>("(shared LCM instance)", rate_hz,
                                 counters_rate_hz == 0.0 ? rate_hz : counters_rate_hz);
  impl_->lcm = std::move(instance);
}

Publisher::~Publisher() { close(); }
Publisher::Publisher(Publisher&&) noexcept = default;
Publisher& Publisher::operator=(Publisher&&) noexcept = default;

bool Publisher::publish(const SignalSample& sample) {
  if (impl_ && !impl_->signals_decimator.due(sample.clock)) return false;
  publish_now(sample);
  return true;
}

bool Publisher::publish(const CounterSample& sample) {
  if (impl_ && !impl_->counters_decimator.due(sample.clock)) return false;
  publish_now(sample);
  return true;
}

void Publisher::publish_now(const SignalSample& sample) {
  if (!impl_) throw LcmError("LCM publisher was moved from: publish through the one it was moved to");
  impl_->send(kSignalsChannel, to_message(sample));
  impl_->signals_csv.write(signals_csv_row(sample));
  ++impl_->signals_published;
}

void Publisher::publish_now(const CounterSample& sample) {
  if (!impl_) throw LcmError("LCM publisher was moved from: publish through the one it was moved to");
  impl_->send(kCountersChannel, to_message(sample));
  impl_->counters_csv.write(counters_csv_row(sample));
  ++impl_->counters_published;
}

void Publisher::mirror_to_csv(const std::string& signals_csv, const std::string& counters_csv) {
  if (!impl_) throw LcmError("LCM publisher was moved from: mirror through the one it was moved to");
  impl_->signals_csv.open(signals_csv, signals_csv_header());
  impl_->counters_csv.open(counters_csv, counters_csv_header());
}

void Publisher::close() {
  if (!impl_) return;
  impl_->lcm.reset();  // last owner: lcm_destroy, the file provider closes (and so flushes) the log
  impl_->signals_csv.close();
  impl_->counters_csv.close();
}

bool Publisher::is_open() const { return impl_ && impl_->lcm; }

const std::string& Publisher::url() const {
  static const std::string none;
  return impl_ ? impl_->url : none;
}
double Publisher::rate_hz() const { return impl_ ? impl_->signals_decimator.rate_hz() : 0.0; }
double Publisher::counters_rate_hz() const { return impl_ ? impl_->counters_decimator.rate_hz() : 0.0; }
uint64_t Publisher::signals_published() const { return impl_ ? impl_->signals_published : 0; }
uint64_t Publisher::event_bytes() const { return impl_ ? impl_->event_bytes : 0; }
uint64_t Publisher::counters_published() const { return impl_ ? impl_->counters_published : 0; }

std::string Publisher::default_url() {
  const char* env = std::getenv("LCM_DEFAULT_URL");
  return env && *env ? std::string(env) : std::string(kDefaultUrl);
}

std::string Publisher::log_url(const std::string& path) {
  if (path.empty()) throw LcmError("--lcm-log needs a file name: e.g. --lcm-log build/run.lcm");
  if (path.find('?') != std::string::npos) {
    throw LcmError("--lcm-log '" + printable(path) + "' contains '?', which an LCM URL cannot carry: "
                   "choose another file name");
  }
  return "file://" + path + "?mode=w";
}

}  // namespace amb::lcm
