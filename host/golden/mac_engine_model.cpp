#include "golden/mac_engine_model.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "golden/fixed_point.h"

namespace amb::golden {

namespace {
constexpr int kCoefBits = fx::kCoefficientBits;

uint64_t mask(int bits) { return bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << bits) - 1; }
}  // namespace

MacInstruction MacInstruction::decode(uint64_t word, const MacLayout& layout) {
  const int a = layout.address_bits();
  MacInstruction ins;
  ins.coefficient = fx::sign_extend(word & mask(kCoefBits), kCoefBits);
  ins.source = static_cast<unsigned>((word >> kCoefBits) & mask(a));
  ins.destination = static_cast<unsigned>((word >> (kCoefBits + a)) & mask(a));
  ins.row_end = (word >> (kCoefBits + 2 * a)) & 1u;
  ins.stop = (word >> (kCoefBits + 2 * a + 1)) & 1u;
  return ins;
}

uint64_t MacInstruction::encode(const MacLayout& layout) const {
  const int a = layout.address_bits();
  return (uint64_t{stop} << (kCoefBits + 2 * a + 1)) | (uint64_t{row_end} << (kCoefBits + 2 * a)) |
         ((uint64_t{destination} & mask(a)) << (kCoefBits + a)) |
         ((uint64_t{source} & mask(a)) << kCoefBits) | fx::to_word(coefficient, kCoefBits);
}

MacEngineModel::MacEngineModel(MacLayout layout) : layout_(layout) {
  if (layout_.lanes < 1 || layout_.prog_depth < 2 || layout_.index_bits < 2 ||
      (layout_.prog_banks != 1 && layout_.prog_banks != 2))
    throw std::invalid_argument("MacEngineModel: lanes >= 1, prog_depth >= 2, prog_banks 1 or 2, index_bits >= 2");
  programs_.assign(layout_.prog_banks,
                   std::vector<std::vector<uint64_t>>(layout_.lanes, std::vector<uint64_t>(layout_.prog_depth, 0)));
  variables_.assign(std::size_t{4} << layout_.index_bits, 0);
}

void MacEngineModel::load_program(int lane, const std::vector<uint64_t>& words) {
  if (lane < 0 || lane >= layout_.lanes) throw std::invalid_argument("load_program: no such lane");
  if (static_cast<int>(words.size()) > layout_.prog_depth)
    throw std::invalid_argument("load_program: " + std::to_string(words.size()) +
                                " words do not fit a program RAM of " +
                                std::to_string(layout_.prog_depth));
  auto& p = host_bank(lane);
  std::fill(p.begin(), p.end(), 0);
  for (std::size_t n = 0; n < words.size(); ++n) {
    if (words[n] & ~mask(layout_.instruction_bits()))
      throw std::invalid_argument("load_program: word " + std::to_string(n) + " is wider than " +
                                  std::to_string(layout_.instruction_bits()) + " bits");
    p[n] = words[n];
  }
}

void MacEngineModel::load_program_memh(int lane, const std::string& path) {
  load_program(lane, read_memh(path, layout_.instruction_bits(), layout_.prog_depth));
}

std::vector<uint64_t>& MacEngineModel::host_bank(int lane) {
  return programs_[static_cast<std::size_t>(layout_.prog_banks == 2 ? 1 - active_bank_ : 0)].at(lane);
}

void MacEngineModel::write_program_word(int lane, int address, uint64_t word) {
  host_bank(lane).at(address) = word & mask(layout_.instruction_bits());
}

uint64_t MacEngineModel::program_word(int lane, int address) const {
  return programs_[static_cast<std::size_t>(layout_.prog_banks == 2 ? 1 - active_bank_ : 0)].at(lane).at(address);
}

uint64_t MacEngineModel::active_program_word(int lane, int address) const {
  return programs_[static_cast<std::size_t>(active_bank_)].at(lane).at(address);
}

void MacEngineModel::request_swap() {
  if (layout_.prog_banks == 2) swap_pending_ = true;
}

void MacEngineModel::swap_boundary() {
  if (!swap_pending_) return;
  swap_pending_ = false;
  active_bank_ = 1 - active_bank_;
  ++swap_count_;
}

unsigned MacEngineModel::physical(unsigned logical, bool write_back) const {
  const int ib = layout_.index_bits;
  const unsigned index = logical & static_cast<unsigned>(mask(ib));
  if ((logical >> ib) & 1u) return (2u << ib) | index;              // io region
  const unsigned bank = (write_back ? !bank_ : bank_) ? 1u : 0u;     // x[k+1] : x[k]
  return (bank << ib) | index;
}

