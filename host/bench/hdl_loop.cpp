#include "bench/hdl_loop.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "golden/fixed_point.h"

namespace amb::bench {

HdlLoop::HdlLoop(const HdlLoopOptions& options) : options_(options) {
  if (!options_.program) throw std::invalid_argument("HdlLoop: no program image");
  const std::string& tables = options_.table_dir;
  if (!std::filesystem::is_directory(tables))
    throw std::runtime_error(tables + ": no interpolator tables (run `cmake --build build --target model`)");
  verilated::AmbControllerModel::Options o;
  o.interpolator = options_.interpolator;
  o.fst_path = options_.fst_path;
  o.table_dir = tables;
  o.lanes = options_.lanes;
  o.emulator = options_.emulator;
  if (options_.emulator) o.emulator_table_dir = options_.emulator_dir + "/table";
  model_ = std::make_unique<verilated::AmbControllerModel>(o);
  model_->load_program(*options_.program, true);
  if (options_.compensation && !model_->program().compensated)
    throw std::runtime_error("controller " + options_.variant +
                             " outputs currents, not force references: the compensation needs a compensated variant");
  model_->set_compensation(options_.compensation);
  model_->on_dac_write([this](const verilated::ControllerDacWrite& w) {
    if (excitation_words_ && enabled_ && w.tick_clock >= base_)
      model_->set_emulator_excitation_word(w.channel, excitation_words_(w.channel, (w.tick_clock - base_) / kSampleClocks));
    std::vector<DacWrite>* sink = sink_ ? sink_ : (ahead_ > 0 ? &ahead_writes_ : nullptr);
    if (!sink) return;
    DacWrite d;
    d.clock = w.clock - base_;
    d.tick_clock = w.tick_clock - base_;
    d.channel = w.channel;
    d.word = w.word;
    d.pu = fx::pu_of_word(w.word);
    sink->push_back(d);
  });
  model_->on_sample_done([this](const verilated::ControllerSampleReport& r) {
    compute_last_ = r.compute_clocks;
    latency_last_ = r.adc_to_dac_clocks;
    compute_max_ = std::max(compute_max_, r.compute_clocks);
    latency_max_ = std::max(latency_max_, r.adc_to_dac_clocks);
    latency_min_ = have_sample_ ? std::min(latency_min_, r.adc_to_dac_clocks) : r.adc_to_dac_clocks;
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
  // The next edge (wrapper count clocks() + 1) is the first tick: bench clock 0.
  base_ = model_->clocks() + 1;
  evaluations_base_ = model_->evaluations();
  model_->set_enable(true);
}

void HdlLoop::run_ahead(uint64_t clocks) {
  if (!images_.empty()) throw std::logic_error("HdlLoop::run_ahead: not with a gain schedule");
  ahead_ += clocks;
  if (options_.skip_idle)
    model_->advance_fast(clocks);
  else
    model_->advance(clocks);
}

void HdlLoop::advance(uint64_t clocks) {
  const uint64_t skip = std::min(ahead_, clocks);   // edges run_ahead already ran
  ahead_ -= skip;
  clocks -= skip;
  if (clocks == 0) return;
  if (options_.skip_idle)
    model_->advance_fast(clocks);
  else
    model_->advance(clocks);
}

void HdlLoop::run(uint64_t clocks, std::vector<DacWrite>& writes) {
  writes.insert(writes.end(), ahead_writes_.begin(), ahead_writes_.end());
  ahead_writes_.clear();
  sink_ = &writes;
  if (images_.empty()) {
    advance(clocks);
    sink_ = nullptr;
    return;
  }
  // With a gain schedule: the program stream interleaved with the running controller, and the
  // bank of every sample observed at its tick edge.
  if (!enabled_) throw std::logic_error("HdlLoop: a gain schedule runs only while the controller is enabled");
  const uint64_t first = next_edge(), last = first + clocks - 1;
  const uint64_t last_tick = last / kSampleClocks * kSampleClocks;
  if (clocks > 1 && last_tick >= first && last_tick != last)
    throw std::logic_error("HdlLoop: with a gain schedule, run() must end at the tick edge it spans");
  while (clocks > 0) {
    if (stream_ && next_edge() >= stream_first_) {
      if (stream_pos_ == 0 && next_edge() != stream_first_)
        throw std::logic_error("HdlLoop: the program stream started at edge " + std::to_string(next_edge()) +
                               ", planned for " + std::to_string(stream_first_));
      const uint64_t total = stream_->words();
      const auto depth = static_cast<uint64_t>(stream_->depth());
      if (stream_pos_ + 1 == total) model_->request_swap();  // rides on the last word's edge
      model_->write_shadow_word(static_cast<int>(stream_pos_ / depth), static_cast<int>(stream_pos_ % depth),
                                stream_->word(stream_pos_));
      ++stream_pos_;
      ++streamed_words_;
      --clocks;
      if (stream_pos_ == total) stream_.reset();
      continue;
    }
    uint64_t n = clocks;
    if (stream_) n = std::min(n, stream_first_ - next_edge());
    advance(n);
    clocks -= n;
  }
  if (last % kSampleClocks == 0) {
    const int bank = model_->active_bank();  // after the tick edge: the bank this sample runs on
    if (tick_bank_ >= 0 && bank != tick_bank_) bank_change_ticks_.push_back(last);
    tick_bank_ = bank;
  }
  sink_ = nullptr;
}

void HdlLoop::set_design_images(std::vector<std::shared_ptr<const ProgramImage>> images) {
  for (const auto& i : images)
    if (!i || i->lanes() != options_.lanes ||
        i->depth() != model_->prog_depth())
      throw std::invalid_argument("HdlLoop::set_design_images: an image for another build (lanes, depth)");
  images_ = std::move(images);
}

void HdlLoop::schedule_design(const DesignSwap& swap) {
  if (swap.to >= images_.size()) throw std::logic_error("HdlLoop::schedule_design: no image of that design");
  if (stream_) throw std::logic_error("HdlLoop::schedule_design: the previous stream has not ended");
  if (swap.words != images_[swap.to]->words())
    throw std::logic_error("HdlLoop::schedule_design: the swap's word count is not the image's");
  stream_ = images_[swap.to];
  stream_first_ = swap.first_clock;
  stream_pos_ = 0;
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
  out.compute_clocks_last = compute_last_;
  out.compute_clocks_max = compute_max_;
  out.adc_to_dac_clocks_last = latency_last_;
  out.adc_to_dac_clocks_max = latency_max_;
  out.adc_to_dac_clocks_min = latency_min_;
  out.evaluations = model_->evaluations() - evaluations_base_;
  return out;
}

}  // namespace amb::bench
