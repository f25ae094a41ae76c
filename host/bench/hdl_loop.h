// The Verilated controller HDL (hdl/amb_controller.sv through verilator/amb_controller_model.h) as
// the controller in the loop. Only the scheduler drives it.
//
// Bench clocks: the wrapper counts rising edges since its construction (reset and program loading
// included); enable() records that count, so that the edge after it, the first tick, is bench
// clock 0 and every DAC write is reported at its bench clock.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "amb_controller_model.h"
#include "bench/gain_schedule.h"
#include "bench/scheduler.h"

namespace amb::bench {

struct HdlLoopOptions {
  std::shared_ptr<const model::ControllerProgram> program;  // the design's image for `lanes` (ModelBundle)
  std::string table_dir;           // the interpolator tables (ModelBundle::interp_dir(): build/model/interp)
  std::string variant;             // controller.json variant
  bool compensation = false;       // inverse nonlinearity (compensated variants only)
  verilated::Interpolator interpolator = verilated::Interpolator::kSumOfAreas;
  std::string fst_path;            // non-empty: FST trace of every clock
  bool skip_idle = false;          // advance_fast: skip the evaluation of idle clocks (same bits)
  int lanes = verilated::AmbControllerModel::kLanes;  // MAC lanes (1, or 4 with the sum of areas)
  bool emulator = false;           // the hil_top build: the plant emulator on the chip (bench/emulator_plant.h)
  std::string emulator_dir;        // its files (ModelBundle dir + /plant_emulator_nonlinear): the table is read from here
};

class HdlLoop final : public LoopController, public DesignFollower {
 public:
  // Loads the program image; throws std::runtime_error (one line) when the table folder is
  // missing, std::invalid_argument when the image does not fit the Verilated model.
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

  verilated::AmbControllerModel& model() { return *model_; }
  // The next `clocks` edges now, ahead of the run() calls that would run them (which then run only
  // what is left); their DAC writes go out with the next run(). For the emulator's plant steps.
  void run_ahead(uint64_t clocks);
  // hil_top builds (the emulator's summing point, bench/emulator_plant.h): from now on every DAC
  // write of channel j in sample k sets the emulator's excitation port of channel j to
  // words(j, k) right after the writing edge, so the excitation rides on that write into the
  // emulator's next update, as ExcitationSource says. Empty: the port stays as it is.
  using ExcitationWords = std::function<int64_t(int channel, uint64_t sample)>;
  void set_excitation_words(ExcitationWords words) { excitation_words_ = std::move(words); }

  // ---- gain scheduling (bench/gain_schedule.h) ------------------------------------------------
  // The designs' program images, indexed as the GainScheduler's designs (their states were checked).
  // schedule_design: from bench edge swap.first_clock on, run() writes one word of design swap.to a
  // clock into the shadow bank (write_shadow_word, the controller running meanwhile) and requests
  // the swap with the last word. Every run() call must then end at a tick edge when it spans one
  // (the scheduler's batches do).
  void set_design_images(std::vector<std::shared_ptr<const ProgramImage>> images);
  void schedule_design(const DesignSwap& swap) override;
  // Ticks (bench clocks) of the samples that ran on another bank than the sample before them, as
  // the HDL's prog_bank_o showed it after their tick edge; and the HDL's swap counter.
  const std::vector<uint64_t>& bank_change_ticks() const { return bank_change_ticks_; }
  uint32_t bank_swap_count() const { return model_->bank_swap_count(); }
  uint64_t streamed_words() const { return streamed_words_; }

 private:
  uint64_t next_edge() const { return model_->clocks() + 1 - base_; }  // bench clock of the next edge (enabled)
  void advance(uint64_t clocks);
  HdlLoopOptions options_;
  std::unique_ptr<verilated::AmbControllerModel> model_;
  std::vector<DacWrite>* sink_ = nullptr;
  ExcitationWords excitation_words_;
  std::vector<DacWrite> ahead_writes_;  // written in run_ahead, reported by the next run()
  uint64_t ahead_ = 0;                  // edges run ahead of run()
  uint64_t base_ = 0;             // wrapper clock count of the edge of bench clock 0
  uint64_t evaluations_base_ = 0;
  bool enabled_ = false;
  int compute_max_ = 0, latency_max_ = 0, latency_min_ = 0, compute_last_ = 0, latency_last_ = 0;
  bool have_sample_ = false;
  // gain scheduling
  std::vector<std::shared_ptr<const ProgramImage>> images_;
  std::shared_ptr<const ProgramImage> stream_;  // the image being written (null: none)
  uint64_t stream_first_ = 0, stream_pos_ = 0, streamed_words_ = 0;
  std::vector<uint64_t> bank_change_ticks_;
  int tick_bank_ = -1;                           // bank of the latest sample (-1: none yet)
};

}  // namespace amb::bench
