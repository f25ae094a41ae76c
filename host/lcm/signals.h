// Plain structs the bench fills and hands to amb::lcm::Publisher (host/lcm/publisher.h).
//
// This header includes no LCM header on purpose (Drake's habit): only host/lcm/publisher.cpp knows
// LCM; the rest of the code deals in these structs. Each struct mirrors one LCM type of package
// `amb` (host/lcm/types/*.lcm) field for field, with the same names, units and axis order:
//
//   SignalSample  <-> amb.signals_t   on channel AMB_SIGNALS
//   CounterSample <-> amb.counters_t  on channel AMB_COUNTERS
//
// Axis order of every 4-array: bearing A x, A y, B x, B y (bearing quantities) and sensor A x, A y,
// B x, B y (sensor quantities), as in host/plant/plant.h. Per-unit values use the bases of eq. (20)
// (air gap, maximum current, maximum force). A value the bench does not have is NaN (the default
// of every double here, so a forgotten field shows up as NaN in lcm-spy rather than as a plausible 0).
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "amb_contract.h"

namespace amb::lcm {

inline constexpr const char* kSignalsChannel = "AMB_SIGNALS";
inline constexpr const char* kCountersChannel = "AMB_COUNTERS";
// Default LCM URL (docs/live_monitoring.md); $LCM_DEFAULT_URL overrides it (see Publisher::default_url()).
// udpm sends UDP multicast: never use it on this machine outside a private network namespace.
inline constexpr const char* kDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";

// The two timestamps every message carries, both derived from the clock count (clock >= 0), so
// the LCM messages and the CSV mirror (host/lcm/sample_csv.h) agree bit for bit.
static_assert(contract::kClockHz % 1'000'000 == 0, "utime_of_clock counts whole clocks a microsecond");
inline int64_t utime_of_clock(int64_t clock) { return clock / static_cast<int64_t>(contract::kClockHz / 1'000'000); }  // us
inline double time_s_of_clock(int64_t clock) { return static_cast<double>(clock) / static_cast<double>(contract::kClockHz); }

namespace detail {
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using Nan4 = std::array<double, 4>;
inline constexpr Nan4 kNaN4 = {kNaN, kNaN, kNaN, kNaN};
}  // namespace detail

struct SignalSample {
  // Time. The publisher derives utime (floor(clock / 100) us) and time_s (clock x 10 ns) from clock.
  int64_t clock = 0;   // 100 MHz clock count since reset
  int64_t sample = 0;  // controller sample index k (Ts = 50 us)

  std::array<double, 4> sensor_position_um = detail::kNaN4;   // after the sensor filter
  std::array<double, 4> sensor_position_pu = detail::kNaN4;   // pu of the air gap
  std::array<double, 4> bearing_position_um = detail::kNaN4;
  std::array<double, 4> bearing_position_pu = detail::kNaN4;

  std::array<double, 4> current_reference_a = detail::kNaN4;  // DAC output per bearing axis, A
  std::array<double, 4> coil_current_a = detail::kNaN4;       // control current i_m (bias excluded), A
  std::array<double, 4> bearing_force_n = detail::kNaN4;      // magnetic force per axis, N
  std::array<double, 2> disturbance_force_n = {detail::kNaN, detail::kNaN};  // at bearing A: x, y, N

  // Modal weighting factors of flexible modes 1-4 (Figs. 5-7): the modal coordinate, i.e. the
  // mode's largest deformation (shapes scaled to max 1), per plane.
  std::array<double, 4> modal_weighting_x_um = detail::kNaN4;
  std::array<double, 4> modal_weighting_x_pu = detail::kNaN4;
  std::array<double, 4> modal_weighting_y_um = detail::kNaN4;
  std::array<double, 4> modal_weighting_y_pu = detail::kNaN4;

  bool has_float_controller = false;                               // float reference controller runs
  std::array<double, 4> float_current_reference_a = detail::kNaN4;  // its current references, A
};

struct CounterSample {
  int64_t clock = 0;    // 100 MHz clock count since reset
  int64_t samples = 0;  // controller samples taken so far

  int32_t compute_clocks = 0;                 // clocks of the controller's last MAC program run
  int32_t compute_clocks_max = 0;             // the largest so far
  int32_t adc_to_dac_latency_clocks = 0;      // last sample: ADC latch to DAC write, clocks
  int32_t adc_to_dac_latency_max_clocks = 0;  // the largest so far

  int64_t overruns = 0;     // samples whose program had not finished at the next tick
  int64_t saturations = 0;  // saturated write-backs (variables, DAC)
  bool touchdown = false;   // the rotor touched a retainer bearing since the start

  double real_time_factor = detail::kNaN;  // simulated s per wall-clock s so far
  double wall_time_s = detail::kNaN;       // wall-clock time since the run started, s
};

}  // namespace amb::lcm
