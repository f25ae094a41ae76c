// The Verilated force-field interpolators against their C++ golden models, bit for bit
// (hdl/interp_bilinear.sv vs amb::golden::BilinearModel, hdl/interp_quadratic.sv vs
// amb::golden::QuadraticModel): random requests, corner requests (table edges and corners,
// breakpoints, one LSB either side, beyond the range, zero, the extreme words), tables of extreme
// entries, and the batch counters against the clocks counted at the ports.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "golden/controller_model.h"
#include "golden/fixed_point.h"
#include "golden/interp_model.h"
#include "interp_models.h"
#include "interp_requests.h"

namespace {

namespace fs = std::filesystem;
using amb::golden::BilinearModel;
using amb::golden::ControllerModel;
using amb::golden::InterpAxis;
using amb::golden::InterpResult;
using amb::golden::QuadraticModel;
using amb::hdl::InterpBatch;
using amb::hdl::InterpMethod;
using amb::hdl::InterpWordRequest;

const std::string kModelDir = AMB_MODEL_DIR;
using amb::test::corner_words;
using amb::test::kMaxWord;
using amb::test::kMinWord;

std::string table_dir(InterpMethod m) { return kModelDir + "/interp/" + amb::hdl::to_string(m); }

std::vector<InterpWordRequest> random_requests(const InterpAxis& x, const InterpAxis& f, size_t n, uint64_t seed) {
  return amb::test::random_requests<InterpWordRequest>(x, f, n, seed);
}

struct Tally {
  size_t clamped = 0, saturated = 0;
};

// Runs the requests through the HDL in batches and compares every result with the golden model.
template <class Golden>
Tally expect_bit_exact(amb::hdl::InterpModel& hdl, const Golden& golden,
                       const std::vector<InterpWordRequest>& requests, size_t batch_size = 37) {
  Tally tally;
  size_t mismatches = 0;
  for (size_t start = 0; start < requests.size(); start += batch_size) {
    const size_t end = std::min(requests.size(), start + batch_size);
    const std::vector<InterpWordRequest> chunk(requests.begin() + static_cast<long>(start),
                                               requests.begin() + static_cast<long>(end));
    const InterpBatch batch = hdl.run_batch(chunk);
    unsigned clamps = 0;
    for (size_t i = 0; i < chunk.size(); ++i) {
      const InterpResult want = golden.evaluate(chunk[i].position, chunk[i].force);
      const auto& got = batch.results[i];
      clamps += want.clamped;
      tally.clamped += want.clamped;
      tally.saturated += want.saturated;
      const bool same = got.current_word == want.current && got.clamped == want.clamped &&
                        got.saturated == want.saturated && got.tag == chunk[i].tag;
      if (!same && ++mismatches <= 10) {
        ADD_FAILURE() << amb::hdl::to_string(hdl.method()) << ": x=" << chunk[i].position
                      << " F=" << chunk[i].force << ": HDL " << got.current_word << " clamped "
                      << got.clamped << " saturated " << got.saturated << " tag " << got.tag
                      << ", golden " << want.current << " clamped " << want.clamped << " saturated "
                      << want.saturated << " tag " << chunk[i].tag;
      }
    }
    EXPECT_EQ(batch.requests, chunk.size());
    EXPECT_EQ(batch.clamps, clamps) << "HDL clamp counter";
    EXPECT_EQ(batch.clocks, batch.observed_clocks) << "HDL clock counter vs clocks at the ports";
  }
  EXPECT_EQ(mismatches, 0u) << "of " << requests.size() << " requests";
  return tally;
}

std::vector<InterpWordRequest> corner_requests(const InterpAxis& x, int x_cells, const InterpAxis& f, int f_cells) {
  std::vector<InterpWordRequest> out;
  unsigned tag = 0;
  for (int32_t xw : corner_words(x, x_cells)) {
    for (int32_t fw : corner_words(f, f_cells)) out.push_back({xw, fw, (tag++) % 8});
  }
  return out;
}

// A scratch folder with the model's geometry and tables of our own.
class ScratchTables {
 public:
  explicit ScratchTables(const std::string& name)
      : dir_(fs::temp_directory_path() / ("amb_interp_" + name + "_" + std::to_string(::getpid()))) {
    fs::create_directories(dir_);
  }
  ~ScratchTables() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string dir() const { return dir_.string(); }
  // the axes: geometry.memh, and for the surfaces the force buckets that follow from it
  void copy_geometry(InterpMethod m) const {
    for (const char* name : {"geometry.memh", "f_bucket.memh"}) {
      if (m == InterpMethod::kBilinear && std::string(name) == "f_bucket.memh") continue;
      fs::copy_file(table_dir(m) + "/" + name, dir_ / name, fs::copy_options::overwrite_existing);
    }
  }
  void write(const std::string& name, const std::vector<int64_t>& words) const {
    amb::golden::write_memh((dir_ / name).string(), words, amb::golden::kInterpEntryBits);
  }

