// interp_vectors: requests and the golden results for a second simulator (Icarus, see
// tests/hdl_interp/test_iverilog_interp.py). The requests are those of the Verilated bit-exact
// suite (test_interp.cpp): the corner grid of both axes (edges, breakpoints, one LSB and one
// offset step either side, beyond the range, zero, the extreme words) and seeded random words
// (mostly inside the table, a quarter anywhere in the 24-bit range). The expected results come
// from amb::golden::BilinearModel / QuadraticModel on the same tables.
//
//   interp_vectors --method bilinear|quadratic --tables DIR --out DIR [--random N] [--seed S]
//                  [--corner-stride K]
//
// Writes DIR/requests.memh (one request a line: {tag[2:0], force[23:0], position[23:0]} in 13
// hex digits), DIR/expected.txt (one line a request: "current clamped saturated tag") and
// DIR/meta.txt ("requests N", "latency L": accept-to-result clocks the golden controller assumes,
// "interval I": clocks between back-to-back accepts). --corner-stride K keeps every K-th corner
// request (1 = the full grid).
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "golden/controller_model.h"
#include "golden/fixed_point.h"
#include "golden/interp_model.h"
#include "interp_requests.h"

namespace {

using amb::golden::InterpAxis;
using amb::test::corner_words;

struct Request {
  int32_t position, force;
  unsigned tag;
};

std::vector<Request> random_requests(const InterpAxis& x, const InterpAxis& f, size_t n, uint64_t seed) {
  return amb::test::random_requests<Request>(x, f, n, seed);
}

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "interp_vectors: " << why
            << " (usage: interp_vectors --method bilinear|quadratic --tables DIR --out DIR [--random N] [--seed S]"
               " [--corner-stride K])\n";
  std::exit(2);
}

template <class Golden>
int write_vectors(const Golden& golden, int x_cells, int f_cells, size_t n_random, uint64_t seed, int stride,
                  int latency, int interval, const std::string& out) {
  std::vector<Request> requests;
  unsigned tag = 0, k = 0;
  for (int32_t xw : corner_words(golden.position_axis(), x_cells)) {
    for (int32_t fw : corner_words(golden.force_axis(), f_cells)) {
      if (k++ % static_cast<unsigned>(stride) == 0) requests.push_back({xw, fw, (tag++) % 8});
    }
  }
  const size_t corners = requests.size();
  const auto random = random_requests(golden.position_axis(), golden.force_axis(), n_random, seed);
  requests.insert(requests.end(), random.begin(), random.end());

  std::ofstream memh(out + "/requests.memh"), expected(out + "/expected.txt"), meta(out + "/meta.txt");
  if (!memh || !expected || !meta) usage("cannot write into " + out);
  size_t clamped = 0, saturated = 0;
  char line[32];
  for (const Request& r : requests) {
    const uint64_t word = (uint64_t{r.tag} << 48) | (amb::fx::to_word(r.force, 24) << 24) |
                          amb::fx::to_word(r.position, 24);
    std::snprintf(line, sizeof line, "%013llx\n", static_cast<unsigned long long>(word));
    memh << line;
    const auto g = golden.evaluate(r.position, r.force);
    clamped += g.clamped;
    saturated += g.saturated;
    expected << g.current << ' ' << int(g.clamped) << ' ' << int(g.saturated) << ' ' << r.tag << '\n';
  }
  meta << "requests " << requests.size() << "\ncorners " << corners << "\nrandom " << random.size()
       << "\nclamped " << clamped << "\nsaturated " << saturated << "\nlatency " << latency << "\ninterval "
       << interval << '\n';
  std::printf("interp_vectors: %zu requests (%zu corner, %zu random), %zu clamped, %zu saturated -> %s\n",
              requests.size(), corners, random.size(), clamped, saturated, out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string method, tables, out;
  size_t n_random = 2000;
  uint64_t seed = 1;
  int stride = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage(a + " needs a value");
    const std::string v = argv[++i];
    if (a == "--method") method = v;
    else if (a == "--tables") tables = v;
    else if (a == "--out") out = v;
    else if (a == "--random") n_random = std::stoul(v);
    else if (a == "--seed") seed = std::stoull(v);
    else if (a == "--corner-stride") stride = std::max(1, std::stoi(v));
    else usage("unknown option " + a);
  }
  if (tables.empty() || out.empty()) usage("--tables and --out are required");
  using amb::golden::ControllerModel;
  try {
    // The clock contract of hdl/interp_*.sv as the golden controller assumes it: a result
    // registered LATENCY clocks after its accept, back-to-back accepts INTERVAL clocks apart.
    if (method == "bilinear")
      return write_vectors(amb::golden::BilinearModel::load(tables), 29, 49, n_random, seed, stride,
                           ControllerModel::kBilinearLatency, 2, out);
    if (method == "quadratic")
      return write_vectors(amb::golden::QuadraticModel::load(tables), 30, 30, n_random, seed, stride,
                           ControllerModel::kQuadraticLatency, 8, out);
  } catch (const std::exception& e) {
    std::cerr << "interp_vectors: " << e.what() << "\n";
    return 1;
  }
  usage("--method must be bilinear or quadratic, not '" + method + "'");
}
