// amb_controller.fmu: the Verilated controller HDL (verilator/amb_controller_model.h) driven by the
// bench's own HdlLoop (host/bench/hdl_loop.h), so the clocks, the skipped idle edges and the DAC
// writes are the bench's code, not a copy (docs/fmi.md).
//
// Time: the FMU's time t is bench clock t x 100 MHz. A communication step [t_k, t_k + h) is a
// whole number of samples (h = n x 50 us) starting at a sample tick: the inputs set before
// fmi2DoStep are presented to the HDL, which latches them at the tick edge t_k, and the step runs
// the edges t_k .. t_k + h - 1 (HdlLoop::run). In hil_bench the words of the tick at t_k are
// presented after the plant reached t_k and the HDL latches them at the same edge, so the same
// words in give the same DAC words at the same clocks. The outputs after the step are the DAC
// registers at its end and, per channel, the clock (from t_k) of its last write in the step: the
// plant FMU takes a word from that clock on (rounded up to its integration step), as the bench's
// plant does.
#include <array>
#include <cmath>
#include <stdexcept>

#include "amb_contract.h"
#include "bench/hdl_loop.h"
#include "fmi/unit.h"
#include "golden/fixed_point.h"
#include "model/bundle.h"

namespace amb::fmi {
namespace {

class ControllerUnit final : public Unit {
 public:
  explicit ControllerUnit(const std::string& resources) : model_dir_(resources + "/model") {
    bundle_ = model::ModelBundle::load(model_dir_);
    const plant::PlantModel& pm = bundle_->plant();
    position_base_m_ = pm.position_base_m;
    current_base_a_ = pm.current_base_a;
    const std::string pos = position_base_text(position_base_m_), cur = current_base_text(current_base_a_);

    variant_ = add({"variant", Type::kString, Causality::kParameter, Variability::kFixed, "",
                    "controller variant of controller.json: rigid, flexible_balanced, flexible_attenuating or "
                    "flexible_compensated (its program image is in resources/model)",
                    0.0, "flexible_balanced"});
    lanes_ = add({"lanes", Type::kInteger, Causality::kParameter, Variability::kFixed, "",
                  "MAC lanes of the Verilated build: 1 (the paper's hardware) or 4 (same words, earlier in the sample)",
                  1.0, ""});
    interpolator_ = add({"interpolator", Type::kString, Causality::kParameter, Variability::kFixed, "",
                         "inverse-nonlinearity interpolator of the Verilated build (used with the compensation): "
                         "sum_of_areas (hil_bench's default) or quadratic (1 lane only; hil_bench --interpolator)",
                         0.0, "sum_of_areas"});
    design_speed_ = add({"design_speed", Type::kReal, Causality::kParameter, Variability::kFixed, "rpm",
                         "rotor speed the controller design was made for: one of the speed schedule's design "
                         "speeds (0 = the standstill design)",
                         0.0, ""});
    sensor_unit_ = add({"sensor_unit", Type::kString, Causality::kParameter, Variability::kFixed, "",
                        "which sensor inputs the controller reads: pu (sensor_*_pu) or m (sensor_*_m)", 0.0, "pu"});
    for (int j = 0; j < kAxes; ++j)
      sensor_pu_[j] = add({std::string("sensor_") + kAxisNames[j] + "_pu", Type::kReal, Causality::kInput,
                           Variability::kDiscrete, "pu",
                           std::string("sensor ") + kAxisNames[j] + " position as the ADC delivers it, " + pos +
                               "; rounded to the 24-bit Q1.22 word (2^-22 pu) the HDL latches at the step's first "
                               "edge (its sample tick)",
                           0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      sensor_m_[j] = add({std::string("sensor_") + kAxisNames[j] + "_m", Type::kReal, Causality::kInput,
                          Variability::kDiscrete, "m",
                          std::string("the same position in metres (read when sensor_unit = m): divided by ") +
                              fixed(position_base_m_ * 1e6, 3) + " um, then as sensor_" + kAxisNames[j] + "_pu",
                          0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      reference_[j] = add({std::string("reference_") + kAxisNames[j] + "_pu", Type::kReal, Causality::kInput,
                           Variability::kDiscrete, "pu",
                           std::string("position reference of sensor ") + kAxisNames[j] + ", " + pos +
                               ", latched at the tick like the sensors",
                           0.0, ""});
    compensation_ = add({"compensation", Type::kBoolean, Causality::kInput, Variability::kDiscrete, "",
                         "inverse nonlinearity compensation on (needs a force-reference variant: flexible_compensated)",
                         0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      current_pu_[j] = add({std::string("current_") + kAxisNames[j] + "_pu", Type::kReal, Causality::kOutput,
                            Variability::kDiscrete, "pu",
                            std::string("current command of bearing axis ") + kAxisNames[j] +
                                " (the DAC register at the step's end), " + cur,
                            0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      current_a_[j] = add({std::string("current_") + kAxisNames[j] + "_a", Type::kReal, Causality::kOutput,
                           Variability::kDiscrete, "A",
                           std::string("the same current command in amperes (") + cur + ")", 0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      dac_word_[j] = add({std::string("dac_word_") + kAxisNames[j], Type::kInteger, Causality::kOutput,
                          Variability::kDiscrete, "",
                          std::string("the DAC register of bearing axis ") + kAxisNames[j] +
                              " as a signed 24-bit Q1.22 word (2^-22 pu a step)",
                          0.0, ""});
    for (int j = 0; j < kAxes; ++j)
      write_clock_[j] = add({std::string("dac_write_clock_") + kAxisNames[j], Type::kInteger, Causality::kOutput,
                             Variability::kDiscrete, "",
                             std::string("10 ns clocks from the step's start to the last write of DAC register ") +
                                 kAxisNames[j] + " in the step; -1: not written in the step (feed it to the plant's "
                                 "current_command_clock_" + kAxisNames[j] + ")",
                             0.0, ""});
    auto counter = [this](const char* name, const char* what) {
      return add({name, Type::kInteger, Causality::kOutput, Variability::kDiscrete, "", what, 0.0, ""});
    };
    samples_ = counter("samples", "sample ticks the HDL has taken");
    overruns_ = counter("overruns", "ticks dropped because the previous sample still ran (the HDL's counter)");
    adc_to_dac_ = counter("adc_to_dac_clocks", "10 ns clocks from the last finished sample's tick to its last DAC write");
    adc_to_dac_max_ = counter("adc_to_dac_clocks_max", "the largest adc_to_dac_clocks so far");
    compute_ = counter("compute_clocks", "10 ns clocks from the last finished sample's tick to the end of its work");
    compute_max_ = counter("compute_clocks_max", "the largest compute_clocks so far");
    mac_saturations_ = counter("mac_saturations", "saturated MAC write-backs so far");
    dac_missing_ = counter("dac_missing", "samples that ended without writing every DAC register");
  }

  void initialize(double start_time_s) override {
    if (whole_clocks(start_time_s, "start time") != 0)
      throw std::invalid_argument("start time " + number(start_time_s) +
                                  " s: the controller starts at its first sample tick, t = 0");
    const std::string variant = text(variant_);
    const double lanes = value(lanes_);
    if (lanes != 1.0 && lanes != 4.0)
      throw std::invalid_argument("lanes " + number(lanes) + ": must be 1 or 4 (the Verilated builds)");
    const std::string unit = text(sensor_unit_);
    if (unit != "pu" && unit != "m") throw std::invalid_argument("sensor_unit " + unit + ": must be pu or m");
    metres_ = unit == "m";
    bool known = false;
    std::string variants;
    for (const std::string& v : bundle_->variants()) {
      known = known || v == variant;
      variants += (variants.empty() ? "" : ", ") + v;
    }
    if (!known) throw std::invalid_argument("variant " + variant + ": no such controller (choose one of " + variants + ")");
    const double speed = value(design_speed_);
    if (!std::isfinite(speed)) throw std::invalid_argument("design_speed: must be finite");
    // The design of exactly that speed (the speed schedule's designs, host/model).
    const model::ScheduledDesign* design = nullptr;
    std::string speeds;
    for (const model::ScheduledDesign& d : bundle_->designs(variant)) {
      if (d.speed_rpm == speed) design = &d;
      speeds += (speeds.empty() ? "" : ", ") + number(d.speed_rpm);
    }
    if (!design) {
      throw std::invalid_argument("design_speed " + number(speed) + " rpm: " + variant +
                                  " has no design at that speed (design speeds: " + speeds + " rpm)");
    }
    bench::HdlLoopOptions o;
    o.lanes = static_cast<int>(lanes);
    const std::string interpolator = text(interpolator_);
    if (interpolator != "sum_of_areas" && interpolator != "quadratic")
      throw std::invalid_argument("interpolator " + interpolator + ": must be sum_of_areas or quadratic");
    o.interpolator = interpolator == "quadratic" ? verilated::Interpolator::kQuadratic
                                                 : verilated::Interpolator::kSumOfAreas;
    if (!verilated::AmbControllerModel::has_build(o.interpolator, o.lanes))
      throw std::invalid_argument("lanes " + number(lanes) + " with interpolator " + interpolator +
                                  ": no such Verilated build (4 lanes: sum_of_areas only)");
    o.program = bundle_->controller_program(variant, o.lanes, design->dir);
    o.table_dir = bundle_->interp_dir();
    o.variant = variant;
    o.skip_idle = true;  // the bench's default: the same bits as every edge evaluated
    loop_ = std::make_unique<bench::HdlLoop>(o);
    writes_.reserve(64);
    publish({-1, -1, -1, -1});
  }

  void step(double t_s, double h_s) override {
    const auto [t, h] =
        step_clocks(t_s, h_s, clock_, contract::kSampleClocks, "the controller", "samples (a multiple of 50 us)");
    std::array<int64_t, kAxes> references{};
    for (int j = 0; j < kAxes; ++j) {
      const std::string axis = kAxisNames[j];
      const double pu = metres_ ? value(sensor_m_[j]) / position_base_m_ : value(sensor_pu_[j]);
      const std::string sensor = metres_ ? "sensor_" + axis + "_m / the air gap" : "sensor_" + axis + "_pu";
      words_[static_cast<size_t>(j)] = static_cast<int32_t>(fx::word_of_pu(pu, sensor.c_str()));
      references[static_cast<size_t>(j)] = fx::word_of_pu(value(reference_[j]), ("reference_" + axis + "_pu").c_str());
    }
    const bool comp = value(compensation_) != 0.0;
    if (comp && !loop_->model().program().compensated)
      throw std::invalid_argument("compensation on: controller " + text(variant_) +
                                  " outputs currents; the compensation needs a force-reference variant "
                                  "(flexible_compensated)");
    if (!comp && loop_->model().program().compensated)
      throw std::invalid_argument("compensation off: controller " + text(variant_) +
                                  " outputs force references, which need the compensation; set compensation "
                                  "true or use a current-input variant (e.g. flexible_balanced)");
    loop_->model().set_compensation(comp);
    for (int j = 0; j < kAxes; ++j) loop_->model().set_reference_word(j, references[static_cast<size_t>(j)]);
    loop_->set_adc_words(words_);
    if (!enabled_) {
      loop_->enable();  // the next edge, t = 0, is the first tick (bench clock 0)
      enabled_ = true;
    }
    writes_.clear();
    loop_->run(h, writes_);
    std::array<int64_t, kAxes> last{-1, -1, -1, -1};
    for (const bench::DacWrite& w : writes_) last[static_cast<size_t>(w.channel)] = static_cast<int64_t>(w.clock - t);
    clock_ = t + h;
    publish(last);
  }

 private:
  void publish(const std::array<int64_t, kAxes>& last) {
    for (int j = 0; j < kAxes; ++j) {
      const int64_t word = loop_->model().dac_word(j);
      set_value(dac_word_[j], static_cast<double>(word));
      set_value(current_pu_[j], fx::pu_of_word(word));
      set_value(current_a_[j], fx::pu_of_word(word) * current_base_a_);
      set_value(write_clock_[j], static_cast<double>(last[static_cast<size_t>(j)]));
    }
    const bench::LoopCounters c = loop_->counters();
    set_value(samples_, static_cast<double>(c.samples));
    set_value(overruns_, static_cast<double>(c.overruns));
    set_value(adc_to_dac_, c.adc_to_dac_clocks_last);
    set_value(adc_to_dac_max_, c.adc_to_dac_clocks_max);
    set_value(compute_, c.compute_clocks_last);
    set_value(compute_max_, c.compute_clocks_max);
    set_value(mac_saturations_, static_cast<double>(c.mac_saturations));
    set_value(dac_missing_, static_cast<double>(c.dac_missing));
  }

  std::string model_dir_;
  std::shared_ptr<const model::ModelBundle> bundle_;
  double position_base_m_ = 0.0, current_base_a_ = 0.0;
  unsigned variant_, lanes_, interpolator_, design_speed_, sensor_unit_, compensation_;
  unsigned sensor_pu_[kAxes], sensor_m_[kAxes], reference_[kAxes];
  unsigned current_pu_[kAxes], current_a_[kAxes], dac_word_[kAxes], write_clock_[kAxes];
  unsigned samples_, overruns_, adc_to_dac_, adc_to_dac_max_, compute_, compute_max_, mac_saturations_, dac_missing_;
  std::unique_ptr<bench::HdlLoop> loop_;
  std::vector<bench::DacWrite> writes_;
  plant::Words words_{};
  bool metres_ = false, enabled_ = false;
  uint64_t clock_ = 0;
};

}  // namespace

const UnitInfo& unit_info() {
  static const UnitInfo info{
      "amb_controller",
      "amb-hil: the Verilated FPGA controller HDL of the active magnetic bearing rotor (hdl/amb_controller.sv), "
      "clock by clock at 100 MHz as in hil_bench; steps of whole 50 us samples",
      false,   // the Verilated model's state cannot be saved (built without --savable)
      50e-6, 0.01};
  return info;
}

std::unique_ptr<Unit> make_unit(const std::string& resources_dir) {
  return std::make_unique<ControllerUnit>(resources_dir);
}

}  // namespace amb::fmi