 private:
  fs::path dir_;
};

std::vector<int64_t> random_entries(size_t n, uint64_t seed, int64_t lo = -(1 << 17), int64_t hi = (1 << 17) - 1) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int64_t> d(lo, hi);
  std::vector<int64_t> out(n);
  for (auto& v : out) v = d(rng);
  return out;
}

// ------------------------------------------------------------------------- sum of areas
TEST(InterpBilinear, BitExactRandom) {
  const auto golden = BilinearModel::load(table_dir(InterpMethod::kBilinear));
  auto hdl = amb::hdl::make_interp_model(InterpMethod::kBilinear, table_dir(InterpMethod::kBilinear));
  const auto requests = random_requests(golden.position_axis(), golden.force_axis(), 20000, 1);
  const Tally t = expect_bit_exact(*hdl, golden, requests);
  EXPECT_GT(t.clamped, 1000u);   // the random set reaches beyond the table ...
  EXPECT_GT(t.saturated, 100u);  // ... and the +-1 pu limit
}

TEST(InterpBilinear, BitExactCorners) {
  const auto golden = BilinearModel::load(table_dir(InterpMethod::kBilinear));
  auto hdl = amb::hdl::make_interp_model(InterpMethod::kBilinear, table_dir(InterpMethod::kBilinear));
  const auto requests = corner_requests(golden.position_axis(), 29, golden.force_axis(), 49);
  ASSERT_GT(requests.size(), 10000u);
  const Tally t = expect_bit_exact(*hdl, golden, requests, 255);
  EXPECT_GT(t.clamped, 0u);
}

TEST(InterpBilinear, BitExactExtremeTables) {
  // Entries at the ends of Q2.16 (|i| up to 2 pu: the sum's headroom and the output limit),
  // alternating and random: the arithmetic must never overflow.
  const auto geometry_src = BilinearModel::load(table_dir(InterpMethod::kBilinear));
  const size_t depth = static_cast<size_t>(geometry_src.depth());
  const std::vector<std::pair<std::string, std::vector<int64_t>>> tables = {
      {"max", std::vector<int64_t>(depth, (1 << 17) - 1)},
      {"min", std::vector<int64_t>(depth, -(1 << 17))},
      {"random", random_entries(depth, 7)},
  };
  for (const auto& [name, entries] : tables) {
    SCOPED_TRACE(name);
    ScratchTables scratch("bilinear_" + name);
    scratch.copy_geometry(InterpMethod::kBilinear);
    auto odd = entries;
    if (name == "random") odd = random_entries(depth, 8);
    scratch.write("rows_even.memh", entries);
    scratch.write("rows_odd.memh", name == "max" ? std::vector<int64_t>(depth, -(1 << 17)) : odd);
    const auto golden = BilinearModel::load(scratch.dir());
    auto hdl = amb::hdl::make_interp_model(InterpMethod::kBilinear, scratch.dir());
    auto requests = random_requests(golden.position_axis(), golden.force_axis(), 3000, 11);
    const auto corners = corner_requests(golden.position_axis(), 29, golden.force_axis(), 49);
    requests.insert(requests.end(), corners.begin(), corners.begin() + 2000);
    const Tally t = expect_bit_exact(*hdl, golden, requests, 200);
    EXPECT_GT(t.saturated, 0u);
  }
}

