// Golden model of hdl/mac_engine.sv: bit-exact values, saturations, conflicts and clock counts.
//
// It executes the same instruction words (see the header of hdl/mac_engine.sv) over the same
// variable memory (two state banks and the io region), with the engine's timing (hdl/mac_lane.sv):
// instruction n of a lane reads its operand at clock edge n + kOperandReadDelay after start (before
// that edge's writes: the RAM is read-first), enters the accumulator at edge n + kAccumulateDelay
// and, on row_end, is written back at edge n + kWriteBackDelay (3, 8, 11: config/hardware.toml);
// two write-backs at one edge are a conflict (the lowest lane is written).
// Arithmetic is amb::fx (fixed_point.h): exact products and
// sums, round_shift by 22 (round half up), saturate to 24 bits. The accumulator of the HDL has
// 52 + log2(prog_depth) bits and a row has at most prog_depth terms of magnitude <= 2^50, so it
// never wraps; neither does the int64 sum here.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "amb_contract.h"

namespace amb::golden {

// Parameters of one mac_engine instance (its HDL parameters LANES, PROG_DEPTH, PROG_BANKS,
// INDEX_BITS).
struct MacLayout {
  int lanes = 1;
  int prog_depth = 1024;   // words of one program bank
  int index_bits = 7;
  int prog_banks = 1;      // 1, or 2: active + shadow bank (amb_controller); last, so {lanes,
                           // depth, index bits} initialisers keep their meaning

  int address_bits() const { return index_bits + 1; }
  int instruction_bits() const { return 28 + 2 * address_bits() + 2; }
  int max_states() const { return 1 << index_bits; }
  int max_io() const { return 1 << (index_bits - 1); }
  // Logical addresses (hdl/mac_engine.sv): 0iiiiiii state, 10iiiiii input, 11iiiiii output.
  unsigned state_address(int i) const { return static_cast<unsigned>(i); }
  unsigned input_address(int i) const { return (2u << (index_bits - 1)) | static_cast<unsigned>(i); }
  unsigned output_address(int i) const { return (3u << (index_bits - 1)) | static_cast<unsigned>(i); }
};

struct MacInstruction {
  int64_t coefficient = 0;   // 28-bit Q22
  unsigned source = 0;       // logical address
  unsigned destination = 0;  // logical address
  bool row_end = false;
  bool stop = false;

  static MacInstruction decode(uint64_t word, const MacLayout& layout);
  uint64_t encode(const MacLayout& layout) const;
};

// One output write, as the engine's out_valid_o strobe shows it.
struct MacOutputWrite {
  int edge;       // clock edge after start at which it was written
  int index;      // output number
  int64_t word;   // 24-bit signed
};

struct MacRunResult {
  int clocks = 0;            // run_clocks_o
  int saturations = 0;       // saturated write-backs in this run
  bool conflict = false;     // two lanes wrote at one edge in this run
  std::vector<MacOutputWrite> output_writes;  // in time order
};

class MacEngineModel {
 public:
  // Instruction n of a lane reads its operand at clock edge n + kOperandReadDelay after start,
  // enters the accumulator at n + kAccumulateDelay and is written back at n + kWriteBackDelay.
  static constexpr int kOperandReadDelay = contract::kOperandReadDelay;
  static constexpr int kAccumulateDelay = contract::kAccumulateDelay;
  static constexpr int kWriteBackDelay = contract::kWriteBackDelay;
  // Clocks of a run minus the length of its longest lane when that ends with a row_end.
  static constexpr int kPipelineOverhead = contract::kPipelineOverhead;

  explicit MacEngineModel(MacLayout layout);

  const MacLayout& layout() const { return layout_; }

  // Program RAM of a lane as the host port (port B of the HDL) reaches it: with one bank the bank
  // the engine runs from, with two banks the shadow bank. load_program zero-fills the rest of the
  // bank and throws std::invalid_argument when the words do not fit (count or width).
  void load_program(int lane, const std::vector<uint64_t>& words);
  // A .memh image as gen/emit.py writes it: exactly prog_depth words (throws otherwise).
  void load_program_memh(int lane, const std::string& path);
  void write_program_word(int lane, int address, uint64_t word);
  uint64_t program_word(int lane, int address) const;
  // The bank the engine runs from (what a run executes), for either layout.
  uint64_t active_program_word(int lane, int address) const;

  // Program banks (prog_banks = 2; with one bank request_swap() does nothing, as prog_swap_i).
  // request_swap() = a prog_swap_i pulse: pending until a boundary. swap_boundary() = an idle
  // edge with prog_swap_at_i high: a pending swap is done. run() is a start, which standalone is
  // the boundary (prog_swap_at_i = start_i): it does a pending swap first, then runs the new set.
  void request_swap();
  void swap_boundary();
  int active_bank() const { return active_bank_; }
  bool swap_pending() const { return swap_pending_; }
  uint32_t swap_count() const { return swap_count_; }

  // Host variable port (logical addresses; states are those of the bank holding x[k]). Like the
  // 24-bit port of the HDL, a value is taken modulo 2^24 (two's complement).
  void write_variable(unsigned logical_address, int64_t value);
  int64_t read_variable(unsigned logical_address) const;
  void set_state(int i, int64_t v) { write_variable(layout_.state_address(i), v); }
  void set_input(int i, int64_t v) { write_variable(layout_.input_address(i), v); }
  int64_t state(int i) const { return read_variable(layout_.state_address(i)); }
  int64_t input(int i) const { return read_variable(layout_.input_address(i)); }
  int64_t output(int i) const { return read_variable(layout_.output_address(i)); }

  // One start-to-done run.
  MacRunResult run();

  bool bank() const { return bank_; }
  uint32_t saturation_count() const { return saturation_count_; }
  bool conflict() const { return conflict_; }

 private:
  unsigned physical(unsigned logical, bool write_back) const;

  std::vector<uint64_t>& host_bank(int lane);

  MacLayout layout_;
  std::vector<std::vector<std::vector<uint64_t>>> programs_;   // [bank][lane][address]
  int active_bank_ = 0;
  bool swap_pending_ = false;
  uint32_t swap_count_ = 0;
  std::vector<int64_t> variables_;  // physical: {region(2), index}
  bool bank_ = false;
  uint32_t saturation_count_ = 0;
  bool conflict_ = false;
};

// Reads a .memh image (one hex word a line, `//` comments); throws std::runtime_error naming the
// file when a line is not hex, a word is wider than `bits`, or the count differs from `depth`
// (depth < 0: any count).
std::vector<uint64_t> read_memh(const std::string& path, int bits, int depth);

}  // namespace amb::golden
