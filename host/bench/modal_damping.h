// Whether each bending mode is still decaying at the end of a run (docs/modal_damping.md).
//
// The report's `stable` judges the sensor positions only, and a bending mode the sensors barely
// see (the 2nd: -0.07 of its largest deformation at the sensors) can ring or grow inside that
// band. This tracker compares, for every flexible mode of the plant (both planes, every mode the
// model has: 1-4 of plant.json, more with --plant full), the rms of its modal coordinate (the
// modal weighting factor, m) over the final window with the rms over the window of the same
// length just before it (the final one also holds the run's last sample instant), both after the
// event:
//
//   ratio = rms(final window) / rms(previous window); decaying = ratio < 1
//
// A mode driven by the noise at its floor has ratio ~ 1 and is reported as not decaying (it is
// not: it holds its level); the frequency and damping of each mode are identified from the CSV by
// scripts/modal_damping.py. Not measured (no sample in a window): ratio and decaying are empty
// (null in the report).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace amb::plant {
class Plant;
}

namespace amb::bench {

struct ModeDecay {
  char plane = 'x';
  int mode = 0;                       // bending mode number in its plane, 1-based
  double rms_previous_m = 0.0, rms_final_m = 0.0;
  std::optional<double> ratio;        // rms_final / rms_previous
  std::optional<bool> decaying;       // ratio < 1
};

struct ModalDecay {
  double window_s = 0.0;              // length of each of the two windows
  uint64_t samples_previous = 0, samples_final = 0;
  bool measured = false;               // both windows after the event and of about the same length
  std::vector<ModeDecay> modes;
  // Every mode decaying; empty when not measured.
  std::optional<bool> all_decaying() const;
  // "x2 (x1.12), y2 (x1.03)": the modes not decaying with their ratios; "" when none.
  std::string not_decaying() const;
};

// Fed at every sample instant by the metrics (bench/metrics.h) with the window boundaries.
class ModalDecayTracker {
 public:
  // final_start: first clock of the final window; length: its clocks; event: the event's clock.
  void on_sample(const plant::Plant& p, uint64_t clock, uint64_t final_start, uint64_t length, uint64_t event);
  ModalDecay result(double window_s) const;

 private:
  void init(const plant::Plant& p);
  std::vector<ModeDecay> modes_;
  std::vector<int> index_;            // into the plant's modal coordinates
  std::vector<double> sum_prev_, sum_final_;
  uint64_t n_prev_ = 0, n_final_ = 0;
  bool ready_ = false;
};

nlohmann::ordered_json modal_decay_json(const ModalDecay& d);

}  // namespace amb::bench
