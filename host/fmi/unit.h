// The common half of the project's FMUs (docs/fmi.md): an FMI 2.0 co-simulation unit is a table
// of scalar variables (the one source of the model description and of the value references) plus
// an initialise and a step. fmi2.cpp turns a Unit into the standard's C functions; describe.cpp
// writes modelDescription.xml from the same table, so the XML and the binary cannot disagree
// (the GUID is a hash of the table's names, types, causalities and value references).
//
// Values: Real, Integer and Boolean variables are held as doubles (integers of the project's
// ranges are exact), String variables as strings; a variable's value reference is its index in
// variables(). Parameters can be set before fmi2ExitInitializationMode only, inputs at any
// time, outputs never (fmi2.cpp enforces it).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "amb_contract.h"

namespace amb::fmi {

// The axes as the variables spell them, in the bench's order: bearing (sensor) A x, A y, B x, B y.
inline constexpr const char* kAxisNames[contract::kAxes] = {"a_x", "a_y", "b_x", "b_y"};
inline constexpr int kAxes = contract::kAxes;

enum class Type { kReal, kInteger, kBoolean, kString };
enum class Causality { kParameter, kInput, kOutput };
// discrete: changes only at communication points (sampled values, words, counters); continuous:
// a physical quantity of the plant; fixed: a parameter.
enum class Variability { kFixed, kDiscrete, kContinuous };

struct Variable {
  std::string name;
  Type type = Type::kReal;
  Causality causality = Causality::kOutput;
  Variability variability = Variability::kDiscrete;
  std::string unit;         // Real only; "" = none (a unit of UnitDefinitions in describe.cpp)
  std::string description;  // one sentence; states the scaling of every per-unit value
  double start = 0.0;       // parameters and inputs (Real, Integer, Boolean)
  std::string start_string; // String parameters
};

// What the model description says of the FMU as a whole.
struct UnitInfo {
  std::string model_identifier;  // the shared library's name and the FMU's file name
  std::string description;
  bool can_get_set_state = false;
  double default_step_s = 0.0;   // DefaultExperiment stepSize
  double default_stop_s = 0.0;   // DefaultExperiment stopTime
};

class Unit {
 public:
  virtual ~Unit() = default;
  const std::vector<Variable>& variables() const { return vars_; }
  unsigned size() const { return static_cast<unsigned>(vars_.size()); }
  double value(unsigned vr) const { return num_.at(vr); }
  const std::string& text(unsigned vr) const { return str_.at(vr); }
  void set_value(unsigned vr, double v) { num_.at(vr) = v; }
  void set_text(unsigned vr, const std::string& s) { str_.at(vr) = s; }

  // Leave initialisation mode: read the parameters, build the models, compute the outputs at the
  // start time. Throws std::exception with a one-line message naming the problem and the fix.
  virtual void initialize(double start_time_s) = 0;
  // One communication step [t, t + h): reads the inputs, writes the outputs at t + h. Throws as above.
  virtual void step(double t_s, double h_s) = 0;
  // A copy of the whole state (fmi2GetFMUstate), or null when the unit cannot save its state
  // (then UnitInfo::can_get_set_state is false).
  virtual std::unique_ptr<Unit> clone() const { return nullptr; }

 protected:
  // Adds a variable; returns its value reference.
  unsigned add(Variable v);

 private:
  std::vector<Variable> vars_;
  std::vector<double> num_;
  std::vector<std::string> str_;
};

// The identity of a unit's table: "{8-4-4-4-12 hex}" from a 128-bit FNV-1a hash of every
// variable's name, type, causality and value reference.
std::string table_guid(const Unit& unit);
// modelDescription.xml of `unit`.
std::string model_description(const Unit& unit, const UnitInfo& info);

// Each FMU's library defines these two (controller_unit.cpp, plant_unit.cpp). make_unit reads the
// FMU's resources folder (model files) and may throw as Unit::initialize.
const UnitInfo& unit_info();
std::unique_ptr<Unit> make_unit(const std::string& resources_dir);

// Helpers for the units. t (s) as a whole number of 10 ns clocks; throws std::invalid_argument
// naming `what` when t is not finite, negative, beyond 2^62 clocks or more than 1e-3 clock away
// from a whole number.
uint64_t whole_clocks(double t_s, const char* what);

// A communication step [t, t + h) in clocks, for a unit (`who`, e.g. "the plant") that is at
// clock `now` and steps a whole number of `grain` clocks (`grains` names them in the error, e.g.
// "samples (a multiple of 50 us)"). Throws std::invalid_argument naming the problem.
struct StepClocks {
  uint64_t t, h;
};
StepClocks step_clocks(double t_s, double h_s, uint64_t now, uint64_t grain, const char* who,
                       const std::string& grains);

// v with `digits` decimals (the scalings the descriptions state).
std::string fixed(double v, int digits);
// v with up to 10 significant digits, as %.10g prints it (the values in error messages: 10 ns in 100 s).
std::string number(double v);
// The per-unit bases as the descriptions state them: "1 pu = 1234.567 um (the air gap)",
// "1 pu = 2.5000 A (the maximum control current)".
std::string position_base_text(double position_base_m);
std::string current_base_text(double current_base_a);

}  // namespace amb::fmi
