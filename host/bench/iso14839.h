// The zones of ISO 14839 (rotating machinery on active magnetic bearings) the bench classifies
// by: part 3, the stability margin, from the peak of the input sensitivity a sweep measures
// (bench/sweep.h); part 2, the vibration, from the rotor's displacement at the bearings relative
// to the retainer clearance (the unbalance and run-up scenarios). docs/commissioning.md gives the
// sources of the limits.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "bench/scheduler.h"

namespace amb::bench {

// ISO 14839-3: zone boundaries A/B, B/C, C/D of the peak input sensitivity |S|max
// (3, 4, 5, i.e. 9.5, 12.0, 14.0 dB).
inline constexpr std::array<double, 3> kSensitivityZoneLimits = {3.0, 4.0, 5.0};
std::string sensitivity_zone(double peak_magnitude);
// ISO 14839-2: zone boundaries A/B, B/C, C/D of the rotor's displacement at a bearing as a
// fraction of the minimum retainer (auxiliary bearing) clearance.
inline constexpr std::array<double, 3> kVibrationZoneLimits = {0.3, 0.4, 0.5};
std::string vibration_zone(double displacement_over_clearance);

// The largest radial displacement |(x, y)| of the rotor at each bearing (A, B), at every plant
// step from `from_clock` on.
class BearingVibration final : public Extension {
 public:
  explicit BearingVibration(uint64_t from_clock) : from_clock_(from_clock) {}
  unsigned events() const override { return kPlantStep; }
  void on_plant_step(const Scheduler& s) override;
  uint64_t from_clock() const { return from_clock_; }
  // metres; NaN before the first step in the window
  double peak_m(int bearing) const { return peak_m_[static_cast<size_t>(bearing)]; }
  double peak_time_s(int bearing) const { return peak_time_s_[static_cast<size_t>(bearing)]; }
  bool measured() const { return measured_; }

 private:
  uint64_t from_clock_;
  bool measured_ = false;
  std::array<double, 2> peak_m_{0.0, 0.0}, peak_time_s_{0.0, 0.0};
};

}  // namespace amb::bench
