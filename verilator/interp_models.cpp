#include "interp_models.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "Vinterp_bilinear.h"
#include "Vinterp_quadratic.h"
#include "verilated.h"
#include "verilated_fst_c.h"

namespace amb::hdl {
namespace {

constexpr uint32_t kWordMask = (uint32_t{1} << 24) - 1;
constexpr size_t kMaxBatch = 255;  // the HDL's 8-bit request counter

int32_t sign_extend24(uint32_t word) {
  word &= kWordMask;
  return static_cast<int32_t>(word ^ 0x800000u) - 0x800000;
}

// The images the HDL's $readmemh will read: present, and one word a line for every RAM word
// (geometry.memh 8, the tables 1024 for the default table sizes), checked here so that a bad
// folder is a clear exception rather than a simulator warning and a half-filled RAM.
void require_tables(const std::string& dir, const std::vector<std::string>& names) {
  for (const auto& name : names) {
    const std::string path = dir + "/" + name;
    std::ifstream f(path);
    if (!f) {
      throw std::runtime_error("interpolator tables: " + path +
                               " is missing (build the `model` target: python -m gen build --out build/model)");
    }
    size_t lines = 0;
    std::string line;
    while (std::getline(f, line)) lines += line.find_first_not_of(" \t\r") != std::string::npos;
    const size_t want = name == "geometry.memh" ? 8 : 1024;
    if (lines != want) {
      throw std::runtime_error("interpolator tables: " + path + " has " + std::to_string(lines) + " words, the RAM " +
                               std::to_string(want) + " (regenerate: python -m gen build --out build/model)");
    }
  }
}

// Both tops have the same ports; V is the Verilated class.
template <class V>
class VerilatedInterp final : public InterpModel {
 public:
  VerilatedInterp(InterpMethod method, const std::string& table_dir, const std::string& fst_path)
      : method_(method) {
    const bool bilinear = method == InterpMethod::kBilinear;
    require_tables(table_dir, bilinear ? std::vector<std::string>{"geometry.memh", "rows_even.memh", "rows_odd.memh"}
                                       : std::vector<std::string>{"geometry.memh", "c0.memh", "c1.memh", "c2.memh",
                                                                  "c3.memh", "c4.memh"});
    ctx_ = std::make_unique<VerilatedContext>();
    const std::string plusarg = std::string("+interp_") + to_string(method) + "_dir=" + table_dir;
    const char* argv[] = {"amb_interp", plusarg.c_str()};
    ctx_->commandArgs(2, argv);
    if (!fst_path.empty()) ctx_->traceEverOn(true);
    model_ = std::make_unique<V>(ctx_.get(), "top");
    if (!fst_path.empty()) {
      trace_ = std::make_unique<VerilatedFstC>();
      model_->trace(trace_.get(), 99);
      trace_->open(fst_path.c_str());
    }
    model_->clk_i = 0;
    model_->rst_ni = 0;
    model_->req_valid_i = 0;
    model_->req_position_i = 0;
    model_->req_force_i = 0;
    model_->req_tag_i = 0;
    model_->eval();
    tick();
    tick();
    model_->rst_ni = 1;
    tick();
  }

  ~VerilatedInterp() override {
    model_->final();
    if (trace_) trace_->close();
  }

