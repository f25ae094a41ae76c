#include "fmi/unit.h"

#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <stdexcept>

#include "amb_contract.h"

namespace amb::fmi {

unsigned Unit::add(Variable v) {
  vars_.push_back(std::move(v));
  num_.push_back(vars_.back().start);
  str_.push_back(vars_.back().start_string);
  return static_cast<unsigned>(vars_.size() - 1);
}

namespace {

const char* type_name(Type t) {
  switch (t) {
    case Type::kReal: return "Real";
    case Type::kInteger: return "Integer";
    case Type::kBoolean: return "Boolean";
    case Type::kString: return "String";
  }
  return "";
}

const char* causality_name(Causality c) {
  switch (c) {
    case Causality::kParameter: return "parameter";
    case Causality::kInput: return "input";
    case Causality::kOutput: return "output";
  }
  return "";
}

const char* variability_name(Variability v) {
  switch (v) {
    case Variability::kFixed: return "fixed";
    case Variability::kDiscrete: return "discrete";
    case Variability::kContinuous: return "continuous";
  }
  return "";
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// v as the model description writes it: every digit of the double.
std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The units a variable may carry, in SI base units (FMI 2.0 UnitDefinitions).
struct UnitDefinition {
  const char* name;
  const char* base;  // BaseUnit attributes
};
const UnitDefinition kUnits[] = {
    {"m", R"(m="1")"},
    {"A", R"(A="1")"},
    {"N", R"(kg="1" m="1" s="-2")"},
    {"s", R"(s="1")"},
    {"rpm", R"(s="-1" factor="0.10471975511965977")"},  // 2 pi / 60 rad/s
    {"pu", ""},                                         // dimensionless: its base is in the description
};

}  // namespace

std::string table_guid(const Unit& unit) {
  // 128-bit FNV-1a (offset basis and prime of the 128-bit variant), as two 64-bit halves.
  unsigned __int128 h = (static_cast<unsigned __int128>(0x6c62272e07bb0142ULL) << 64) | 0x62b821756295c58dULL;
  const unsigned __int128 prime = (static_cast<unsigned __int128>(0x0000000001000000ULL) << 64) | 0x000000000000013BULL;
  auto feed = [&](const std::string& s) {
    for (unsigned char c : s) {
      h ^= c;
      h *= prime;
    }
    h ^= 0xff;
    h *= prime;
  };
  for (unsigned vr = 0; vr < unit.size(); ++vr) {
    const Variable& v = unit.variables()[vr];
    feed(v.name);
    feed(type_name(v.type));
    feed(causality_name(v.causality));
    feed(std::to_string(vr));
  }
  const auto hi = static_cast<uint64_t>(h >> 64), lo = static_cast<uint64_t>(h);
  char buf[64];
  std::snprintf(buf, sizeof buf, "{%08x-%04x-%04x-%04x-%012llx}", static_cast<unsigned>(hi >> 32),
                static_cast<unsigned>((hi >> 16) & 0xffff), static_cast<unsigned>(hi & 0xffff),
                static_cast<unsigned>(lo >> 48), static_cast<unsigned long long>(lo & 0xffffffffffffULL));
  return buf;
}

std::string model_description(const Unit& unit, const UnitInfo& info) {
  std::ostringstream x;
  x << R"(<?xml version="1.0" encoding="UTF-8"?>)" << "\n"
    << R"(<fmiModelDescription fmiVersion="2.0" modelName=")" << info.model_identifier << R"(" guid=")"
    << table_guid(unit) << R"(" description=")" << xml_escape(info.description)
    << R"(" generationTool="amb-hil host/fmi" variableNamingConvention="flat" numberOfEventIndicators="0">)"
    << "\n";
  x << R"(  <CoSimulation modelIdentifier=")" << info.model_identifier
    << R"(" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false")"
    << R"( maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false")"
    << R"( canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate=")"
    << (info.can_get_set_state ? "true" : "false") << R"(" canSerializeFMUstate="false")"
    << R"( providesDirectionalDerivative="false"/>)" << "\n";
  std::set<std::string> used;
  for (const Variable& v : unit.variables())
    if (v.type == Type::kReal && !v.unit.empty()) used.insert(v.unit);
  if (!used.empty()) {
    x << "  <UnitDefinitions>\n";
    for (const UnitDefinition& u : kUnits) {
      if (!used.count(u.name)) continue;
      used.erase(u.name);
      x << R"(    <Unit name=")" << u.name << "\">";
      if (*u.base) x << "<BaseUnit " << u.base << "/>";
      x << "</Unit>\n";
    }
    if (!used.empty()) throw std::logic_error("model_description: unit " + *used.begin() + " has no definition");
    x << "  </UnitDefinitions>\n";
  }
  x << R"(  <DefaultExperiment startTime="0" stopTime=")" << exact(info.default_stop_s) << R"(" stepSize=")"
    << exact(info.default_step_s) << R"("/>)" << "\n";
  x << "  <ModelVariables>\n";
  std::vector<unsigned> outputs;
  for (unsigned vr = 0; vr < unit.size(); ++vr) {
    const Variable& v = unit.variables()[vr];
    x << "    <!-- index " << vr + 1 << " -->\n";
    x << R"(    <ScalarVariable name=")" << xml_escape(v.name) << R"(" valueReference=")" << vr
      << R"(" description=")" << xml_escape(v.description) << R"(" causality=")" << causality_name(v.causality)
      << R"(" variability=")" << variability_name(v.variability) << "\"";
    if (v.causality == Causality::kParameter) x << R"( initial="exact")";
    x << ">\n      <" << type_name(v.type);
    if (v.type == Type::kReal && !v.unit.empty()) x << R"( unit=")" << v.unit << "\"";
    if (v.causality != Causality::kOutput) {
      x << R"( start=")";
      switch (v.type) {
        case Type::kReal: x << exact(v.start); break;
        case Type::kInteger: x << static_cast<long long>(v.start); break;
        case Type::kBoolean: x << (v.start != 0.0 ? "true" : "false"); break;
        case Type::kString: x << xml_escape(v.start_string); break;
      }
      x << "\"";
    } else {
      outputs.push_back(vr + 1);
    }
    x << "/>\n    </ScalarVariable>\n";
  }
  x << "  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n";
  for (unsigned i : outputs) x << R"(      <Unknown index=")" << i << R"("/>)" << "\n";
  x << "    </Outputs>\n    <InitialUnknowns>\n";
  for (unsigned i : outputs) x << R"(      <Unknown index=")" << i << R"("/>)" << "\n";
  x << "    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n";
  return x.str();
}