TEST(InterpBilinear, LatencyCounter) {
  const auto golden = BilinearModel::load(table_dir(InterpMethod::kBilinear));
  auto hdl = amb::hdl::make_interp_model(InterpMethod::kBilinear, table_dir(InterpMethod::kBilinear));
  for (size_t n : {1u, 2u, 3u, 5u, 8u}) {
    const auto requests = random_requests(golden.position_axis(), golden.force_axis(), n, 100 + n);
    const InterpBatch b = hdl->run_batch(requests);
    EXPECT_EQ(b.clocks, b.observed_clocks) << n << " requests";
    EXPECT_EQ(b.requests, n);
    // the clock contract of the header (a request every 2 clocks) with the latency the golden
    // controller model assumes
    EXPECT_EQ(b.clocks, static_cast<unsigned>(ControllerModel::kBilinearLatency + 1 + 2 * (n - 1)))
        << n << " requests vs ControllerModel::kBilinearLatency";
    std::printf("sum of areas: %zu request(s) in %u clocks (paper: 1 in 9, 5 in 17)\n", n, b.clocks);
  }
}

// ------------------------------------------------------------------------- 2nd-order surfaces
TEST(InterpQuadratic, BitExactRandom) {
  const auto golden = QuadraticModel::load(table_dir(InterpMethod::kQuadratic));
  auto hdl = amb::hdl::make_interp_model(InterpMethod::kQuadratic, table_dir(InterpMethod::kQuadratic));
  const auto requests = random_requests(golden.position_axis(), golden.force_axis(), 20000, 2);
  const Tally t = expect_bit_exact(*hdl, golden, requests);
  EXPECT_GT(t.clamped, 1000u);
  EXPECT_GT(t.saturated, 100u);
}

TEST(InterpQuadratic, BitExactCorners) {
  const auto golden = QuadraticModel::load(table_dir(InterpMethod::kQuadratic));
  auto hdl = amb::hdl::make_interp_model(InterpMethod::kQuadratic, table_dir(InterpMethod::kQuadratic));
  const auto requests = corner_requests(golden.position_axis(), 30, golden.force_axis(), 30);
  ASSERT_GT(requests.size(), 5000u);
  const Tally t = expect_bit_exact(*hdl, golden, requests, 255);
  EXPECT_GT(t.clamped, 0u);
}

TEST(InterpQuadratic, BitExactExtremeCoefficients) {
  // Full-range random coefficients drive t1 and t2 into their saturation and the result far past
  // +-1 pu; all-max and all-min coefficients sit at the ends.
  const auto geometry_src = QuadraticModel::load(table_dir(InterpMethod::kQuadratic));
  const size_t depth = static_cast<size_t>(geometry_src.depth());
  for (const std::string name : {"random", "max", "min"}) {
    SCOPED_TRACE(name);
    ScratchTables scratch("quadratic_" + name);
    scratch.copy_geometry(InterpMethod::kQuadratic);
    for (int k = 0; k < 5; ++k) {
      std::vector<int64_t> c = name == "random" ? random_entries(depth, 20 + k)
                               : std::vector<int64_t>(depth, name == "max" ? (1 << 17) - 1 : -(1 << 17));
      scratch.write("c" + std::to_string(k) + ".memh", c);
    }
    const auto golden = QuadraticModel::load(scratch.dir());
    auto hdl = amb::hdl::make_interp_model(InterpMethod::kQuadratic, scratch.dir());
    auto requests = random_requests(golden.position_axis(), golden.force_axis(), 3000, 21);
    const auto corners = corner_requests(golden.position_axis(), 30, golden.force_axis(), 30);
    requests.insert(requests.end(), corners.begin(), corners.begin() + 1500);
    const Tally t = expect_bit_exact(*hdl, golden, requests, 200);
    EXPECT_GT(t.saturated, 0u);
  }
}

TEST(InterpQuadratic, LatencyCounter) {
  const auto golden = QuadraticModel::load(table_dir(InterpMethod::kQuadratic));
  auto hdl = amb::hdl::make_interp_model(InterpMethod::kQuadratic, table_dir(InterpMethod::kQuadratic));
  for (size_t n : {1u, 2u, 3u, 5u, 8u}) {
    const auto requests = random_requests(golden.position_axis(), golden.force_axis(), n, 200 + n);
    const InterpBatch b = hdl->run_batch(requests);
    EXPECT_EQ(b.clocks, b.observed_clocks) << n << " requests";
    EXPECT_EQ(b.requests, n);
    // the clock contract of the header (a request every 8 clocks) with the latency the golden
    // controller model assumes
    EXPECT_EQ(b.clocks, static_cast<unsigned>(ControllerModel::kQuadraticLatency + 1 + 8 * (n - 1)))
        << n << " requests vs ControllerModel::kQuadraticLatency";
    std::printf("2nd-order surfaces: %zu request(s) in %u clocks (paper: 1 in 10, 5 in 50)\n", n, b.clocks);
  }
}

