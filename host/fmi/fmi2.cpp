// The FMI 2.0 co-simulation C interface of a Unit (fmi/unit.h), against the standard's headers
// (fmi2Functions.h as FMPy ships them). Every function catches what the unit throws, logs it
// through the importer's logger (one line, category "logError") and returns fmi2Error; a call in
// the wrong state or on a variable of the wrong causality is an error too, never ignored.
#include <cstdarg>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>

#include "fmi/unit.h"
#include "fmi2Functions.h"

namespace {

using amb::fmi::Causality;
using amb::fmi::Type;
using amb::fmi::Unit;

enum class State { kInstantiated, kInitialization, kStepping, kTerminated, kError };

struct Instance {
  std::string name, resources;
  fmi2CallbackFunctions callbacks{};
  bool logging = false;
  std::unique_ptr<Unit> unit;
  State state = State::kInstantiated;
  double start_time = 0.0, time = 0.0;

  void log(fmi2Status status, const char* category, const std::string& message) const {
    if (callbacks.logger) callbacks.logger(callbacks.componentEnvironment, name.c_str(), status, category, "%s",
                                           message.c_str());
  }
  fmi2Status fail(const std::string& message) {
    log(fmi2Error, "logError", message);
    return fmi2Error;
  }
};

Instance* of(fmi2Component c) { return static_cast<Instance*>(c); }

// "file:///a/b%20c" or "file:/a/b" -> "/a/b c"; a plain path is taken as it is.
std::string path_of_uri(const char* uri) {
  std::string s = uri ? uri : "";
  if (s.rfind("file://", 0) == 0) s = s.substr(7);
  else if (s.rfind("file:", 0) == 0) s = s.substr(5);
  if (s.rfind("localhost/", 0) == 0) s = s.substr(9);
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size()) {
      out += static_cast<char>(std::strtol(s.substr(i + 1, 2).c_str(), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  return out;
}

// Checks the value references and the causality of a set; sets nothing if one is wrong.
fmi2Status check_set(Instance* in, const fmi2ValueReference vr[], size_t n, Type type) {
  for (size_t i = 0; i < n; ++i) {
    if (vr[i] >= in->unit->size()) return in->fail("no variable with value reference " + std::to_string(vr[i]));
    const amb::fmi::Variable& v = in->unit->variables()[vr[i]];
    if (v.type != type) return in->fail(v.name + " is not of the type set");
    if (v.causality == Causality::kOutput) return in->fail(v.name + " is an output: it cannot be set");
    if (v.causality == Causality::kParameter && in->state != State::kInstantiated &&
        in->state != State::kInitialization)
      return in->fail(v.name + " is a fixed parameter: set it before fmi2ExitInitializationMode");
  }
  return fmi2OK;
}

fmi2Status check_get(Instance* in, const fmi2ValueReference vr[], size_t n, Type type) {
  for (size_t i = 0; i < n; ++i) {
    if (vr[i] >= in->unit->size()) return in->fail("no variable with value reference " + std::to_string(vr[i]));
    if (in->unit->variables()[vr[i]].type != type)
      return in->fail(in->unit->variables()[vr[i]].name + " is not of the type read");
  }
  return fmi2OK;
}

}  // namespace

extern "C" {

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t, const fmi2String[]) {
  of(c)->logging = on != fmi2False;
  return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions* callbacks, fmi2Boolean, fmi2Boolean logging) {
  auto in = std::make_unique<Instance>();
  in->name = name ? name : "";
  if (callbacks) in->callbacks = *callbacks;
  in->logging = logging != fmi2False;
  if (type != fmi2CoSimulation) {
    in->fail("this FMU is for co-simulation only (fmi2CoSimulation)");
    return nullptr;
  }
  in->resources = path_of_uri(resources);
  try {
    in->unit = amb::fmi::make_unit(in->resources);
  } catch (const std::exception& e) {
    in->fail(e.what());
    return nullptr;
  }
  const std::string want = amb::fmi::table_guid(*in->unit);
  if (!guid || want != guid) {
    in->fail(std::string("GUID ") + (guid ? guid : "(null)") + " is not this binary's " + want +
             ": the modelDescription.xml belongs to another build");
    return nullptr;
  }
  return in.release();
}

void fmi2FreeInstance(fmi2Component c) { delete of(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean, fmi2Real, fmi2Real start, fmi2Boolean, fmi2Real) {
  Instance* in = of(c);
  if (in->state != State::kInstantiated) return in->fail("fmi2SetupExperiment: only after fmi2Instantiate");
  in->start_time = start;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  Instance* in = of(c);
  if (in->state != State::kInstantiated) return in->fail("fmi2EnterInitializationMode: only after fmi2Instantiate");
  in->state = State::kInitialization;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  Instance* in = of(c);
  if (in->state != State::kInitialization) return in->fail("fmi2ExitInitializationMode: not in initialization mode");
  try {
    in->unit->initialize(in->start_time);
  } catch (const std::exception& e) {
    in->state = State::kError;
    return in->fail(e.what());
  }
  in->time = in->start_time;
  in->state = State::kStepping;
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  of(c)->state = State::kTerminated;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  Instance* in = of(c);
  try {
    in->unit = amb::fmi::make_unit(in->resources);
  } catch (const std::exception& e) {
    in->state = State::kError;
    return in->fail(e.what());
  }
  in->state = State::kInstantiated;
  in->start_time = in->time = 0.0;
  return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
  Instance* in = of(c);
  if (check_get(in, vr, n, Type::kReal) != fmi2OK) return fmi2Error;
  for (size_t i = 0; i < n; ++i) value[i] = in->unit->value(vr[i]);
  return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
  Instance* in = of(c);
  if (check_get(in, vr, n, Type::kInteger) != fmi2OK) return fmi2Error;
  for (size_t i = 0; i < n; ++i) value[i] = static_cast<fmi2Integer>(in->unit->value(vr[i]));
  return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
  Instance* in = of(c);
  if (check_get(in, vr, n, Type::kBoolean) != fmi2OK) return fmi2Error;
  for (size_t i = 0; i < n; ++i) value[i] = in->unit->value(vr[i]) != 0.0 ? fmi2True : fmi2False;
  return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
  Instance* in = of(c);
  if (check_get(in, vr, n, Type::kString) != fmi2OK) return fmi2Error;
  for (size_t i = 0; i < n; ++i) value[i] = in->unit->text(vr[i]).c_str();
  return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
  Instance* in = of(c);
  if (check_set(in, vr, n, Type::kReal) != fmi2OK) return fmi2Error;
  for (size_t i = 0; i < n; ++i) in->unit->set_value(vr[i], value[i]);
  return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
  Instance* in = of(c);
  if (check_set(in, vr, n, Type::kInteger) != fmi2OK) return fmi2Error;
  for (size_t i = 0; i < n; ++i) in->unit->set_value(vr[i], value[i]);
  return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
  Instance* in = of(c);
  if (check_set(in, vr, n, Type::kBoolean) != fmi2OK) return fmi2Error;
  for (size_t i = 0; i < n; ++i) in->unit->set_value(vr[i], value[i] != fmi2False ? 1.0 : 0.0);
  return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
  Instance* in = of(c);
  if (check_set(in, vr, n, Type::kString) != fmi2OK) return fmi2Error;
  for (size_t i = 0; i < n; ++i) in->unit->set_text(vr[i], value[i] ? value[i] : "");
  return fmi2OK;
}

// ---- FMU state: a copy of the unit where it can make one (Unit::clone), else an error.
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state) {
  Instance* in = of(c);
  std::unique_ptr<Unit> copy = in->unit->clone();
  if (!copy) return in->fail("fmi2GetFMUstate: this FMU cannot save its state (canGetAndSetFMUstate=\"false\")");
  if (*state) delete static_cast<Instance*>(*state);
  auto* saved = new Instance;
  saved->unit = std::move(copy);
  saved->state = in->state;
  saved->start_time = in->start_time;
  saved->time = in->time;
  *state = saved;
  return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
  Instance* in = of(c);
  const auto* saved = static_cast<const Instance*>(state);
  if (!saved || !saved->unit) return in->fail("fmi2SetFMUstate: no state (get one with fmi2GetFMUstate)");
  std::unique_ptr<Unit> copy = saved->unit->clone();
  if (!copy) return in->fail("fmi2SetFMUstate: this FMU cannot restore a state");
  in->unit = std::move(copy);
  in->state = saved->state;
  in->start_time = saved->start_time;
  in->time = saved->time;
  return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component, fmi2FMUstate* state) {
  if (state && *state) {
    delete static_cast<Instance*>(*state);
    *state = nullptr;
  }
  return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate, size_t*) {
  return of(c)->fail("this FMU does not serialize its state (canSerializeFMUstate=\"false\")");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate, fmi2Byte[], size_t) {
  return of(c)->fail("this FMU does not serialize its state (canSerializeFMUstate=\"false\")");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte[], size_t, fmi2FMUstate*) {
  return of(c)->fail("this FMU does not serialize its state (canSerializeFMUstate=\"false\")");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference[], size_t,
                                        const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[]) {
  return of(c)->fail("this FMU provides no directional derivatives");
}

// ---- co-simulation
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                       const fmi2Real[]) {
  return of(c)->fail("this FMU does not interpolate its inputs (canInterpolateInputs=\"false\")");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                        fmi2Real[]) {
  return of(c)->fail("this FMU gives no output derivatives (maxOutputDerivativeOrder=\"0\")");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean) {
  Instance* in = of(c);
  if (in->state == State::kError)
    return in->fail("fmi2DoStep: an earlier call failed (its error is logged); call fmi2Reset or free the instance");
  if (in->state != State::kStepping) return in->fail("fmi2DoStep: initialise first (fmi2ExitInitializationMode)");
  try {
    in->unit->step(t, h);
  } catch (const std::exception& e) {
    in->state = State::kError;
    return in->fail(e.what());
  }
  in->time = t + h;
  return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return of(c)->fail("fmi2CancelStep: every step runs to its end"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind, fmi2Status*) {
  return of(c)->fail("fmi2GetStatus: steps are synchronous, there is no status to ask for");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real* value) {
  if (kind == fmi2LastSuccessfulTime) {
    *value = of(c)->time;
    return fmi2OK;
  }
  return of(c)->fail("fmi2GetRealStatus: only fmi2LastSuccessfulTime");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind, fmi2Integer*) {
  return of(c)->fail("fmi2GetIntegerStatus: no such status");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean* value) {
  if (kind == fmi2Terminated) {
    *value = fmi2False;
    return fmi2OK;
  }
  return of(c)->fail("fmi2GetBooleanStatus: only fmi2Terminated");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind, fmi2String*) {
  return of(c)->fail("fmi2GetStringStatus: no such status");
}

}  // extern "C"
