#include "plant_emulator_model.h"

#include <cmath>
#include <stdexcept>

#include "Vplant_emulator_l1.h"
#include "Vplant_emulator_l2.h"
#include "Vplant_emulator_l4.h"
#include "golden/fixed_point.h"
#include "verilated.h"
#include "verilated_fst_c.h"

namespace amb::verilated {

// The part that knows the Verilated class; the clock loops live here, so there is one virtual
// call per host operation, none per clock.
struct PlantEmulatorModel::Core {
  virtual ~Core() = default;
  virtual void reset() = 0;
  virtual void write_variable(unsigned address, int64_t word) = 0;
  virtual int64_t read_variable(unsigned address) = 0;
  virtual PlantUpdate update(std::vector<int64_t>& outputs) = 0;
  virtual void start_update() = 0;
  virtual void tick(int clocks, std::vector<int64_t>& outputs) = 0;
  virtual bool busy() const = 0;
  virtual const PlantUpdate& last_update() const = 0;
  virtual void write_program(int lane, int address, uint64_t word) = 0;
  virtual uint64_t read_program(int lane, int address) = 0;
  virtual uint64_t clocks() const = 0;
  virtual uint32_t saturation_count() const = 0;
};

namespace {

constexpr unsigned kInputBase = 0x80;   // logical addresses, hdl/mac_engine.sv
constexpr unsigned kOutputBase = 0xC0;
constexpr int kMaxUpdateClocks = 1 << 16;

template <class V>
class CoreImpl final : public PlantEmulatorModel::Core {
 public:
  explicit CoreImpl(const std::string& fst_path)
      : context_(std::make_unique<VerilatedContext>()) {
    context_->traceEverOn(!fst_path.empty());
    top_ = std::make_unique<V>(context_.get(), "plant_emulator");
    if (!fst_path.empty()) {
      trace_ = std::make_unique<VerilatedFstC>();
      top_->trace(trace_.get(), 99);
      trace_->open(fst_path.c_str());
    }
    top_->clk_i = 0;
    top_->update_i = 0;
    top_->var_en_i = 0;
    top_->var_we_i = 0;
    top_->prog_en_i = 0;
    top_->prog_we_i = 0;
    reset();
  }

  ~CoreImpl() override {
    top_->final();
    if (trace_) trace_->close();
  }

  void reset() override {
    in_update_ = false;
    top_->update_i = 0;
    top_->rst_ni = 0;
    top_->eval();
    tick();
    top_->rst_ni = 1;
    tick();
  }

  void write_variable(unsigned address, int64_t word) override {
    require_idle();
    top_->var_en_i = 1;
    top_->var_we_i = 1;
    top_->var_addr_i = address;
    top_->var_wdata_i = static_cast<uint32_t>(fx::to_word(word, fx::kVariableBits));
    tick();
    top_->var_en_i = 0;
    top_->var_we_i = 0;
  }

  int64_t read_variable(unsigned address) override {
    require_idle();
    top_->var_en_i = 1;
    top_->var_we_i = 0;
    top_->var_addr_i = address;
    tick();
    top_->var_en_i = 0;
    return fx::sign_extend(top_->var_rdata_o, fx::kVariableBits);
  }

  PlantUpdate update(std::vector<int64_t>& outputs) override {
    start_update();
    tick(1, outputs);   // edge 0: the update is taken
    for (int n = 0; n < kMaxUpdateClocks && in_update_; ++n) tick(1, outputs);
    if (in_update_) throw std::runtime_error("plant_emulator: no done within 65536 clocks (corrupt program image?)");
    return last_;
  }

  void start_update() override {
    require_idle();
    if (top_->update_i) throw std::logic_error("plant_emulator: update already requested");
    top_->update_i = 1;
  }

  void tick(int clocks, std::vector<int64_t>& outputs) override {
    for (int n = 0; n < clocks; ++n) {
      tick();
      if (top_->update_i) {   // this edge took the update (edge 0)
        top_->update_i = 0;
        in_update_ = true;
        edge_ = 0;
        saturations_at_start_ = top_->saturation_count_o;
        last_ = PlantUpdate{};
        continue;
      }
      if (!in_update_) continue;
      ++edge_;
      if (top_->output_valid_o) {
        const unsigned index = top_->output_index_o;
        if (index < outputs.size()) outputs[index] = fx::sign_extend(top_->output_word_o, fx::kVariableBits);
        last_.outputs_ready_clock = edge_;
      }
      if (top_->done_o) {
        last_.clocks = top_->update_clocks_o;
        last_.saturations = static_cast<int>(top_->saturation_count_o - saturations_at_start_);
        last_.conflict = top_->conflict_o;
        in_update_ = false;
      }
    }
  }

  bool busy() const override { return in_update_ || top_->update_i; }
  const PlantUpdate& last_update() const override { return last_; }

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

  uint64_t clocks() const override { return clocks_; }
  uint32_t saturation_count() const override { return top_->saturation_count_o; }

 private:
  void require_idle() const {
    if (!top_->var_ready_o || in_update_ || top_->update_i)
      throw std::logic_error("plant_emulator: variable port used while an update is running");
  }

