// Test harness around a Verilated mac_engine (Vmac_engine_l1/_l2/_l4: two program banks;
// Vmac_engine_l1_b1: one): host-port program and variable access, one run per call with the
// output strobes and the clock counter, in the terms of the golden model
// (amb::golden::MacRunResult) so the two compare directly. The harness ties prog_swap_at_i to
// start_i (the standalone engine's boundary): a swap request is done at the next run's start.
#pragma once
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <vector>

#include "golden/fixed_point.h"
#include "golden/mac_engine_model.h"
#include "verilated.h"

namespace amb::test {

// Interface so one test body drives every lane count.
class MacEngineDut {
 public:
  virtual ~MacEngineDut() = default;
  virtual int lanes() const = 0;
  virtual void write_program(int lane, int address, uint64_t word) = 0;
  virtual uint64_t read_program(int lane, int address) = 0;
  virtual void write_variable(unsigned address, int64_t value) = 0;
  virtual int64_t read_variable(unsigned address) = 0;
  // Things the host does during a run, at a given clock edge after the start edge.
  struct ProgramWrite {
    int edge = -1;
    int lane = 0;
    int address = 0;
    uint64_t word = 0;
  };
  struct RunEvents {
    int second_start_at = -1;    // a start pulse while busy (must be ignored)
    int program_write_at = -1;   // a program-port write while running
    int program_lane = 0;
    int program_address = 0;
    uint64_t program_word = 0;
    std::vector<ProgramWrite> writes;   // more program-port writes (one an edge at most)
    std::vector<int> swap_requests_at;  // prog_swap_i pulses while running
  };
  // One run (start, clock until done), with the output strobes and the clock counter.
  virtual golden::MacRunResult run(const RunEvents& events) = 0;
  golden::MacRunResult run() { return run(RunEvents{}); }
  virtual uint32_t saturation_count() const = 0;
  virtual bool conflict() const = 0;
  virtual bool bank() const = 0;
  virtual bool busy() const = 0;
  // Program banks: a prog_swap_i pulse on the next edge (whatever clocks it), and the outputs.
  virtual void request_swap() = 0;
  virtual int active_bank() const = 0;
  virtual bool swap_pending() const = 0;
  virtual uint32_t swap_count() const = 0;

  void load_program(int lane, const std::vector<uint64_t>& words, int depth) {
    for (int a = 0; a < depth; ++a)
      write_program(lane, a, a < static_cast<int>(words.size()) ? words[a] : 0);
  }
};

template <class V>
class MacEngineHarness final : public MacEngineDut {
 public:
  explicit MacEngineHarness(int lanes) : lanes_(lanes), context_(std::make_unique<VerilatedContext>()) {
    top_ = std::make_unique<V>(context_.get(), "mac_engine");
    top_->clk_i = 0;
    top_->start_i = 0;
    top_->var_en_i = 0;
    top_->var_we_i = 0;
    top_->prog_en_i = 0;
    top_->prog_we_i = 0;
    top_->prog_swap_i = 0;
    top_->prog_swap_at_i = 0;
    top_->rst_ni = 0;
    top_->eval();
    tick();
    top_->rst_ni = 1;
    tick();
  }
  ~MacEngineHarness() override { top_->final(); }

  int lanes() const override { return lanes_; }

  void write_program(int lane, int address, uint64_t word) override {
    top_->prog_en_i = 1;
    top_->prog_we_i = 1;
    top_->prog_lane_i = static_cast<uint8_t>(lane);
    top_->prog_addr_i = static_cast<uint16_t>(address);
    top_->prog_wdata_i = word;
    tick();
    top_->prog_en_i = 0;
    top_->prog_we_i = 0;
  }

  uint64_t read_program(int lane, int address) override {
    top_->prog_en_i = 1;
    top_->prog_we_i = 0;
    top_->prog_lane_i = static_cast<uint8_t>(lane);
    top_->prog_addr_i = static_cast<uint16_t>(address);
    tick();
    top_->prog_en_i = 0;
    return top_->prog_rdata_o;
  }

