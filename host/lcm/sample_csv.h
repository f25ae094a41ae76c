// CSV rows of the plain samples of host/lcm/signals.h, one column per LCM field.
//
// Column names are the LCM field names of amb.signals_t / amb.counters_t, array elements as
// `name[i]` (e.g. `sensor_position_um[0]`), in the order of the .lcm files; utime and time_s are
// derived from clock exactly as the publisher derives them. Doubles are printed with 17
// significant digits (%.17g: they read back bit for bit; NaN is `nan`), integers as integers,
// booleans as 0/1. No LCM header here: the bench may use this for its own CSV, and the publisher
// uses it to mirror what it published (tests/host_lcm/lcm_log_check.py compares a log with it).
#pragma once

#include <string>

#include "lcm/signals.h"

namespace amb::lcm {

std::string signals_csv_header();                       // no trailing newline
std::string signals_csv_row(const SignalSample& sample);  // no trailing newline
std::string counters_csv_header();
std::string counters_csv_row(const CounterSample& sample);

}  // namespace amb::lcm
