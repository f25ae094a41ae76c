// The Verilated controller HDL (hdl/amb_controller.sv through verilator/amb_controller_model.h) as
// the controller in the loop. Only the scheduler drives it.
//
// Bench cycles: the wrapper counts rising edges since its construction (reset and program loading
// included); enable() records that count, so that the edge after it, the first tick, is bench
// cycle 0 and every DAC write is reported at its bench cycle.
#pragma once

#include <memory>
#include <string>

#include "amb_controller_model.h"
#include "bench/scheduler.h"

namespace amb::bench {

struct HdlLoopOptions {
  std::string model_dir;           // build/model: controller/<variant>/lanes1, interp/
  std::string controller_dir;      // the design's folder (controller/<variant>/lanes<N>); "" = model_dir
  std::string variant;             // controller.json variant
  bool compensation = false;       // inverse nonlinearity (compensated variants only)
  verilated::Interpolator interpolator = verilated::Interpolator::kSumOfAreas;
  std::string fst_path;            // non-empty: FST trace of every clock
  bool skip_idle = false;          // advance_fast: skip the evaluation of idle clocks (same bits)
  int lanes = verilated::AmbControllerModel::kLanes;  // MAC lanes (1, or 4 with the sum of areas)
};

class HdlLoop final : public LoopController {
 public:
  // Loads the program image; throws std::runtime_error (one line, naming the file) when it is
  // missing or does not fit the Verilated model.
  explicit HdlLoop(const HdlLoopOptions& options);

  std::string implementation() const override { return "hdl"; }
  std::string variant() const override { return options_.variant; }
  bool compensation() const override { return options_.compensation; }
  bool quantised_dac() const override { return true; }
  void set_adc_words(const plant::Words& words) override;
  void set_reference_pu(int axis, double pu) override;
  void enable() override;
  void run(uint64_t clocks, std::vector<DacWrite>& writes) override;
  LoopCounters counters() const override;

  static std::string image_dir(const std::string& model_dir, const std::string& variant,
                               int lanes = verilated::AmbControllerModel::kLanes);
  verilated::AmbControllerModel& model() { return *model_; }

 private:
  HdlLoopOptions options_;
  std::unique_ptr<verilated::AmbControllerModel> model_;
  std::vector<DacWrite>* sink_ = nullptr;
  uint64_t base_ = 0;             // wrapper clock count of the edge of bench cycle 0
  uint64_t evaluations_base_ = 0;
  bool enabled_ = false;
  int compute_max_ = 0, latency_max_ = 0, latency_min_ = 0, compute_last_ = 0, latency_last_ = 0;
  bool have_sample_ = false;
};

}  // namespace amb::bench