uint64_t whole_clocks(double t_s, const char* what) {
  const double clocks = t_s * static_cast<double>(contract::kClockHz);
  if (!std::isfinite(clocks) || clocks < -1e-3)
    throw std::invalid_argument(std::string(what) + " " + number(t_s) + " s: must be finite and >= 0");
  if (clocks > 0x1p62)
    throw std::invalid_argument(std::string(what) + " " + number(t_s) + " s: beyond the 2^62 clocks (" +
                                number(0x1p62 / static_cast<double>(contract::kClockHz)) + " s) a unit counts");
  const double r = std::round(clocks);
  if (std::fabs(clocks - r) > 1e-3)
    throw std::invalid_argument(std::string(what) + " " + number(t_s) +
                                " s: not a whole number of 10 ns clocks (give a multiple of 1e-8 s)");
  return static_cast<uint64_t>(r);
}

StepClocks step_clocks(double t_s, double h_s, uint64_t now, uint64_t grain, const char* who,
                       const std::string& grains) {
  const StepClocks s{whole_clocks(t_s, "communication point"), whole_clocks(h_s, "step size")};
  if (s.t != now)
    throw std::invalid_argument("communication point " + number(t_s) + " s: " + who + " is at " +
                                number(static_cast<double>(now) / static_cast<double>(contract::kClockHz)) +
                                " s (steps follow each other; no rollback)");
  if (s.h == 0 || s.h % grain != 0)
    throw std::invalid_argument("step size " + number(h_s) + " s: must be a whole number of " + grains);
  return s;
}

std::string fixed(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string position_base_text(double position_base_m) {
  return "1 pu = " + fixed(position_base_m * 1e6, 3) + " um (the air gap)";
}

std::string current_base_text(double current_base_a) {
  return "1 pu = " + fixed(current_base_a, 4) + " A (the maximum control current)";
}

}  // namespace amb::fmi