  void write_variable(unsigned address, int64_t value) override {
    if (!top_->var_ready_o) throw std::logic_error("variable port used while busy");
    top_->var_en_i = 1;
    top_->var_we_i = 1;
    top_->var_addr_i = static_cast<uint8_t>(address);
    top_->var_wdata_i = static_cast<uint32_t>(fx::to_word(value, fx::kVariableBits));
    tick();
    top_->var_en_i = 0;
    top_->var_we_i = 0;
  }

  int64_t read_variable(unsigned address) override {
    if (!top_->var_ready_o) throw std::logic_error("variable port used while busy");
    top_->var_en_i = 1;
    top_->var_we_i = 0;
    top_->var_addr_i = static_cast<uint8_t>(address);
    tick();
    top_->var_en_i = 0;
    return fx::sign_extend(top_->var_rdata_o, fx::kVariableBits);
  }

  using MacEngineDut::run;
  golden::MacRunResult run(const RunEvents& ev) override {
    golden::MacRunResult r;
    const uint32_t sat0 = top_->saturation_count_o;
    const bool conflict0 = top_->conflict_o;
    top_->start_i = 1;
    tick();  // edge 0
    top_->start_i = 0;
    if (!top_->busy_o) throw std::runtime_error("mac_engine did not start");
    for (int edge = 1; edge < (1 << 16); ++edge) {
      top_->start_i = (edge == ev.second_start_at) ? 1 : 0;
      if (edge == ev.program_write_at) {
        top_->prog_en_i = 1;
        top_->prog_we_i = 1;
        top_->prog_lane_i = static_cast<uint8_t>(ev.program_lane);
        top_->prog_addr_i = static_cast<uint16_t>(ev.program_address);
        top_->prog_wdata_i = ev.program_word;
      }
      for (const ProgramWrite& w : ev.writes) {
        if (w.edge != edge) continue;
        top_->prog_en_i = 1;
        top_->prog_we_i = 1;
        top_->prog_lane_i = static_cast<uint8_t>(w.lane);
        top_->prog_addr_i = static_cast<uint16_t>(w.address);
        top_->prog_wdata_i = w.word;
      }
      for (int at : ev.swap_requests_at)
        if (at == edge) swap_request_ = true;
      tick();
      top_->start_i = 0;
      top_->prog_en_i = 0;
      top_->prog_we_i = 0;
      if (top_->out_valid_o)
        r.output_writes.push_back({edge, static_cast<int>(top_->out_index_o),
                                   fx::sign_extend(top_->out_word_o, fx::kVariableBits)});
      if (top_->done_o) {
        if (top_->busy_o) throw std::runtime_error("done_o while busy_o");
        r.clocks = top_->run_clocks_o;
        if (r.clocks != edge) throw std::runtime_error("run_clocks_o disagrees with the clocks counted");
        r.saturations = static_cast<int>(top_->saturation_count_o - sat0);
        r.conflict = top_->conflict_o && !conflict0;
        return r;
      }
    }
    throw std::runtime_error("mac_engine: no done within 65536 clocks");
  }

  uint32_t saturation_count() const override { return top_->saturation_count_o; }
  bool conflict() const override { return top_->conflict_o; }
  bool bank() const override { return top_->bank_o; }
  bool busy() const override { return top_->busy_o; }
  void request_swap() override { swap_request_ = true; }
  int active_bank() const override { return top_->prog_bank_o; }
  bool swap_pending() const override { return top_->prog_swap_pending_o || swap_request_; }
  uint32_t swap_count() const override { return top_->prog_swap_count_o; }

 private:
  void tick() {
    top_->prog_swap_i = swap_request_;
    top_->prog_swap_at_i = top_->start_i;   // the standalone boundary: a start
    swap_request_ = false;
    top_->clk_i = 1;
    top_->eval();
    top_->prog_swap_i = 0;
    context_->timeInc(5000);
    top_->clk_i = 0;
    top_->eval();
    context_->timeInc(5000);
  }

  int lanes_;
  bool swap_request_ = false;
  std::unique_ptr<VerilatedContext> context_;
  std::unique_ptr<V> top_;
};

std::unique_ptr<MacEngineDut> make_mac_engine(int lanes);  // 1, 2 or 4 lanes, two program banks
std::unique_ptr<MacEngineDut> make_mac_engine_one_bank();  // 1 lane, one program bank

}  // namespace amb::test
