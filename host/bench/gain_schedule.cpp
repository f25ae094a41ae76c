#include "bench/gain_schedule.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bench/format.h"
#include "model/model_error.h"

namespace amb::bench {

void check_same_state_layout(const std::string& variant, const std::vector<DesignChoice>& designs,
                             const std::vector<std::vector<std::string>>& states,
                             const std::vector<std::vector<double>>& scales) {
  if (designs.empty() || states.size() != designs.size())
    throw std::logic_error("check_same_state_layout: one state list per design");
  const std::string problem = "the controller states cannot carry over a swap";
  const std::string fix = "every design of a variant must have the same states: rebuild with python -m gen build, "
                          "or run with --schedule off";
  const std::string file = "gain schedule";
  auto where = [&](size_t d) { return variant + " designed at " + fmt(designs[d].speed_rpm) + " rpm"; };
  const std::string ref = fmt(designs[0].speed_rpm) + " rpm design";
  for (size_t d = 1; d < designs.size(); ++d) {
    const auto& a = states[0];
    const auto& b = states[d];
    if (a.size() != b.size())
      throw model::ModelError(file, where(d), std::to_string(b.size()) + " states, the " + ref + " " +
                              std::to_string(a.size()) + ": " + problem, fix);
    for (size_t i = 0; i < a.size(); ++i)
      if (a[i] != b[i])
        throw model::ModelError(file, where(d), "state " + std::to_string(i) + " is " + b[i] + ", in the " + ref +
                                " " + a[i] + ": " + problem, fix);
    if (!scales.empty() && scales[d] != scales[0]) {
      size_t i = 0;
      while (i < std::min(scales[0].size(), scales[d].size()) && scales[0][i] == scales[d][i]) ++i;
      throw model::ModelError(file, where(d), "state " + std::to_string(i) +
                              " has another Q1.22 scale (bases.state_scale) than in the " + ref + ": " + problem, fix);
    }
  }
}

size_t GainScheduleRule::target(size_t active, double v) const {
  size_t t = active;
  while (t + 1 < speeds_rpm.size() && v > 0.5 * (speeds_rpm[t] + speeds_rpm[t + 1]) + hysteresis_rpm) ++t;
  while (t > 0 && v < 0.5 * (speeds_rpm[t - 1] + speeds_rpm[t]) - hysteresis_rpm) --t;
  return t;
}

GainScheduler::GainScheduler(GainScheduleRule rule, size_t initial, bool enabled, uint64_t words_per_stream)
    : rule_(std::move(rule)), initial_(initial), target_(initial), enabled_(enabled), words_(words_per_stream) {
  if (rule_.speeds_rpm.empty() || initial_ >= rule_.speeds_rpm.size())
    throw std::invalid_argument("GainScheduler: the start design must be one of the designs");
  if (!std::is_sorted(rule_.speeds_rpm.begin(), rule_.speeds_rpm.end()))
    throw std::invalid_argument("GainScheduler: the design speeds must ascend");
  if (!(rule_.hysteresis_rpm >= 0.0)) throw std::invalid_argument("GainScheduler: the hysteresis must be >= 0");
  if (words_ == 0) throw std::invalid_argument("GainScheduler: a stream has at least one word");
}

void GainScheduler::on_sample(const Scheduler& s, const SampleEvent& e) {
  if (!enabled_) return;
  if (!swaps_.empty() && swaps_.back().effect_clock > e.clock) return;  // one change at a time
  const double speed = s.plant().speed_rpm();
  const size_t to = rule_.target(target_, speed);
  if (to == target_) return;
  DesignSwap w;
  w.decision_clock = e.clock;
  w.speed_rpm = speed;
  w.from = target_;
  w.to = to;
  w.from_rpm = rule_.speeds_rpm[target_];
  w.to_rpm = rule_.speeds_rpm[to];
  w.first_clock = s.edges();
  w.words = words_;
  w.request_clock = w.first_clock + words_ - 1;
  w.effect_clock = (w.request_clock + kSampleClocks - 1) / kSampleClocks * kSampleClocks;
  target_ = to;
  swaps_.push_back(w);
  for (DesignFollower* f : followers_) f->schedule_design(w);
}

size_t GainScheduler::design_at(uint64_t clock) const {
  size_t d = initial_;
  for (const DesignSwap& w : swaps_)
    if (w.effect_clock <= clock) d = w.to;
  return d;
}

}  // namespace amb::bench
