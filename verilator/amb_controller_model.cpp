#include "amb_controller_model.h"

#include <cmath>
#include <stdexcept>
#include <type_traits>

#include "Vamb_controller_quadratic.h"
#include "Vamb_controller_quadratic___024root.h"
#include "Vamb_controller_sum_of_areas.h"
#include "Vamb_controller_sum_of_areas___024root.h"
#include "Vamb_controller_sum_of_areas_lanes4.h"
#include "Vamb_controller_sum_of_areas_lanes4___024root.h"
#include "Vhil_top.h"
#include "Vhil_top___024root.h"
#include "golden/fixed_point.h"
#include "golden/mac_engine_model.h"
#include "verilated.h"
#include "verilated_fst_c.h"

// Verilator 5.006's NBA region of each build: generated with external linkage, not declared in the
// model's headers. CoreImpl calls it directly for a rising edge whose inputs did not change (see
// CoreImpl::clock); another Verilator version fails to compile here, as with the trigger below.
#define AMB_CONTROLLER_BUILD(P)                                              \
  void P##___024root___eval_nba(P##___024root* vlSelf);                      \
  template <>                                                                \
  struct NbaRegion<P> {                                                      \
    static void run(P##___024root* root) { P##___024root___eval_nba(root); } \
  };
template <class V>
struct NbaRegion;
AMB_CONTROLLER_BUILD(Vamb_controller_sum_of_areas)
AMB_CONTROLLER_BUILD(Vamb_controller_sum_of_areas_lanes4)
AMB_CONTROLLER_BUILD(Vamb_controller_quadratic)
AMB_CONTROLLER_BUILD(Vhil_top)
#undef AMB_CONTROLLER_BUILD

namespace amb::verilated {

namespace {
constexpr int kVarBits = fx::kVariableBits;
constexpr int kInstructionBits = contract::kInstructionBits;  // 28 + 2 * 8 + 2 (INDEX_BITS = 7)
constexpr uint64_t kHalfPeriod = 5;         // ns: 100 MHz

// A 24-bit field of a packed [3:0][23:0] port (Verilator: 32-bit words, lsb first).
void put_field(uint32_t* words, int index, int64_t value) {
  const uint64_t w = fx::to_word(value, kVarBits);
  for (int b = 0; b < kVarBits; ++b) {
    const int bit = index * kVarBits + b;
    const uint32_t mask = uint32_t{1} << (bit % 32);
    if ((w >> b) & 1u) words[bit / 32] |= mask;
    else words[bit / 32] &= ~mask;
  }
}

int64_t get_field(const uint32_t* words, int index) {
  uint64_t w = 0;
  for (int b = 0; b < kVarBits; ++b) {
    const int bit = index * kVarBits + b;
    w |= static_cast<uint64_t>((words[bit / 32] >> (bit % 32)) & 1u) << b;
  }
  return fx::sign_extend(w, kVarBits);
}
}  // namespace

// The part that knows the Verilated class. The clock loops live here: no virtual call per clock.
struct AmbControllerModel::Core {
  virtual ~Core() = default;
  virtual void reset() = 0;
  virtual void advance(uint64_t clocks, bool fast) = 0;
  virtual bool idle() const = 0;   // quiescent and no host access pending
  virtual void write_variable(unsigned address, int64_t word) = 0;
  virtual int64_t read_variable(unsigned address) = 0;
  virtual void write_program(int lane, int address, uint64_t word) = 0;
  virtual uint64_t read_program(int lane, int address) = 0;
  virtual void request_swap() = 0;          // prog_swap_i on the next rising edge
  virtual bool swap_requested() const = 0;  // not yet clocked
  virtual void set_enable(bool on) = 0;
  virtual void set_compensation(bool on) = 0;
  virtual void set_adc(int channel, int64_t word) = 0;
  virtual void set_reference(int channel, int64_t word) = 0;
  virtual int64_t dac(int channel) const = 0;
  virtual ControllerCounters counters() const = 0;
  virtual int sample_timer() const = 0;
  virtual uint64_t clocks() const = 0;
  virtual uint64_t evaluations() const = 0;

  // hil_top only (the other builds throw)
  virtual void set_external_adc(bool) { no_emulator(); }
  virtual void set_disturbance(int, int64_t) { no_emulator(); }
  virtual void set_excitation(int, int64_t) { no_emulator(); }
  virtual void set_noise(bool) { no_emulator(); }
  virtual void load_seed(uint32_t) { no_emulator(); }
  virtual void write_emulator_program(int, int, uint64_t) { no_emulator(); }
  virtual bool write_emulator_variable(unsigned, int64_t) { no_emulator(); }
  virtual AmbControllerModel::EmulatorCounters emulator_counters() const { no_emulator(); }
  virtual int64_t emulator_adc(int) const { no_emulator(); }
  int64_t emulator_outputs[64] = {};
  uint64_t emulator_updates = 0;

  std::function<void(const ControllerDacWrite&)> dac_listener;
  std::function<void(const ControllerSampleReport&)> sample_listener;

  [[noreturn]] static void no_emulator() {
    throw std::logic_error("amb_controller: the emulator calls need the hil_top build (Options::emulator)");
  }
};

namespace {

template <class V>
class CoreImpl final : public AmbControllerModel::Core {
  static constexpr bool kHil = std::is_same_v<V, Vhil_top>;

 public:
  CoreImpl(const std::string& fst_path, const std::vector<std::string>& args)
      : context_(std::make_unique<VerilatedContext>()) {
    // The interpolators read their table folder from a plusarg if there is one ($value$plusargs
    // needs the arguments set, even when there are none).
    std::vector<const char*> argv{"amb_controller"};
    for (const auto& a : args) argv.push_back(a.c_str());
    context_->commandArgs(static_cast<int>(argv.size()), argv.data());
    context_->traceEverOn(!fst_path.empty());
    top_ = std::make_unique<V>(context_.get(), "amb_controller");
    if (!fst_path.empty()) {
      trace_ = std::make_unique<VerilatedFstC>();
      top_->trace(trace_.get(), 99);
      trace_->open(fst_path.c_str());
    }
    top_->clk_i = 0;
    top_->enable_i = 0;
    top_->compensation_i = 0;
    top_->skip_i = 0;
    top_->skip_clocks_i = 0;
    top_->var_en_i = 0;
    top_->var_we_i = 0;
    top_->prog_en_i = 0;
    top_->prog_we_i = 0;
    top_->prog_swap_i = 0;
    if constexpr (kHil) {
      top_->external_adc_i = 0;
      top_->disturbance_i = 0;
      for (int j = 0; j < AmbControllerModel::kAxes; ++j) put_field(top_->excitation_i.data(), j, 0);
      top_->noise_en_i = 0;
      top_->seed_load_i = 0;
      top_->seed_i = 0;
      top_->emu_var_en_i = 0;
      top_->emu_var_we_i = 0;
      top_->emu_prog_en_i = 0;
      top_->emu_prog_we_i = 0;
    }
    for (int j = 0; j < AmbControllerModel::kAxes; ++j) {
      put_field(top_->adc_i.data(), j, 0);
      put_field(top_->x_ref_i.data(), j, 0);
    }
    reset();
  }

  ~CoreImpl() override {
    top_->final();
    if (trace_) trace_->close();
  }

  void reset() override {
    const bool bank = top_->prog_bank_o;
    swap_request_ = false;
    top_->rst_ni = 0;
    settle();
    clock(0);                 // rst_ni low: a full eval
    top_->rst_ni = 1;
    inputs_changed_ = true;
    swap_request_ = bank;   // keep the active bank (the reset selected bank 0; idle: swaps at once)
    clock(0);
    samples_seen_ = top_->sample_count_o;
  }

  void advance(uint64_t clocks, bool fast) override {
    if (inputs_changed_) settle();  // inputs the caller set since the last edge reach the outputs
    while (clocks > 0) {
      uint64_t jump = 0;
      if (fast && clocks > 1 && top_->quiescent_o && top_->skippable_o > 0) {
        jump = std::min<uint64_t>(top_->skippable_o, clocks - 1);
        top_->skip_i = 1;
        top_->skip_clocks_i = static_cast<uint32_t>(jump);
        inputs_changed_ = true;
      } else if (nba_only() && !swap_request_) {
        clocks -= busy_edges(clocks, fast);
        continue;
      }
      clock(jump);
      if (jump) {
        top_->skip_i = 0;
        top_->skip_clocks_i = 0;
        inputs_changed_ = true;
      }
      clocks -= 1 + jump;
    }
  }

  // Rising edges at which no input but the clock changes (clock(0)'s NBA-only path), back to back:
  // at least one, then until `clocks` are done, an observer wrote an input, or (fast) the controller
  // is quiescent and the caller may skip. clk_i is left at 0 (the NBA region does not read it, and the
  // rising-edge trigger's remembered value stays 0 for the next full eval). Returns the edges run.
  uint64_t busy_edges(uint64_t clocks, bool fast) {
    uint64_t n = 0;
    do {
      nba_edge();
      ++clocks_;
      ++evaluations_;
      ++n;
      time_ += 2 * kHalfPeriod;
      observe();
    } while (n < clocks && !inputs_changed_ && !(fast && top_->quiescent_o));
    context_->time(time_);   // the model reads no time ($time) in these edges; traced runs take clock()
    return n;
  }

  bool idle() const override { return top_->quiescent_o && top_->var_ready_o; }

  void write_variable(unsigned address, int64_t word) override {
    variable_port_write(top_->var_en_i, top_->var_we_i, top_->var_addr_i, top_->var_wdata_i, address, word);
  }

  int64_t read_variable(unsigned address) override {
    top_->var_en_i = 1;
    top_->var_we_i = 0;
    top_->var_addr_i = address;
    inputs_changed_ = true;
    clock(0);
    top_->var_en_i = 0;
    inputs_changed_ = true;
    return fx::sign_extend(top_->var_rdata_o, kVarBits);
  }

  void write_program(int lane, int address, uint64_t word) override {
    program_port_write(top_->prog_en_i, top_->prog_we_i, top_->prog_lane_i, top_->prog_addr_i, top_->prog_wdata_i,
                       lane, address, word);
  }

  uint64_t read_program(int lane, int address) override {
    top_->prog_en_i = 1;
    top_->prog_we_i = 0;
    top_->prog_lane_i = static_cast<uint8_t>(lane);
    top_->prog_addr_i = static_cast<uint16_t>(address);
    inputs_changed_ = true;
    clock(0);
    top_->prog_en_i = 0;
    inputs_changed_ = true;
    return top_->prog_rdata_o;
  }

  void request_swap() override { swap_request_ = true; }
  bool swap_requested() const override { return swap_request_; }

  void set_enable(bool on) override { set_input(top_->enable_i, on); }
  void set_compensation(bool on) override { set_input(top_->compensation_i, on); }
  void set_adc(int channel, int64_t word) override { set_field(top_->adc_i.data(), channel, word); }
  void set_reference(int channel, int64_t word) override { set_field(top_->x_ref_i.data(), channel, word); }
  int64_t dac(int channel) const override { return get_field(top_->dac_o.data(), channel); }

  ControllerCounters counters() const override {
    ControllerCounters c;
    c.samples = top_->sample_count_o;
    c.overruns = top_->overrun_count_o;
    c.mac_saturations = top_->mac_saturation_count_o;
    c.interp_saturations = top_->interp_saturation_count_o;
    c.interp_clamps = top_->interp_clamp_count_o;
    c.dac_missing = top_->dac_missing_count_o;
    c.conflict = top_->conflict_o;
    c.compute_clocks = top_->compute_clocks_o;
    c.adc_to_dac_clocks = top_->adc_to_dac_clocks_o;
    c.mac_clocks = top_->mac_clocks_o;
    c.bank_swaps = top_->prog_swap_count_o;
    c.active_bank = top_->prog_bank_o;
    c.swap_pending = top_->prog_swap_pending_o || swap_request_;
    return c;
  }

  void set_external_adc(bool on) override {
    if constexpr (kHil) set_input(top_->external_adc_i, on); else no_emulator();
  }
  void set_disturbance(int axis, int64_t word) override {
    if constexpr (kHil) {
      const uint64_t shift = axis == 0 ? 0 : kVarBits;
      const uint64_t mask = ((uint64_t{1} << kVarBits) - 1) << shift;
      const uint64_t next = (top_->disturbance_i & ~mask) | (fx::to_word(word, kVarBits) << shift);
      if (next != top_->disturbance_i) {
        top_->disturbance_i = next;
        inputs_changed_ = true;
      }
    } else {
      no_emulator();
    }
  }
  void set_excitation(int channel, int64_t word) override {
    if constexpr (kHil) set_field(top_->excitation_i.data(), channel, word); else no_emulator();
  }
  void set_noise(bool on) override {
    if constexpr (kHil) set_input(top_->noise_en_i, on); else no_emulator();
  }
  void load_seed(uint32_t seed) override {
    if constexpr (kHil) {
      top_->seed_i = seed;
      top_->seed_load_i = 1;
      inputs_changed_ = true;
      clock(0);
      top_->seed_load_i = 0;
      inputs_changed_ = true;
    } else {
      no_emulator();
    }
  }
  void write_emulator_program(int lane, int address, uint64_t word) override {
    if constexpr (kHil) {
      program_port_write(top_->emu_prog_en_i, top_->emu_prog_we_i, top_->emu_prog_lane_i, top_->emu_prog_addr_i,
                         top_->emu_prog_wdata_i, lane, address, word);
    } else {
      no_emulator();
    }
  }
  // false (nothing written) while the emulator runs an update (emu_var_ready_o low)
  bool write_emulator_variable(unsigned address, int64_t word) override {
    if constexpr (kHil) {
      if (!top_->emu_var_ready_o) return false;
      variable_port_write(top_->emu_var_en_i, top_->emu_var_we_i, top_->emu_var_addr_i, top_->emu_var_wdata_i,
                          address, word);
      return true;
    } else {
      no_emulator();
    }
  }
  AmbControllerModel::EmulatorCounters emulator_counters() const override {
    if constexpr (kHil) {
      AmbControllerModel::EmulatorCounters c;
      c.dac_clips = top_->emu_dac_clip_count_o;
      c.adc_clips = top_->emu_adc_clip_count_o;
      c.table_clamps = top_->emu_table_clamp_count_o;
      c.mac_saturations = top_->emu_mac_saturation_count_o;
      c.update_clocks = top_->emu_update_clocks_o;
      c.conflict = top_->emu_conflict_o;
      return c;
    } else {
      no_emulator();
    }
  }

  int64_t emulator_adc(int channel) const override {
    if constexpr (kHil) return get_field(top_->emu_adc_o.data(), channel); else no_emulator();
  }

  int sample_timer() const override { return static_cast<int>(top_->sample_timer_o); }
  uint64_t clocks() const override { return clocks_; }
  uint64_t evaluations() const override { return evaluations_; }

 private:
  // One word through a program port (the controller's, or the emulator's in hil_top): one clock.
  template <class En, class We, class Lane, class Addr, class Data>
  void program_port_write(En& en, We& we, Lane& lane_port, Addr& addr_port, Data& data_port, int lane, int address,
                          uint64_t word) {
    en = 1;
    we = 1;
    lane_port = static_cast<Lane>(lane);
    addr_port = static_cast<Addr>(address);
    data_port = static_cast<Data>(word);
    inputs_changed_ = true;
    clock(0);
    en = 0;
    we = 0;
    inputs_changed_ = true;
  }

  // One word through a variable port (the controller's, or the emulator's in hil_top): one clock.
  template <class En, class We, class Addr, class Data>
  void variable_port_write(En& en, We& we, Addr& addr_port, Data& data_port, unsigned address, int64_t word) {
    en = 1;
    we = 1;
    addr_port = static_cast<Addr>(address);
    data_port = static_cast<Data>(fx::to_word(word, kVarBits));
    inputs_changed_ = true;
    clock(0);
    en = 0;
    we = 0;
    inputs_changed_ = true;
  }

  template <class T>
  void set_input(T& port, bool on) {
    if (port != static_cast<T>(on)) {
      port = on;
      inputs_changed_ = true;
    }
  }
  void set_field(uint32_t* words, int index, int64_t word) {
    if (get_field(words, index) != word) {
      put_field(words, index, word);
      inputs_changed_ = true;
    }
  }

  // A full eval: the input-combinational logic from the inputs, then whatever they trigger.
  void settle() {
    top_->eval();
    inputs_changed_ = false;
  }

  // Whether the next rising edge may run the NBA region alone (clock(), below): no input written
  // since the last full eval, no trace, not in reset.
  bool nba_only() const { return !inputs_changed_ && !trace_ && top_->rst_ni; }

  // The rising edge's NBA region alone: its two triggers marked, then run.
  void nba_edge() {
    auto* const root = top_->rootp;
    root->__VnbaTriggered.at(0) = true;
    root->__VnbaTriggered.at(1) = true;
    NbaRegion<V>::run(root);
  }

  // One rising edge (counting as 1 + jump clocks) and the falling edge after it.
  //
  // Rising edge without a full eval: Verilator evaluates the logic that reads an input twice, in
  // the input-combinational region that starts every eval (ico) and after the flip-flops in the
  // NBA region, so after an eval every signal agrees with the inputs then set. When no input but
  // the clock changed since, the ico region would recompute the same values, and the edge's only
  // trigger is posedge clk_i (rst_ni stays high). So the wrapper marks the NBA region's two
  // triggers (posedge clk_i or negedge rst_ni; posedge clk_i) and runs it: what eval runs after
  // its ico region, without its scheduling loops. Any input write sets inputs_changed_, and
  // that edge (and the trace, which needs eval's activity flags) takes the full eval.
  void clock(uint64_t jump) {
    if (top_->prog_swap_i != static_cast<uint8_t>(swap_request_)) {
      top_->prog_swap_i = swap_request_;   // a requested swap rides on this edge
      inputs_changed_ = true;
    }
    swap_request_ = false;
    top_->clk_i = 1;
    if (nba_only()) {
      nba_edge();
    } else {
      settle();
    }
    if (top_->prog_swap_i) {
      top_->prog_swap_i = 0;
      inputs_changed_ = true;
    }
    clocks_ += 1 + jump;
    ++evaluations_;
    time_ += 2 * kHalfPeriod * jump + kHalfPeriod;
    context_->time(time_);
    if (trace_) trace_->dump(time_);
    observe();
    top_->clk_i = 0;
    if (trace_) {
      top_->eval();   // the trace shows the falling edge
    } else {
      // Every flip-flop of amb_controller is clocked by posedge clk_i (or reset by negedge
      // rst_ni), so an eval at the falling edge triggers nothing: it would only rerun the
      // input-combinational logic (needed only after an input write, and then run by the next
      // full eval) and leave clk_i = 0 as the previous value of the rising-edge trigger. That
      // value is all it would change, so it is set here instead (Verilator 5.006's name for it;
      // another version fails to compile).
      top_->rootp->__Vtrigrprev__TOP__clk_i = 0;
    }
    time_ += kHalfPeriod;
    context_->time(time_);
    if (trace_) trace_->dump(time_);
  }

  // What the edge just did: a tick, DAC writes, the end of a sample. A tick at an edge starts a
  // new sample, while the DAC writes registered at that edge (and a sample_done_o seen at it or
  // at the next edge) belong to the sample before it.
  void observe() {
    if constexpr (kHil) {
      if (top_->emu_output_valid_o) emulator_outputs[top_->emu_output_index_o & 63] = fx::sign_extend(top_->emu_output_word_o, kVarBits);
      if (top_->emu_done_o) ++emulator_updates;
    }
    if (top_->sample_count_o != samples_seen_) {
      samples_seen_ = top_->sample_count_o;
      prior_tick_ = last_tick_;
      last_tick_ = clocks_;
      prior_tick_bank_ = last_tick_bank_;
      last_tick_bank_ = top_->prog_bank_o;   // after the tick edge: the bank of this sample
    }
    if (top_->dac_strobe_o && dac_listener) {
      const uint64_t tick = (last_tick_ == clocks_) ? prior_tick_ : last_tick_;
      for (int j = 0; j < AmbControllerModel::kAxes; ++j) {
        if ((top_->dac_strobe_o >> j) & 1u) {
          ControllerDacWrite w;
          w.clock = clocks_;   // dac_strobe_o is registered at the writing edge
          w.tick_clock = tick;
          w.channel = j;
          w.word = get_field(top_->dac_o.data(), j);
          dac_listener(w);
        }
      }
    }
    if (top_->sample_done_o && sample_listener) {
      // sample_done_o is high in the clock after the end edge
      const bool restarted = last_tick_ + 1 >= clocks_;
      ControllerSampleReport r;
      r.tick_clock = restarted ? prior_tick_ : last_tick_;
      r.end_clock = clocks_ - 1;
      r.sample = restarted ? samples_seen_ - 1 : samples_seen_;
      r.compute_clocks = top_->compute_clocks_o;
      r.adc_to_dac_clocks = top_->adc_to_dac_clocks_o;
      r.mac_clocks = top_->mac_clocks_o;
      r.program_bank = restarted ? prior_tick_bank_ : last_tick_bank_;
      sample_listener(r);
    }
  }

  std::unique_ptr<VerilatedContext> context_;
  std::unique_ptr<V> top_;
  std::unique_ptr<VerilatedFstC> trace_;
  uint64_t clocks_ = 0;
  uint64_t evaluations_ = 0;
  uint64_t time_ = 0;
  uint32_t samples_seen_ = 0;
  uint64_t last_tick_ = 0;    // edge of the latest tick
  uint64_t prior_tick_ = 0;   // edge of the tick before it
  int last_tick_bank_ = 0;    // program bank active after those ticks
  int prior_tick_bank_ = 0;
  bool swap_request_ = false; // prog_swap_i for the next rising edge
  bool inputs_changed_ = true; // an input other than clk_i was written since the last full eval
};

}  // namespace

AmbControllerModel::AmbControllerModel() : AmbControllerModel(Options{}) {}

AmbControllerModel::AmbControllerModel(const Options& options) : options_(options) {
  std::vector<std::string> args;
  if (!options_.table_dir.empty()) {
    args.push_back("+interp_bilinear_dir=" + options_.table_dir + "/bilinear");
    args.push_back("+interp_quadratic_dir=" + options_.table_dir + "/quadratic");
  }
  if (!options_.emulator_table_dir.empty()) args.push_back("+emulator_table_dir=" + options_.emulator_table_dir);
  if (!has_build(options_.interpolator, options_.lanes))
    throw std::invalid_argument("amb_controller: no Verilated build with " + std::to_string(options_.lanes) +
                                " MAC lanes for this interpolator (lanes 1, or 4 with the sum of areas)");
  if (options_.emulator && (options_.lanes != 1 || options_.interpolator != Interpolator::kSumOfAreas))
    throw std::invalid_argument("amb_controller: the hil_top build (the emulator) has 1 MAC lane and the sum of areas");
  if (options_.emulator)
    core_ = std::make_unique<CoreImpl<Vhil_top>>(options_.fst_path, args);
  else if (options_.interpolator == Interpolator::kQuadratic)
    core_ = std::make_unique<CoreImpl<Vamb_controller_quadratic>>(options_.fst_path, args);
  else if (options_.lanes == 4)
    core_ = std::make_unique<CoreImpl<Vamb_controller_sum_of_areas_lanes4>>(options_.fst_path, args);
  else
    core_ = std::make_unique<CoreImpl<Vamb_controller_sum_of_areas>>(options_.fst_path, args);
}

bool AmbControllerModel::has_build(Interpolator interpolator, int lanes) {
  return lanes == 1 || (lanes == 4 && interpolator == Interpolator::kSumOfAreas);
}

AmbControllerModel::~AmbControllerModel() = default;

void AmbControllerModel::reset() { core_->reset(); }

void AmbControllerModel::require_idle(const char* what) const {
  if (!core_->idle())
    throw std::logic_error(std::string("amb_controller: ") + what +
                           " needs the controller idle (no sample in progress); call finish_sample() first");
}

void AmbControllerModel::load_image(const model::ControllerProgram& program, bool swap_with_last_word) {
  // everything is checked before the first word goes into the shadow
  const std::string what = "amb_controller: the program of " + program.variant + " (" + program.dir + ")";
  if (program.lanes() != options_.lanes)
    throw std::invalid_argument(what + " is for " + std::to_string(program.lanes()) + " lanes, the model has " +
                                std::to_string(options_.lanes));
  const int depth = prog_depth();
  for (const auto& lane : program.lane_words)
    if (static_cast<int>(lane.size()) != depth)
      throw std::invalid_argument(what + " has " + std::to_string(lane.size()) + " words a lane, the model's PROG_DEPTH is " +
                                  std::to_string(depth));
  for (int lane = 0; lane < program.lanes(); ++lane) {
    for (int a = 0; a < depth; ++a) {
      if (swap_with_last_word && lane == program.lanes() - 1 && a == depth - 1) core_->request_swap();
      core_->write_program(lane, a, program.lane_words[lane][a]);
    }
  }
}

void AmbControllerModel::load_program(const model::ControllerProgram& program, bool clear) {
  load_image(program, true);
  program_ = program;
  if (clear) clear_states();
}

void AmbControllerModel::load_program_shadow(const model::ControllerProgram& program) { load_image(program, false); }

void AmbControllerModel::write_shadow_word(int lane, int address, uint64_t word) {
  if (lane < 0 || lane >= options_.lanes || address < 0 || address >= prog_depth())
    throw std::out_of_range("write_shadow_word: lane " + std::to_string(lane) + " / address " +
                            std::to_string(address) + " outside the program bank (lanes " +
                            std::to_string(options_.lanes) + ", " + std::to_string(prog_depth()) + " words)");
  if (word >> kInstructionBits)
    throw std::out_of_range("write_shadow_word: the word is wider than the " + std::to_string(kInstructionBits) +
                            "-bit instruction");
  core_->write_program(lane, address, word);
}

uint64_t AmbControllerModel::read_shadow_word(int lane, int address) {
  if (lane < 0 || lane >= options_.lanes || address < 0 || address >= prog_depth())
    throw std::out_of_range("read_shadow_word: lane " + std::to_string(lane) + " / address " +
                            std::to_string(address) + " outside the program bank (lanes " +
                            std::to_string(options_.lanes) + ", " + std::to_string(prog_depth()) + " words)");
  return core_->read_program(lane, address);
}

void AmbControllerModel::request_swap() { core_->request_swap(); }
int AmbControllerModel::active_bank() const { return core_->counters().active_bank; }
bool AmbControllerModel::swap_pending() const { return core_->counters().swap_pending; }
uint32_t AmbControllerModel::bank_swap_count() const { return core_->counters().bank_swaps; }

void AmbControllerModel::clear_states() {
  require_idle("clear_states");
  for (int i = 0; i < golden::MacLayout{}.max_states(); ++i) core_->write_variable(static_cast<unsigned>(i), 0);
}

int64_t AmbControllerModel::state_word(int i) {
  require_idle("state_word");
  if (i < 0 || i >= golden::MacLayout{}.max_states()) throw std::out_of_range("state_word: no such state");
  return core_->read_variable(static_cast<unsigned>(i));
}

void AmbControllerModel::set_state_word(int i, int64_t word) {
  require_idle("set_state_word");
  if (i < 0 || i >= golden::MacLayout{}.max_states()) throw std::out_of_range("set_state_word: no such state");
  core_->write_variable(static_cast<unsigned>(i), word);
}

int64_t AmbControllerModel::output_word(int i) {
  require_idle("output_word");
  const golden::MacLayout layout;
  if (i < 0 || i >= layout.max_io()) throw std::out_of_range("output_word: no such output");
  return core_->read_variable(layout.output_address(i));
}

void AmbControllerModel::set_enable(bool on) { core_->set_enable(on); }
void AmbControllerModel::set_compensation(bool on) { core_->set_compensation(on); }

void AmbControllerModel::set_adc_word(int channel, int64_t word) {
  if (channel < 0 || channel >= kAxes) throw std::out_of_range("set_adc_word: channel 0..3");
  core_->set_adc(channel, word);
}

void AmbControllerModel::set_reference_word(int channel, int64_t word) {
  if (channel < 0 || channel >= kAxes) throw std::out_of_range("set_reference_word: channel 0..3");
  core_->set_reference(channel, word);
}

int64_t AmbControllerModel::dac_word(int channel) const {
  if (channel < 0 || channel >= kAxes) throw std::out_of_range("dac_word: channel 0..3");
  return core_->dac(channel);
}

ControllerCounters AmbControllerModel::counters() const { return core_->counters(); }
bool AmbControllerModel::quiescent() const { return core_->idle(); }
int AmbControllerModel::sample_timer() const { return core_->sample_timer(); }
void AmbControllerModel::advance(uint64_t clocks) { core_->advance(clocks, false); }
void AmbControllerModel::advance_fast(uint64_t clocks) { core_->advance(clocks, true); }
uint64_t AmbControllerModel::clocks() const { return core_->clocks(); }
uint64_t AmbControllerModel::evaluations() const { return core_->evaluations(); }

uint64_t AmbControllerModel::finish_sample(uint64_t max_clocks) {
  uint64_t n = 0;
  while (!core_->idle()) {
    if (n >= max_clocks)
      throw std::runtime_error("amb_controller: the sample did not end within " + std::to_string(max_clocks) +
                               " clocks");
    core_->advance(1, false);
    ++n;
  }
  return n;
}

void AmbControllerModel::set_external_adc(bool on) { core_->set_external_adc(on); }
void AmbControllerModel::set_emulator_disturbance_word(int axis, int64_t word) {
  if (axis < 0 || axis > 1) throw std::out_of_range("set_emulator_disturbance_word: axis 0 (x) or 1 (y)");
  core_->set_disturbance(axis, word);
}
void AmbControllerModel::set_emulator_excitation_word(int channel, int64_t word) {
  if (channel < 0 || channel >= kAxes) throw std::out_of_range("set_emulator_excitation_word: channel 0..3");
  core_->set_excitation(channel, word);
}
void AmbControllerModel::set_emulator_noise(bool on) { core_->set_noise(on); }
void AmbControllerModel::load_emulator_seed(uint32_t seed) { core_->load_seed(seed); }
void AmbControllerModel::write_emulator_program_word(int lane, int address, uint64_t word) {
  if (lane < 0 || lane > 3 || address < 0 || address >= contract::kPlantProgramDepth || (word >> kInstructionBits))
    throw std::out_of_range("write_emulator_program_word: lane 0..3, address below the plant program depth, "
                            "a word of the instruction width");
  core_->write_emulator_program(lane, address, word);
}
void AmbControllerModel::set_emulator_state_word(int i, int64_t word) {
  if (i < 0 || i >= golden::MacLayout{}.max_states()) throw std::out_of_range("set_emulator_state_word: no such state");
  if (!core_->write_emulator_variable(static_cast<unsigned>(i), word))
    throw std::logic_error("set_emulator_state_word: the emulator is running an update (write between updates)");
}
int64_t AmbControllerModel::emulator_output_word(int index) const {
  if (!options_.emulator) Core::no_emulator();
  if (index < 0 || index >= 64) throw std::out_of_range("emulator_output_word: index 0..63");
  return core_->emulator_outputs[index];
}
int64_t AmbControllerModel::emulator_adc_word(int channel) const {
  if (channel < 0 || channel >= kAxes) throw std::out_of_range("emulator_adc_word: channel 0..3");
  return core_->emulator_adc(channel);
}
uint64_t AmbControllerModel::emulator_updates() const {
  if (!options_.emulator) Core::no_emulator();
  return core_->emulator_updates;
}
AmbControllerModel::EmulatorCounters AmbControllerModel::emulator_counters() const { return core_->emulator_counters(); }

void AmbControllerModel::on_dac_write(std::function<void(const ControllerDacWrite&)> listener) {
  core_->dac_listener = std::move(listener);
}

void AmbControllerModel::on_sample_done(std::function<void(const ControllerSampleReport&)> listener) {
  core_->sample_listener = std::move(listener);
}

int64_t AmbControllerModel::to_word(double pu) { return fx::word_of_pu(pu, "amb_controller"); }

}  // namespace amb::verilated