  // One 10 ns clock: rising edge, then falling edge (5 ns each, time in ps).
  void tick() {
    top_->clk_i = 1;
    top_->eval();
    context_->timeInc(5000);
    if (trace_) trace_->dump(context_->time());
    top_->clk_i = 0;
    top_->eval();
    context_->timeInc(5000);
    if (trace_) trace_->dump(context_->time());
    ++clocks_;
  }

  std::unique_ptr<VerilatedContext> context_;
  std::unique_ptr<V> top_;
  std::unique_ptr<VerilatedFstC> trace_;
  uint64_t clocks_ = 0;
  bool in_update_ = false;          // between the edge that took the update and done_o
  int edge_ = 0;                    // clock edges since that edge
  uint32_t saturations_at_start_ = 0;
  PlantUpdate last_;
};

int find(const std::vector<std::string>& list, const std::string& name, const char* what) {
  for (std::size_t i = 0; i < list.size(); ++i)
    if (list[i] == name) return static_cast<int>(i);
  throw std::out_of_range(std::string("plant_emulator: no ") + what + " named '" + name + "'");
}

void check_index(int i, std::size_t n, const char* what) {
  if (i < 0 || static_cast<std::size_t>(i) >= n)
    throw std::out_of_range(std::string("plant_emulator: ") + what + " " + std::to_string(i) +
                            " out of range (there are " + std::to_string(n) + ")");
}

}  // namespace

PlantEmulatorModel::PlantEmulatorModel(const model::PlantProgram& program, const std::string& fst_path)
    : info_(program) {
  const int lanes = info_.lanes();
  if (lanes != 1 && lanes != 2 && lanes != 4)
    throw std::invalid_argument("PlantEmulatorModel: lanes must be 1, 2 or 4, got " + std::to_string(lanes));
  switch (lanes) {
    case 1: core_ = std::make_unique<CoreImpl<Vplant_emulator_l1>>(fst_path); break;
    case 2: core_ = std::make_unique<CoreImpl<Vplant_emulator_l2>>(fst_path); break;
    default: core_ = std::make_unique<CoreImpl<Vplant_emulator_l4>>(fst_path); break;
  }
  outputs_.assign(info_.outputs.size(), 0);
}

PlantEmulatorModel::~PlantEmulatorModel() = default;

std::string PlantEmulatorModel::image_dir(int lanes) {
  return std::string(AMB_PLANT_EMULATOR_IMAGES) + "/lanes" + std::to_string(lanes);
}

int PlantEmulatorModel::lanes() const { return static_cast<int>(info_.lane_lengths.size()); }
const model::PlantProgram& PlantEmulatorModel::program() const { return info_; }
int PlantEmulatorModel::input_index(const std::string& name) const { return find(info_.inputs, name, "input"); }
int PlantEmulatorModel::output_index(const std::string& name) const { return find(info_.outputs, name, "output"); }

void PlantEmulatorModel::reset() {
  core_->reset();
  std::fill(outputs_.begin(), outputs_.end(), 0);
}

int64_t PlantEmulatorModel::to_word(double pu) { return fx::word_of_pu(pu, "plant_emulator"); }

void PlantEmulatorModel::set_input_word(int i, int64_t word) {
  check_index(i, info_.inputs.size(), "input");
  core_->write_variable(kInputBase + static_cast<unsigned>(i), word);
}
void PlantEmulatorModel::set_input(int i, double pu) { set_input_word(i, to_word(pu)); }

void PlantEmulatorModel::set_state_word(int i, int64_t word) {
  check_index(i, info_.states.size(), "state");
  core_->write_variable(static_cast<unsigned>(i), word);
}
void PlantEmulatorModel::set_state(int i, double pu) { set_state_word(i, to_word(pu)); }

int64_t PlantEmulatorModel::state_word(int i) {
  check_index(i, info_.states.size(), "state");
  return core_->read_variable(static_cast<unsigned>(i));
}

int64_t PlantEmulatorModel::output_word(int i) const {
  check_index(i, outputs_.size(), "output");
  return outputs_[static_cast<std::size_t>(i)];
}

int64_t PlantEmulatorModel::output_word_from_ram(int i) {
  check_index(i, info_.outputs.size(), "output");
  return core_->read_variable(kOutputBase + static_cast<unsigned>(i));
}

PlantUpdate PlantEmulatorModel::update() { return core_->update(outputs_); }
void PlantEmulatorModel::start_update() { core_->start_update(); }
void PlantEmulatorModel::tick(int clocks) { core_->tick(clocks, outputs_); }
bool PlantEmulatorModel::busy() const { return core_->busy(); }
const PlantUpdate& PlantEmulatorModel::last_update() const { return core_->last_update(); }

void PlantEmulatorModel::write_program_word(int lane, int address, uint64_t word) {
  check_index(lane, static_cast<std::size_t>(lanes()), "lane");
  check_index(address, kProgramDepth, "program address");
  core_->write_program(lane, address, word);
}

uint64_t PlantEmulatorModel::read_program_word(int lane, int address) {
  check_index(lane, static_cast<std::size_t>(lanes()), "lane");
  check_index(address, kProgramDepth, "program address");
  return core_->read_program(lane, address);
}

uint64_t PlantEmulatorModel::clocks() const { return core_->clocks(); }
uint32_t PlantEmulatorModel::saturation_count() const { return core_->saturation_count(); }

}  // namespace amb::verilated
