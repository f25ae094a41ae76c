// CSV rows of SignalSample / CounterSample (see sample_csv.h).
#include "lcm/sample_csv.h"

#include <array>
#include <cinttypes>
#include <cstdio>
#include <string>

namespace amb::lcm {
namespace {

// Builds the header and a row with the same sequence of calls, so the two cannot drift apart.
class Columns {
 public:
  explicit Columns(bool header) : header_(header) {}

  void integer(const char* name, int64_t value) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%" PRId64, value);
    cell(name, buf);
  }
  void boolean(const char* name, bool value) { cell(name, value ? "1" : "0"); }
  void real(const char* name, double value) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", value);  // NaN prints as "nan" or "-nan"
    cell(name, buf[0] == '-' && buf[1] == 'n' ? "nan" : buf);
  }
  template <size_t N>
  void reals(const char* name, const std::array<double, N>& values) {
    for (size_t i = 0; i < N; ++i) {
      const std::string element = std::string(name) + "[" + std::to_string(i) + "]";
      real(element.c_str(), values[i]);
    }
  }
  std::string text() const { return text_; }

 private:
  void cell(const char* name, const char* value) {
    if (!text_.empty()) text_ += ',';
    text_ += header_ ? name : value;
  }
  bool header_;
  std::string text_;
};

void signal_columns(Columns& c, const SignalSample& s) {
  c.integer("utime", utime_of_clock(s.clock));
  c.integer("cycle", s.clock);
  c.integer("sample", s.sample);
  c.real("time_s", time_s_of_clock(s.clock));
  c.reals("sensor_position_um", s.sensor_position_um);
  c.reals("sensor_position_pu", s.sensor_position_pu);
  c.reals("bearing_position_um", s.bearing_position_um);
  c.reals("bearing_position_pu", s.bearing_position_pu);
  c.reals("current_reference_a", s.current_reference_a);
  c.reals("coil_current_a", s.coil_current_a);
  c.reals("bearing_force_n", s.bearing_force_n);
  c.reals("disturbance_force_n", s.disturbance_force_n);
  c.reals("modal_weighting_x_um", s.modal_weighting_x_um);
  c.reals("modal_weighting_x_pu", s.modal_weighting_x_pu);
  c.reals("modal_weighting_y_um", s.modal_weighting_y_um);
  c.reals("modal_weighting_y_pu", s.modal_weighting_y_pu);
  c.boolean("has_float_controller", s.has_float_controller);
  c.reals("float_current_reference_a", s.float_current_reference_a);
}

void counter_columns(Columns& c, const CounterSample& s) {
  c.integer("utime", utime_of_clock(s.clock));
  c.integer("cycle", s.clock);
  c.integer("samples", s.samples);
  c.integer("compute_cycles", s.compute_clocks);
  c.integer("compute_cycles_max", s.compute_clocks_max);
  c.integer("adc_to_dac_latency_clocks", s.adc_to_dac_latency_clocks);
  c.integer("adc_to_dac_latency_max_clocks", s.adc_to_dac_latency_max_clocks);
  c.integer("overruns", s.overruns);
  c.integer("saturations", s.saturations);
  c.boolean("touchdown", s.touchdown);
  c.real("real_time_factor", s.real_time_factor);
  c.real("wall_time_s", s.wall_time_s);
}

}  // namespace

std::string signals_csv_header() {
  Columns c(true);
  signal_columns(c, SignalSample{});
  return c.text();
}

std::string signals_csv_row(const SignalSample& sample) {
  Columns c(false);
  signal_columns(c, sample);
  return c.text();
}

std::string counters_csv_header() {
  Columns c(true);
  counter_columns(c, CounterSample{});
  return c.text();
}

std::string counters_csv_row(const CounterSample& sample) {
  Columns c(false);
  counter_columns(c, sample);
  return c.text();
}

}  // namespace amb::lcm
