// Thin C++ wrappers of the Verilated force-field interpolators (hdl/interp_bilinear.sv, sum of
// areas; hdl/interp_quadratic.sv, 2nd-order surfaces). Ports in physical (per-unit) terms: a batch
// of (position x/x0, force F/F_1pu) requests in, the currents i_c/i_c,max and the HDL's own batch
// counters out. The clock, eval() and reset are hidden; each model owns its VerilatedContext
// (unique_ptr) and always calls final(); FST tracing when a trace path is given.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace amb::hdl {

enum class InterpMethod { kBilinear, kQuadratic };
const char* to_string(InterpMethod method);  // "bilinear" / "quadratic"

// One request as the 24-bit Q1.22 words the ports take (signed values).
struct InterpWordRequest {
  int32_t position = 0;  // x / x0
  int32_t force = 0;     // F / F_1pu
  unsigned tag = 0;      // 0..7, comes back with the result (e.g. the bearing axis)
};

// One request in per-unit; rounded to the nearest Q1.22 word, saturated to the 24-bit range.
struct InterpRequest {
  double position_pu = 0.0;
  double force_pu = 0.0;
  unsigned tag = 0;
};

struct InterpResult {
  int32_t current_word = 0;  // i_c / i_c,max, Q1.22
  double current_pu = 0.0;
  bool clamped = false;      // position or force outside the table range (clamped to its edge)
  bool saturated = false;    // the current was limited to +-1 pu
  unsigned tag = 0;
};

struct InterpBatch {
  std::vector<InterpResult> results;  // in request order
  unsigned clocks = 0;    // HDL counter: clocks from the first accept to the last result, inclusive
  unsigned requests = 0;  // HDL counter
  unsigned clamps = 0;    // HDL counter: clamped requests in the batch
  unsigned observed_clocks = 0;  // the same span as `clocks`, counted by this wrapper at the ports
};

class InterpModel {
 public:
  virtual ~InterpModel() = default;
  // Presents the requests back to back (each as soon as the HDL is ready) and runs until the
  // HDL reports the batch done. Throws std::runtime_error if it does not finish in time or the
  // result count disagrees with the requests.
  virtual InterpBatch run_batch(const std::vector<InterpWordRequest>& requests) = 0;
  InterpBatch run_batch(const std::vector<InterpRequest>& requests);
  // Many requests, run as batches of `batch_size` (the results only).
  std::vector<InterpResult> run_all(const std::vector<InterpWordRequest>& requests, size_t batch_size = 64);
  virtual uint64_t clocks() const = 0;  // rising edges so far
  virtual InterpMethod method() const = 0;
};

// `table_dir` holds the .memh images gen/interp_tables.py writes (build/model/interp/bilinear or
// .../quadratic, or a test's own); `fst_path` non-empty: trace every signal to that FST file.
std::unique_ptr<InterpModel> make_interp_model(InterpMethod method, const std::string& table_dir,
                                               const std::string& fst_path = "");

int32_t to_q22(double pu);        // nearest Q1.22 word, saturated to 24 bits
double from_q22(int64_t word);    // word / 2^22

}  // namespace amb::hdl