  InterpBatch run_batch(const std::vector<InterpWordRequest>& requests) override {
    if (requests.empty()) return {};
    if (requests.size() > kMaxBatch) {
      throw std::invalid_argument("interp run_batch: " + std::to_string(requests.size()) +
                                  " requests, at most 255 a batch (use run_all)");
    }
    if (model_->busy_o) throw std::logic_error("interp run_batch: the model is still busy");
    InterpBatch batch;
    size_t next = 0;
    uint64_t first_accept = 0, last_result = 0;
    const uint64_t deadline = clocks_ + 16 * requests.size() + 64;
    while (true) {
      const bool offer = next < requests.size();
      model_->req_valid_i = offer;
      if (offer) {
        model_->req_position_i = static_cast<uint32_t>(requests[next].position) & kWordMask;
        model_->req_force_i = static_cast<uint32_t>(requests[next].force) & kWordMask;
        model_->req_tag_i = requests[next].tag & 7u;
      }
      model_->eval();  // settle the inputs before the edge
      const bool accepted = offer && model_->req_ready_o;
      tick();
      if (accepted) {
        if (next == 0) first_accept = clocks_;
        ++next;
      }
      if (model_->res_valid_o) {
        last_result = clocks_;
        InterpResult r;
        r.current_word = sign_extend24(model_->res_current_o);
        r.current_pu = from_q22(r.current_word);
        r.clamped = model_->res_clamped_o;
        r.saturated = model_->res_saturated_o;
        r.tag = model_->res_tag_o;
        batch.results.push_back(r);
      }
      if (model_->batch_done_o) break;
      if (clocks_ > deadline) {
        throw std::runtime_error(std::string("interp_") + to_string(method_) + ": batch of " +
                                 std::to_string(requests.size()) + " did not finish in " +
                                 std::to_string(16 * requests.size() + 64) + " clocks");
      }
    }
    model_->req_valid_i = 0;
    batch.clocks = model_->batch_clocks_o;
    batch.requests = model_->batch_requests_o;
    batch.clamps = model_->batch_clamps_o;
    batch.observed_clocks = static_cast<unsigned>(last_result - first_accept + 1);
    if (batch.results.size() != requests.size() || batch.requests != requests.size() || next != requests.size()) {
      throw std::runtime_error(std::string("interp_") + to_string(method_) + ": " + std::to_string(requests.size()) +
                               " requests gave " + std::to_string(batch.results.size()) + " results (HDL counted " +
                               std::to_string(batch.requests) + ")");
    }
    return batch;
  }

  uint64_t clocks() const override { return clocks_; }
  InterpMethod method() const override { return method_; }

 private:
  void tick() {
    model_->clk_i = 1;
    model_->eval();
    ctx_->timeInc(5);  // 100 MHz: 5 ns a half period (the trace's time unit is the model's)
    if (trace_) trace_->dump(ctx_->time());
    model_->clk_i = 0;
    model_->eval();
    ctx_->timeInc(5);
    if (trace_) trace_->dump(ctx_->time());
    ++clocks_;
  }

  InterpMethod method_;
  std::unique_ptr<VerilatedContext> ctx_;
  std::unique_ptr<V> model_;
  std::unique_ptr<VerilatedFstC> trace_;
  uint64_t clocks_ = 0;
};

}  // namespace

const char* to_string(InterpMethod method) {
  return method == InterpMethod::kBilinear ? "bilinear" : "quadratic";
}

int32_t to_q22(double pu) {
  const double scaled = std::nearbyint(std::ldexp(pu, 22));
  if (!(scaled > -8388608.0)) return -8388608;  // also NaN
  if (scaled > 8388607.0) return 8388607;
  return static_cast<int32_t>(scaled);
}

double from_q22(int64_t word) { return std::ldexp(static_cast<double>(word), -22); }

InterpBatch InterpModel::run_batch(const std::vector<InterpRequest>& requests) {
  std::vector<InterpWordRequest> words;
  words.reserve(requests.size());
  for (const auto& r : requests) words.push_back({to_q22(r.position_pu), to_q22(r.force_pu), r.tag});
  return run_batch(words);
}

std::vector<InterpResult> InterpModel::run_all(const std::vector<InterpWordRequest>& requests, size_t batch_size) {
  if (batch_size == 0 || batch_size > kMaxBatch) throw std::invalid_argument("interp run_all: batch_size must be 1..255");
  std::vector<InterpResult> out;
  out.reserve(requests.size());
  for (size_t start = 0; start < requests.size(); start += batch_size) {
    const size_t end = std::min(requests.size(), start + batch_size);
    const std::vector<InterpWordRequest> chunk(requests.begin() + static_cast<long>(start),
                                               requests.begin() + static_cast<long>(end));
    auto batch = run_batch(chunk);
    out.insert(out.end(), batch.results.begin(), batch.results.end());
  }
  return out;
}

std::unique_ptr<InterpModel> make_interp_model(InterpMethod method, const std::string& table_dir,
                                               const std::string& fst_path) {
  if (method == InterpMethod::kBilinear) {
    return std::make_unique<VerilatedInterp<Vinterp_bilinear>>(method, table_dir, fst_path);
  }
  return std::make_unique<VerilatedInterp<Vinterp_quadratic>>(method, table_dir, fst_path);
}

}  // namespace amb::hdl
