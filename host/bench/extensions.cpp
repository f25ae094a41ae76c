#include "bench/extensions.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <thread>

#include "bench/gain_schedule.h"
#include "bench/shadow.h"
#include "lcm/sample_csv.h"
#include "plant/plant.h"

namespace amb::bench {
namespace {
constexpr std::array<char, 2> kPlanes{'x', 'y'};
}  // namespace

void SignalSink::open_csv(const std::string& path) {
  csv_out_ = std::make_unique<OutputFile>("--csv", path);
  csv_ = csv_out_->open();
  csv_buffer_.resize(1 << 20);
  std::setvbuf(csv_, csv_buffer_.data(), _IOFBF, csv_buffer_.size());
  std::string header = lcm::signals_csv_header();
  if (schedule_) header += ",rotor_speed_rpm,controller_design_speed_rpm";
  for (size_t p = 0; p < kPlanes.size(); ++p)
    for (const char* unit : {"um", "pu"})
      for (int n = 4; n < 4 + modes_beyond_4_[p]; ++n)
        header += std::string(",modal_weighting_") + kPlanes[p] + "_" + unit + "[" + std::to_string(n) + "]";
  if (excitation_)
    for (const char* name : {"excitation_a", "dac_current_a"})
      for (int j = 0; j < kAxes; ++j) header += std::string(",") + name + "[" + std::to_string(j) + "]";
  if (words_)
    for (const char* name : {"adc_word", "dac_word"})
      for (int j = 0; j < kAxes; ++j) header += std::string(",") + name + "[" + std::to_string(j) + "]";
  std::fputs(header.c_str(), csv_);
  std::fputc('\n', csv_);
}

void SignalSink::use_bending_modes_beyond_4(const plant::Plant& plant) {
  for (size_t p = 0; p < kPlanes.size(); ++p)
    modes_beyond_4_[p] = std::max(0, static_cast<int>(plant.bending_mode_weighting_m(kPlanes[p]).size()) - 4);
}

void SignalSink::add_publisher(const std::string& url, double rate_hz) {
  publishers_.push_back(std::make_unique<lcm::Publisher>(url, rate_hz));
}

void SignalSink::keep_trajectory(uint64_t expected_samples) {
  keep_ = true;
  trajectory_.clock.reserve(expected_samples);
  trajectory_.sensor_pu.reserve(expected_samples);
}

void SignalSink::on_start(const Scheduler&) { start_ = std::chrono::steady_clock::now(); }

void SignalSink::on_sample(const Scheduler& s, const SampleEvent&) {
  lcm::SignalSample sample = signal_sample(s);
  if (shadow_ && shadow_->active()) {
    sample.has_float_controller = true;
    sample.float_current_reference_a = shadow_->current_reference_a();
  }
  if (csv_) {
    const std::string row = lcm::signals_csv_row(sample);
    std::fputs(row.c_str(), csv_);
    if (schedule_) std::fprintf(csv_, ",%.17g,%.17g", s.plant().speed_rpm(), schedule_->design_rpm_at(s.clock()));
    for (size_t p = 0; p < kPlanes.size(); ++p) {
      if (modes_beyond_4_[p] == 0) continue;
      const Eigen::VectorXd m = s.plant().bending_mode_weighting_m(kPlanes[p]);
      const Eigen::VectorXd pu = s.plant().bending_mode_weighting_pu(kPlanes[p]);
      for (int n = 4; n < 4 + modes_beyond_4_[p]; ++n) std::fprintf(csv_, ",%.17g", m(n) * 1e6);
      for (int n = 4; n < 4 + modes_beyond_4_[p]; ++n) std::fprintf(csv_, ",%.17g", pu(n));
    }
    if (excitation_) {
      for (double a : s.plant().current_excitation_a()) std::fprintf(csv_, ",%.17g", a);
      for (double a : s.plant().dac_current_a()) std::fprintf(csv_, ",%.17g", a);
    }
    if (words_) {
      for (int32_t w : s.plant().adc_words()) std::fprintf(csv_, ",%d", w);
      for (int32_t w : s.dac_words()) std::fprintf(csv_, ",%d", w);
    }
    std::fputc('\n', csv_);
    csv_out_->check();  // a failed write ends the run now (the buffer holds the rest)
  }
  if (!publishers_.empty()) {
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    last_counters_ = counter_sample(s, wall);
    for (auto& p : publishers_) {
      p->publish(sample);
      p->publish(last_counters_);
    }
  }
  if (keep_) {
    trajectory_.clock.push_back(s.clock());
    trajectory_.sensor_pu.push_back(sample.sensor_position_pu);
  }
  ++rows_;
}

void SignalSink::on_finish(const Scheduler& s) {
  if (!publishers_.empty()) {
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    last_counters_ = counter_sample(s, wall);
    for (auto& p : publishers_) p->publish_now(last_counters_);
  }
  close();
}

std::vector<std::pair<std::string, uint64_t>> SignalSink::published_bytes() const {
  std::vector<std::pair<std::string, uint64_t>> out;
  for (const auto& p : publishers_) out.emplace_back(p->url(), p->event_bytes());
  return out;
}

SignalSink::~SignalSink() {
  // Not closed: the run did not end (an exception); the CSV is not put in place.
  csv_ = nullptr;
  csv_out_.reset();
  for (auto& p : publishers_) p->close();
}

void SignalSink::close() {
  if (csv_out_) {
    csv_ = nullptr;
    std::unique_ptr<OutputFile> out = std::move(csv_out_);
    out->commit();  // throws OutputError; `out` then removes the temporary file
  }
  for (auto& p : publishers_) p->close();
}

namespace {
std::atomic<bool> g_interrupt{false};
}

void request_interrupt() { g_interrupt.store(true, std::memory_order_relaxed); }
bool interrupt_requested() { return g_interrupt.load(std::memory_order_relaxed); }

void InterruptCheck::on_sample(const Scheduler& s, const SampleEvent&) {
  if (interrupt_requested()) s.request_stop("interrupted (SIGINT)");
}

void RealtimePacer::on_start(const Scheduler& s) {
  start_ = std::chrono::steady_clock::now();
  start_sim_s_ = s.time_s();
  factor_ = std::numeric_limits<double>::quiet_NaN();
}

void RealtimePacer::on_sample(const Scheduler& s, const SampleEvent& e) {
  if (e.sample % 20 != 0) return;  // every 1 ms of simulated time
  const double sim_s = s.time_s() - start_sim_s_;
  const auto now = std::chrono::steady_clock::now();
  if (std::isnan(factor_) && sim_s >= kMeasureS) {
    const double wall_s = std::chrono::duration<double>(now - start_).count();
    factor_ = wall_s > 0.0 ? sim_s / wall_s : std::numeric_limits<double>::infinity();
    if (factor_ < kKeepUp && warn_ != nullptr) {
      std::fprintf(warn_,
                   "hil_bench: --realtime: this run cannot keep up with the wall clock: %.2fx real time "
                   "(%.3f s simulated in %.3f s); live views lag behind. Faster: --lanes 4, --skip-idle "
                   "(the default), --plant-method transition (docs/live_monitoring.md)\n",
                   factor_, sim_s, wall_s);
      std::fflush(warn_);
    }
  }
  const auto target = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(sim_s));
  if (now < target) std::this_thread::sleep_until(target);
}