void MacEngineModel::write_variable(unsigned logical_address, int64_t value) {
  variables_.at(physical(logical_address, false)) =
      fx::sign_extend(fx::to_word(value, fx::kVariableBits), fx::kVariableBits);
}

int64_t MacEngineModel::read_variable(unsigned logical_address) const {
  return variables_.at(physical(logical_address, false));
}

MacRunResult MacEngineModel::run() {
  struct Write {
    int lane;
    unsigned destination;
    int64_t word;
    bool saturated;
  };
  swap_boundary();   // the start edge: a pending swap happens before the first fetch
  const auto& programs = programs_[static_cast<std::size_t>(active_bank_)];
  MacRunResult result;
  // Pending writes by edge; reads of edge t happen before the writes of edge t.
  std::map<int, std::vector<Write>> writes;
  std::vector<std::vector<MacInstruction>> code(layout_.lanes);
  int run_end = 0;
  for (int lane = 0; lane < layout_.lanes; ++lane) {
    for (int pc = 0; pc < layout_.prog_depth; ++pc) {
      code[lane].push_back(MacInstruction::decode(programs[lane][pc], layout_));
      if (code[lane].back().stop) break;
    }
    // the lane is busy up to the accumulate edge of its last instruction and the write-back of its
    // last row_end, whichever comes later
    const int last = static_cast<int>(code[lane].size()) - 1;
    run_end = std::max(run_end, last + kAccumulateDelay);
    for (int n = last; n >= 0 && n + kWriteBackDelay > last + kAccumulateDelay; --n)
      if (code[lane][n].row_end) run_end = std::max(run_end, n + kWriteBackDelay);
  }
  std::vector<int64_t> sum(layout_.lanes, 0);
  std::vector<bool> row_open(layout_.lanes, false);
  for (int edge = kOperandReadDelay; edge <= run_end; ++edge) {
    for (int lane = 0; lane < layout_.lanes; ++lane) {
      const int n = edge - kOperandReadDelay;
      if (n >= static_cast<int>(code[lane].size())) continue;
      const MacInstruction& ins = code[lane][n];
      const int64_t operand = variables_[physical(ins.source, false)];
      if (!row_open[lane]) sum[lane] = 0;
      sum[lane] += ins.coefficient * operand;
      row_open[lane] = !ins.row_end;
      if (ins.row_end) {
        bool saturated = false;
        const int64_t word =
            fx::saturate(fx::round_shift(sum[lane], fx::kFractionBits), fx::kVariableBits, &saturated);
        writes[n + kWriteBackDelay].push_back({lane, ins.destination, word, saturated});
      }
    }
    auto it = writes.find(edge);
    if (it == writes.end()) continue;
    const Write& w = it->second.front();  // lanes were visited in order: the lowest lane wins
    if (it->second.size() > 1) result.conflict = true;
    variables_[physical(w.destination, true)] = w.word;
    if (w.saturated) ++result.saturations;
    if (((w.destination >> (layout_.index_bits - 1)) & 3u) == 3u)
      result.output_writes.push_back(
          {edge, static_cast<int>(w.destination & mask(layout_.index_bits - 1)), w.word});
    writes.erase(it);
  }
  result.clocks = run_end;
  saturation_count_ += static_cast<uint32_t>(result.saturations);
  conflict_ = conflict_ || result.conflict;
  bank_ = !bank_;
  return result;
}

std::vector<uint64_t> read_memh(const std::string& path, int bits, int depth) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the .memh image");
  std::vector<uint64_t> words;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto comment = line.find("//");
    if (comment != std::string::npos) line.erase(comment);
    std::istringstream ss(line);
    std::string token, extra;
    if (!(ss >> token)) continue;
    uint64_t w = 0;
    std::size_t used = 0;
    // hex digits only, one word a line (stoull alone would take "0x1f", "+1f" and ignore a 2nd word)
    if (token.find_first_not_of("0123456789abcdefABCDEF") == std::string::npos && !(ss >> extra)) {
      try {
        w = std::stoull(token, &used, 16);
      } catch (const std::exception&) {
        used = 0;
      }
    }
    if (used != token.size())
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": '" + line + "' is not a hex word");
    if (w & ~mask(bits))
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": " + token + " does not fit " +
                               std::to_string(bits) + " bits");
    words.push_back(w);
  }
  if (depth >= 0 && static_cast<int>(words.size()) != depth)
    throw std::runtime_error(path + ": " + std::to_string(words.size()) + " words, expected " +
                             std::to_string(depth) + " (regenerate it with python -m gen build)");
  return words;
}

}  // namespace amb::golden