// ------------------------------------------------------------------------- wrapper
TEST(InterpModel, TraceWritesAnFstFile) {
  const fs::path fst = fs::temp_directory_path() / ("amb_interp_trace_" + std::to_string(::getpid()) + ".fst");
  {
    auto hdl = amb::hdl::make_interp_model(InterpMethod::kQuadratic, table_dir(InterpMethod::kQuadratic), fst.string());
    hdl->run_batch(std::vector<amb::hdl::InterpRequest>{{0.1, 0.2, 0}, {-0.1, -0.3, 1}});
  }
  ASSERT_TRUE(fs::exists(fst));
  EXPECT_GT(fs::file_size(fst), 200u);
  fs::remove(fst);
}

TEST(InterpModel, PerUnitRequestsRoundToWords) {
  EXPECT_EQ(amb::hdl::to_q22(0.5), 1 << 21);
  EXPECT_EQ(amb::hdl::to_q22(-2.5), kMinWord);
  EXPECT_EQ(amb::hdl::to_q22(3.0), kMaxWord);
  auto hdl = amb::hdl::make_interp_model(InterpMethod::kBilinear, table_dir(InterpMethod::kBilinear));
  const auto golden = BilinearModel::load(table_dir(InterpMethod::kBilinear));
  const auto b = hdl->run_batch(std::vector<amb::hdl::InterpRequest>{{0.123, -0.456, 3}});
  ASSERT_EQ(b.results.size(), 1u);
  EXPECT_EQ(b.results[0].current_word, golden.evaluate(amb::hdl::to_q22(0.123), amb::hdl::to_q22(-0.456)).current);
  EXPECT_DOUBLE_EQ(b.results[0].current_pu, b.results[0].current_word / double(1 << 22));
  EXPECT_EQ(b.results[0].tag, 3u);
}

TEST(InterpModel, MissingTablesGiveAClearError) {
  try {
    amb::hdl::make_interp_model(InterpMethod::kBilinear, "/nonexistent/interp/bilinear");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/interp/bilinear/geometry.memh is missing"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(BilinearModel::load("/nonexistent"), std::runtime_error);
  // a short image: refused before the simulator would half-fill its RAM
  ScratchTables scratch("short");
  scratch.copy_geometry(InterpMethod::kBilinear);
  scratch.write("rows_even.memh", std::vector<int64_t>(1024, 0));
  scratch.write("rows_odd.memh", std::vector<int64_t>(1000, 0));
  try {
    amb::hdl::make_interp_model(InterpMethod::kBilinear, scratch.dir());
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("rows_odd.memh has 1000 words, the RAM 1024"), std::string::npos) << e.what();
  }
  EXPECT_THROW(BilinearModel::load(scratch.dir()), std::runtime_error);
}

TEST(InterpGolden, ReadMemhRejectsBadImages) {
  // (size_t depths: the interpolators' reader, not the MAC engine's of mac_engine_model.h)
  ScratchTables scratch("memh");
  const std::string path = scratch.dir() + "/bad.memh";
  {
    std::ofstream(path) << "00001\n3ffff\nzz\n";
  }
  EXPECT_THROW(amb::golden::read_memh(path, 18, size_t{3}), std::runtime_error);
  {
    std::ofstream(path) << "00001\n7ffff\n";  // 19 bits
  }
  EXPECT_THROW(amb::golden::read_memh(path, 18, size_t{2}), std::runtime_error);
  {
    std::ofstream(path) << "00001\n3ffff\n";
  }
  EXPECT_THROW(amb::golden::read_memh(path, 18, size_t{3}), std::runtime_error);  // too short
  const auto w = amb::golden::read_memh(path, 18, size_t{2});
  EXPECT_EQ(w[0], 1);
  EXPECT_EQ(w[1], -1);
}

}  // namespace
