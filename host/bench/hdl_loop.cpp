#include "bench/hdl_loop.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

namespace amb::bench {

std::string HdlLoop::image_dir(const std::string& model_dir, const std::string& variant, int lanes) {
  return model_dir + "/controller/" + variant + "/lanes" + std::to_string(lanes);
}

HdlLoop::HdlLoop(const HdlLoopOptions& options) : options_(options) {
  const std::string tables = options_.model_dir + "/interp";
  if (!std::filesystem::is_directory(tables))
    throw std::runtime_error(tables + ": no interpolator tables (run `cmake --build build --target model`)");
  verilated::AmbControllerModel::Options o;
  o.interpolator = options_.interpolator;
  o.fst_path = options_.fst_path;
  o.table_dir = tables;
  o.lanes = options_.lanes;
  model_ = std::make_unique<verilated::AmbControllerModel>(o);
  const std::string& designs = options_.controller_dir.empty() ? options_.model_dir : options_.controller_dir;
  model_->load_program(image_dir(designs, options_.variant, options_.lanes), true);
  if (options_.compensation && !model_->program().compensated)
    throw std::runtime_error("controller " + options_.variant +
                             " outputs currents, not force references: the compensation needs a compensated variant");
  model_->set_compensation(options_.compensation);
  model_->on_dac_write([this](const verilated::ControllerDacWrite& w) {
    if (!sink_) return;
    DacWrite d;
    d.cycle = w.clock - base_;
    d.tick_cycle = w.tick_clock - base_;
    d.channel = w.channel;
    d.word = w.word;
    d.pu = static_cast<double>(w.word) * verilated::AmbControllerModel::kLsb;
    sink_->push_back(d);
  });
  model_->on_sample_done([this](const verilated::ControllerSampleReport& r) {
    compute_last_ = r.compute_cycles;
    latency_last_ = r.adc_to_dac_cycles;
    compute_max_ = std::max(compute_max_, r.compute_cycles);
    latency_max_ = std::max(latency_max_, r.adc_to_dac_cycles);
    latency_min_ = have_sample_ ? std::min(latency_min_, r.adc_to_dac_cycles) : r.adc_to_dac_cycles;
    have_sample_ = true;
  });
}

void HdlLoop::set_adc_words(const plant::Words& words) {
  for (int j = 0; j < kAxes; ++j) model_->set_adc_word(j, words[static_cast<size_t>(j)]);
}

void HdlLoop::set_reference_pu(int axis, double pu) { model_->set_reference(axis, pu); }

void HdlLoop::enable() {
  if (enabled_) return;
  enabled_ = true;
  // The next edge (wrapper count clocks() + 1) is the first tick: bench cycle 0.
  base_ = model_->clocks() + 1;
  evaluations_base_ = model_->evaluations();
  model_->set_enable(true);
}

void HdlLoop::run(uint64_t clocks, std::vector<DacWrite>& writes) {
  sink_ = &writes;
  if (options_.skip_idle)
    model_->advance_fast(clocks);
  else
    model_->advance(clocks);
  sink_ = nullptr;
}

LoopCounters HdlLoop::counters() const {
  const verilated::ControllerCounters c = model_->counters();
  LoopCounters out;
  out.samples = c.samples;
  out.overruns = c.overruns;
  out.mac_saturations = c.mac_saturations;
  out.interp_saturations = c.interp_saturations;
  out.interp_clamps = c.interp_clamps;
  out.dac_missing = c.dac_missing;
  out.compute_cycles_last = compute_last_;
  out.compute_cycles_max = compute_max_;
  out.adc_to_dac_cycles_last = latency_last_;
  out.adc_to_dac_cycles_max = latency_max_;
  out.adc_to_dac_cycles_min = latency_min_;
  out.evaluations = model_->evaluations() - evaluations_base_;
  return out;
}

}  // namespace amb::bench