void ProgressBar::on_start(const Scheduler& s) {
  start_ = last_draw_ = std::chrono::steady_clock::now();
  draw(s, 0.0);
}

void ProgressBar::on_sample(const Scheduler& s, const SampleEvent& e) {
  if (e.sample % 50 != 0) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  const double planned = static_cast<double>(s.planned_clocks());
  draw(s, planned > 0 ? static_cast<double>(s.clock()) / planned : 1.0);
}

void ProgressBar::on_finish(const Scheduler& s) {
  const double planned = static_cast<double>(s.planned_clocks());
  draw(s, planned > 0 ? static_cast<double>(s.clock()) / planned : 1.0);
  std::fputc('\n', stderr);
}

void ProgressBar::draw(const Scheduler& s, double fraction) {
  constexpr int kWidth = 30;
  fraction = std::min(1.0, std::max(0.0, fraction));
  const int filled = static_cast<int>(std::lround(fraction * kWidth));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = '\0';
  std::fprintf(stderr, "\r%s [%s] %3d%%  %.4f / %.4f s simulated  %.1f s wall", label_.c_str(), bar,
               static_cast<int>(std::lround(fraction * 100.0)), s.time_s(), seconds_of_clock(s.planned_clocks()), wall);
  std::fflush(stderr);
}

}  // namespace amb::bench
