#include "bench/modal_damping.h"

#include <cmath>
#include <cstdio>

#include "plant/plant.h"

namespace amb::bench {

std::optional<bool> ModalDecay::all_decaying() const {
  if (modes.empty() || !measured) return std::nullopt;
  bool all = true;
  for (const ModeDecay& m : modes) {
    if (!m.decaying) return std::nullopt;
    all = all && *m.decaying;
  }
  return all;
}

std::string ModalDecay::not_decaying() const {
  std::string out;
  for (const ModeDecay& m : modes) {
    if (!m.decaying || *m.decaying) continue;
    char b[64];
    std::snprintf(b, sizeof b, "%s%c%d (x%.3f)", out.empty() ? "" : ", ", m.plane, m.mode, *m.ratio);
    out += b;
  }
  return out;
}

void ModalDecayTracker::init(const plant::Plant& p) {
  for (char plane : {'x', 'y'})
    for (int n = 1;; ++n) {
      const int k = p.flexible_mode_index(plane, n);
      if (k < 0) break;
      ModeDecay m;
      m.plane = plane;
      m.mode = n;
      modes_.push_back(m);
      index_.push_back(k);
    }
  sum_prev_.assign(modes_.size(), 0.0);
  sum_final_.assign(modes_.size(), 0.0);
  ready_ = true;
}

void ModalDecayTracker::on_sample(const plant::Plant& p, uint64_t clock, uint64_t final_start, uint64_t length,
                                  uint64_t event) {
  if (!ready_) init(p);
  if (length == 0 || clock <= event) return;
  const bool in_final = clock >= final_start;
  const bool in_prev = !in_final && final_start >= length && clock >= final_start - length;
  if (!in_final && !in_prev) return;
  std::vector<double>& sum = in_final ? sum_final_ : sum_prev_;
  const auto q = p.modal_coordinates();
  for (size_t i = 0; i < modes_.size(); ++i) {
    const double v = q(index_[i]);
    sum[i] += v * v;
  }
  ++(in_final ? n_final_ : n_prev_);
}

ModalDecay ModalDecayTracker::result(double window_s) const {
  ModalDecay d;
  d.window_s = window_s;
  d.samples_previous = n_prev_;
  d.samples_final = n_final_;
  d.modes = modes_;
  // Two windows of (nearly) the same length, or not measured: the final one holds the run's last
  // sample instant too, so it may have one sample more.
  d.measured = n_final_ > 0 && n_prev_ > 0 && n_prev_ + 1 >= n_final_;
  for (size_t i = 0; i < d.modes.size(); ++i) {
    ModeDecay& m = d.modes[i];
    if (!d.measured) continue;
    m.rms_previous_m = std::sqrt(sum_prev_[i] / static_cast<double>(n_prev_));
    m.rms_final_m = std::sqrt(sum_final_[i] / static_cast<double>(n_final_));
    if (m.rms_previous_m > 0.0 && std::isfinite(m.rms_final_m)) {
      m.ratio = m.rms_final_m / m.rms_previous_m;
      m.decaying = *m.ratio < 1.0;
    } else if (m.rms_previous_m == 0.0 && m.rms_final_m == 0.0) {
      m.ratio = std::nullopt;   // a mode at rest: nothing to decay
      m.decaying = true;
    } else {
      m.decaying = false;       // from rest to motion, or not finite
    }
  }
  return d;
}

nlohmann::ordered_json modal_decay_json(const ModalDecay& d) {
  using ojson = nlohmann::ordered_json;
  ojson j;
  j["window_s"] = d.window_s;
  j["samples_previous"] = d.samples_previous;
  j["samples_final"] = d.samples_final;
  const auto all = d.all_decaying();
  j["all_decaying"] = all ? ojson(*all) : ojson(nullptr);
  j["not_decaying"] = all ? ojson(d.not_decaying()) : ojson(nullptr);
  ojson modes = ojson::array();
  for (const ModeDecay& m : d.modes) {
    const bool measured = d.measured;
    modes.push_back({{"plane", std::string(1, m.plane)},
                     {"mode", m.mode},
                     {"rms_previous_um", measured ? ojson(m.rms_previous_m * 1e6) : ojson(nullptr)},
                     {"rms_final_um", measured ? ojson(m.rms_final_m * 1e6) : ojson(nullptr)},
                     {"ratio", m.ratio ? ojson(*m.ratio) : ojson(nullptr)},
                     {"decaying", m.decaying ? ojson(*m.decaying) : ojson(nullptr)}});
  }
  j["modes"] = modes;
  return j;
}

}  // namespace amb::bench
