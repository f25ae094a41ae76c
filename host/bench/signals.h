// The bench's per-sample signals: one amb::lcm::SignalSample (host/lcm/signals.h) filled from the
// scheduler's plant and controller at a sample instant. The CSV (--csv), the LCM messages
// (--lcm, --lcm-log) and the plots all come from these, so they agree bit for bit.
#pragma once

#include "bench/scheduler.h"
#include "lcm/signals.h"

namespace amb::bench {

// Sensor, bearing, current, force, disturbance and modal-weighting fields at the scheduler's
// current sample instant (the plant at that instant; the current reference the plant holds).
lcm::SignalSample signal_sample(const Scheduler& scheduler);
// Counters of the controller so far, with the wall-clock time since the run started.
lcm::CounterSample counter_sample(const Scheduler& scheduler, double wall_s);

}  // namespace amb::bench
