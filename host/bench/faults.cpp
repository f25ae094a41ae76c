#include "bench/faults.h"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "plant/plant.h"

namespace amb::bench {

namespace {

constexpr double kWordsPerPu = 4194304.0;  // Q1.22 (24-bit words of the ADC and the DAC)
constexpr int64_t kWordMax = (int64_t{1} << 23) - 1, kWordMin = -(int64_t{1} << 23);

struct NamedKind {
  const char* name;
  FaultKind kind;
};
constexpr NamedKind kKinds[] = {{"sensor-stuck", FaultKind::kSensorStuck},
                                {"sensor-noise", FaultKind::kSensorNoise},
                                {"current-limit", FaultKind::kCurrentLimit},
                                {"amplifier-saturation", FaultKind::kAmplifierSaturation},
                                {"blade-loss", FaultKind::kBladeLoss}};

int64_t clamp_word(int64_t w) { return std::min(kWordMax, std::max(kWordMin, w)); }

}  // namespace

const std::vector<std::string>& fault_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const NamedKind& k : kKinds) n.emplace_back(k.name);
    return n;
  }();
  return names;
}

FaultKind fault_kind_of(const std::string& name) {
  for (const NamedKind& k : kKinds)
    if (name == k.name) return k.kind;
  std::string list;
  for (const std::string& n : fault_names()) list += (list.empty() ? "" : ", ") + n;
  throw std::invalid_argument("--fault " + name + ": no such fault (choose one of " + list + ")");
}

std::string fault_name(FaultKind kind) {
  for (const NamedKind& k : kKinds)
    if (kind == k.kind) return k.name;
  return "none";
}

double default_fault_value(FaultKind kind) {
  switch (kind) {
    case FaultKind::kSensorNoise: return 0.05;
    case FaultKind::kCurrentLimit: return 0.3;
    case FaultKind::kAmplifierSaturation: return 0.01;
    case FaultKind::kBladeLoss: return 0.3;
    default: return 0.0;
  }
}

// ---- FaultyController -------------------------------------------------------------------------

FaultyController::FaultyController(LoopController& inner, const FaultSpec& fault, uint64_t seed)
    : inner_(inner), fault_(fault), onset_clock_(sample_clock_at_or_after(fault.time_s)),
      rng_(seed ^ 0xfa017fa017fa017ULL) {}

double FaultyController::normal() {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  auto next = [this] {  // splitmix64, 53 bits into (0, 1)
    uint64_t z = (rng_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) / 9007199254740992.0;
  };
  const double r = std::sqrt(-2.0 * std::log(next())), a = 2.0 * M_PI * next();
  spare_ = r * std::sin(a);
  have_spare_ = true;
  return r * std::cos(a);
}

void FaultyController::set_adc_words(const plant::Words& words) {
  const uint64_t clock = next_sample_clock_;
  next_sample_clock_ += kSampleClocks;
  plant::Words w = words;
  if (clock >= onset_clock_) {
    const auto j = static_cast<size_t>(fault_.axis);
    if (fault_.kind == FaultKind::kSensorStuck) {
      if (!stuck_latched_) {
        stuck_word_ = words[j];
        stuck_latched_ = true;
      }
      w[j] = stuck_word_;
      ++altered_samples_;
    } else if (fault_.kind == FaultKind::kSensorNoise) {
      w[j] = static_cast<int32_t>(
          clamp_word(w[j] + static_cast<int64_t>(std::llround(normal() * fault_.value * kWordsPerPu))));
      ++altered_samples_;
    }
  }
  inner_.set_adc_words(w);
}

