// Gain scheduling over speed at run time: while the rotor runs up (Scheduler::
// schedule_speed_ramp), the bench switches the controller to the design of config/controller.toml
// [schedule] that suits the speed, the way host software on a real FPGA would: it streams the next
// design's program image into the controller's SHADOW program bank through the BRAM's second port,
// one word a clock while the controller keeps running on its active bank, then requests the swap,
// which the HDL makes at the next sample boundary (hdl/amb_controller.sv; docs/hdl.md,
// "Program banks"). The controller's states (variable RAM) carry over: every design of a
// variant has the same state layout, which is checked before the run (a mismatch is refused).
//
// The rule (GainScheduleRule::target): with the design speeds s_0 < s_1 < ... and design i active,
// move to i + 1 once the speed is more than `hysteresis_rpm` above (s_i + s_{i+1}) / 2, to i - 1 once
// it is more than that below (s_{i-1} + s_i) / 2 (repeated, so a fast ramp can skip designs). One
// change at a time: a decision is made at a sample instant, and the next only after that change
// took effect.
//
// Timing (the same for every follower, so the HDL and the float controller change design at the
// same sample): decided at sample instant k (clock c = 5000 k), the stream's first word is written
// at the controller's next edge, `first` (= Scheduler::edges(), c - plant step + 1), and word n at
// edge first + n; the swap request rides on the last word's edge, `request` = first + words - 1.
// The HDL swaps at its next sample boundary, so the first sample on the new design is the one whose
// tick is the first tick at or after `request`: effect = ceil(request / 5000) * 5000. The HDL loop
// observes the bank every sample actually ran on and the run fails if that differs (a bench bug,
// never silently). The float loop and the float shadow switch their system at the effect tick,
// keeping their state vector.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bench/scheduler.h"
#include "model/controller_model.h"
#include "model/program_image.h"

namespace amb::bench {

// One controller design of the speed schedule; ModelBundle::designs(variant) lists them, ascending
// in speed (controller_schedule/schedule.json, or without it the one design of controller.json at
// 0 rpm).
using DesignChoice = model::ScheduledDesign;

// The host's copy of one design's HDL program image (<dir>/controller/<variant>/lanes<N>, from the
// bundle): what it streams into the shadow bank, lane by lane, AmbControllerModel::prog_depth() words each.
using ProgramImage = model::ControllerProgram;

// The controller states of every design must be the same, name for name and in the same Q1.22
// scale, for the states to carry over a swap: `states[i]` (of the program image or controller.json) and
// `scales[i]` (controller.json bases.state_scale, empty if not compared) of design i against design 0.
// Throws model::ModelError naming the design, the first differing state and the fix.
void check_same_state_layout(const std::string& variant, const std::vector<DesignChoice>& designs,
                             const std::vector<std::vector<std::string>>& states,
                             const std::vector<std::vector<double>>& scales);

struct GainScheduleRule {
  std::vector<double> speeds_rpm;  // ascending
  double hysteresis_rpm = 0.0;
  size_t target(size_t active, double speed_rpm) const;
};

// One change of design, as planned at the decision (every follower gets the same).
struct DesignSwap {
  uint64_t decision_clock = 0;     // the sample instant of the decision
  double speed_rpm = 0.0;          // the rotor speed there
  size_t from = 0, to = 0;         // design indices
  double from_rpm = 0.0, to_rpm = 0.0;
  uint64_t first_clock = 0;        // edge of the stream's first word
  uint64_t request_clock = 0;      // edge of its last word, with the swap request
  uint64_t effect_clock = 0;       // tick of the first sample on the new design
  uint64_t words = 0;              // words streamed
};

// Follows the schedule: the controller in the loop (HDL: streams the image and swaps; float:
// switches its system) or the float shadow.
class DesignFollower {
 public:
  virtual ~DesignFollower() = default;
  virtual void schedule_design(const DesignSwap& swap) = 0;
};

// The rotor speed (Scheduler: the plant's) at each sample instant -> decisions -> followers. With
// `enabled` false it only keeps the start design (and reports that). Add it before the followers'
// own sample extensions (the float shadow) and before the signal sink (its CSV columns).
class GainScheduler final : public Extension {
 public:
  GainScheduler(GainScheduleRule rule, size_t initial, bool enabled, uint64_t words_per_stream);
  void add_follower(DesignFollower& follower) { followers_.push_back(&follower); }
  unsigned events() const override { return kSample; }
  void on_sample(const Scheduler& s, const SampleEvent& e) override;

  const GainScheduleRule& rule() const { return rule_; }
  bool enabled() const { return enabled_; }
  size_t initial() const { return initial_; }
  uint64_t words_per_stream() const { return words_; }
  const std::vector<DesignSwap>& swaps() const { return swaps_; }
  // The design the sample at `clock` runs on (the latest swap with effect_clock <= clock).
  size_t design_at(uint64_t clock) const;
  double design_rpm_at(uint64_t clock) const { return rule_.speeds_rpm[design_at(clock)]; }

 private:
  GainScheduleRule rule_;
  size_t initial_ = 0, target_ = 0;  // target_: the design of the last decision
  bool enabled_ = false;
  uint64_t words_ = 0;
  std::vector<DesignSwap> swaps_;
  std::vector<DesignFollower*> followers_;
};

}  // namespace amb::bench