void FaultyController::run(uint64_t clocks, std::vector<DacWrite>& writes) {
  const size_t first = writes.size();
  inner_.run(clocks, writes);
  for (size_t i = first; i < writes.size(); ++i) {
    DacWrite& d = writes[i];
    const auto j = static_cast<size_t>(d.channel);
    int64_t word = d.word;
    if (d.clock >= onset_clock_) {
      if (fault_.kind == FaultKind::kCurrentLimit) {
        const auto limit = static_cast<int64_t>(std::llround(fault_.value * kWordsPerPu));
        word = std::min(limit, std::max(-limit, word));
      } else if (fault_.kind == FaultKind::kAmplifierSaturation) {
        const auto slew = static_cast<int64_t>(std::llround(fault_.value * kWordsPerPu));
        word = std::min(last_word_[j] + slew, std::max(last_word_[j] - slew, word));
      }
    }
    if (word != d.word) {
      ++altered_writes_;
      d.word = word;
      d.pu = static_cast<double>(word) / kWordsPerPu;
    }
    last_word_[j] = word;
  }
}

// ---- BladeLoss --------------------------------------------------------------------------------

BladeLoss::BladeLoss(plant::Plant& plant, const FaultSpec& fault, double force_base_n)
    : plant_(plant), onset_clock_(sample_clock_at_or_after(fault.time_s)), force_n_(fault.value * force_base_n) {}

void BladeLoss::on_sample(const Scheduler& s, const SampleEvent& e) {
  if (e.clock < onset_clock_) return;
  // The blade leaves at angle 0 at the onset; the force turns with the rotor from there.
  if (started_) angle_rad_ += plant_.speed_rpm() * (2.0 * M_PI / 60.0) * seconds_of_clock(e.clock - last_clock_);
  started_ = true;
  last_clock_ = e.clock;
  plant_.set_disturbance_n(s.disturbance_x_n() + force_n_ * std::cos(angle_rad_),
                           s.disturbance_y_n() + force_n_ * std::sin(angle_rad_));
}

// ---- FaultMonitor -----------------------------------------------------------------------------

void FaultMonitor::on_plant_step(const Scheduler& s) {
  if (touched_ || s.clock() < onset_clock_) return;
  const plant::TouchdownState& t = s.plant().touchdown();
  if (t.in_contact[0] || t.in_contact[1]) {
    touched_ = true;
    touch_s_ = s.time_s();
  }
}

void FaultMonitor::on_sample(const Scheduler& s, const SampleEvent& e) {
  if (e.clock < onset_clock_) return;
  const plant::Axes& x = s.plant().sensor_displacement_m();
  const double base = s.model().position_base_m;
  double dev = 0.0;
  for (size_t j = 0; j < kAxes; ++j) {
    const double d = std::fabs(x[j] / base - s.reference_pu()[j]);
    dev = std::isfinite(d) ? std::max(dev, d) : INFINITY;
  }
  max_dev_ = std::max(max_dev_, dev);
  const bool outside = !(dev <= band_pu_);
  if (!sampled_ || (outside_ && !outside)) back_in_s_ = e.time_s;
  outside_ = outside;
  sampled_ = true;
}

FaultOutcome FaultMonitor::outcome() const {
  FaultOutcome o;
  o.onset_s = seconds_of_clock(onset_clock_);
  o.max_deviation_pu = max_dev_;
  if (touched_) {
    o.outcome = "touchdown";
    o.outcome_time_s = touch_s_;
  } else if (sampled_ && !outside_) {
    o.outcome = "recovered";
    o.outcome_time_s = back_in_s_;
  } else {
    o.outcome = "not recovered";
    o.outcome_time_s = NAN;
  }
  return o;
}

// ---- OverrunWatch -----------------------------------------------------------------------------

void OverrunWatch::on_sample(const Scheduler& s, const SampleEvent& e) {
  if (seen_ || s.counters().overruns == 0) return;
  seen_ = true;
  first_s_ = e.time_s;  // the overrun happened in the sample period before this instant
  if (stop_) {
    char b[160];
    std::snprintf(b, sizeof b, "controller overrun before %.6g s (--on-overrun stop)", e.time_s);
    s.request_stop(b);
  }
}

long peak_rss_kb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

}  // namespace amb::bench
