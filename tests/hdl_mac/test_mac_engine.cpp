// Bit-exactness of the Verilated mac_engine against the C++ golden model and against the
// compiler's own integer model (gen/emit.py, via the shared vector file), for 1, 2 and 4 lanes:
// values, output strobes (clock and word), saturation counts, conflicts and clock counts; the
// double-buffered program banks (shadow writes and swap requests at random clocks, mid-run
// included) and the one-bank engine of the plant emulator (rewrite while running).
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "golden/fixed_point.h"
#include "golden/mac_engine_model.h"
#include "mac_engine_harness.h"

namespace {

using amb::golden::MacEngineModel;
using amb::golden::MacInstruction;
using amb::golden::MacLayout;
using amb::golden::MacOutputWrite;
using amb::golden::MacRunResult;
using amb::test::MacEngineDut;
namespace fx = amb::fx;

constexpr int kDepth = 1024;

MacLayout layout_for(int lanes) {   // Vmac_engine_l<lanes>: two program banks
  MacLayout l;
  l.lanes = lanes;
  l.prog_banks = 2;
  return l;
}

// Programs are loaded into the shadow; the swap happens at the next start (golden: run()).
void swap_in(MacEngineModel& golden, MacEngineDut& dut) {
  golden.request_swap();
  dut.request_swap();
}

void expect_same_run(const MacRunResult& golden, const MacRunResult& dut, const std::string& where) {
  EXPECT_EQ(golden.clocks, dut.clocks) << where;
  EXPECT_EQ(golden.saturations, dut.saturations) << where;
  ASSERT_EQ(golden.output_writes.size(), dut.output_writes.size()) << where;
  for (std::size_t n = 0; n < golden.output_writes.size(); ++n) {
    const MacOutputWrite& g = golden.output_writes[n];
    const MacOutputWrite& d = dut.output_writes[n];
    EXPECT_EQ(g.edge, d.edge) << where << " output write " << n;
    EXPECT_EQ(g.index, d.index) << where << " output write " << n;
    EXPECT_EQ(g.word, d.word) << where << " output write " << n;
  }
}

// All variables the host can see: the current state bank and the io region.
void expect_same_variables(MacEngineModel& golden, MacEngineDut& dut, const std::string& where) {
  for (unsigned a = 0; a < 256; ++a) {
    ASSERT_EQ(golden.read_variable(a), dut.read_variable(a)) << where << " logical address " << a;
  }
  EXPECT_EQ(golden.bank(), dut.bank()) << where;
  EXPECT_EQ(golden.saturation_count(), dut.saturation_count()) << where;
  EXPECT_EQ(golden.conflict(), dut.conflict()) << where;
  EXPECT_EQ(golden.active_bank(), dut.active_bank()) << where;
  EXPECT_EQ(golden.swap_pending(), dut.swap_pending()) << where;
  EXPECT_EQ(golden.swap_count(), dut.swap_count()) << where;
}

// ---- compiled programs: gen/emit.py == golden == Verilated -----------------------------------

nlohmann::json load_vectors() {
  std::ifstream in(AMB_MAC_VECTORS);
  if (!in) throw std::runtime_error(std::string(AMB_MAC_VECTORS) + ": missing (built by make_vectors.py)");
  nlohmann::json j;
  in >> j;
  return j;
}

class CompiledVectors : public ::testing::TestWithParam<int> {};

TEST_P(CompiledVectors, EmitGoldenAndHdlAgree) {
  const int lanes = GetParam();
  const nlohmann::json vectors = load_vectors();
  int cases = 0, steps = 0;
  for (const auto& c : vectors.at("cases")) {
    if (c.at("lanes").get<int>() != lanes) continue;
    const std::string name = c.at("name");
    ASSERT_EQ(c.at("prog_depth").get<int>(), kDepth) << name;
    ASSERT_EQ(c.at("index_bits").get<int>(), 7) << name;
    MacEngineModel golden(layout_for(lanes));
    auto dut = amb::test::make_mac_engine(lanes);
    const auto programs = c.at("programs").get<std::vector<std::vector<uint64_t>>>();
    for (int lane = 0; lane < lanes; ++lane) {
      golden.load_program(lane, programs.at(lane));
      dut->load_program(lane, programs.at(lane), kDepth);
    }
    swap_in(golden, *dut);
    const auto x0 = c.at("x0").get<std::vector<int64_t>>();
    const int n_outputs = c.at("n_outputs").get<int>();
    const MacLayout& lay = golden.layout();
    for (std::size_t i = 0; i < x0.size(); ++i) {
      golden.set_state(static_cast<int>(i), x0[i]);
      dut->write_variable(lay.state_address(static_cast<int>(i)), x0[i]);
    }
    int k = 0;
    for (const auto& step : c.at("steps")) {
      const std::string where = name + " step " + std::to_string(k++);
      const auto u = step.at("u").get<std::vector<int64_t>>();
      for (std::size_t i = 0; i < u.size(); ++i) {
        golden.set_input(static_cast<int>(i), u[i]);
        dut->write_variable(lay.input_address(static_cast<int>(i)), u[i]);
      }
      const MacRunResult g = golden.run();
      const MacRunResult d = dut->run();
      expect_same_run(g, d, where);
      EXPECT_FALSE(d.conflict) << where << ": the compiler must never make lanes collide";
      EXPECT_EQ(d.clocks, c.at("cycles_predicted").get<int>()) << where;
      ASSERT_EQ(static_cast<int>(d.output_writes.size()), n_outputs) << where;
      if (n_outputs > 0) EXPECT_EQ(d.output_writes.back().edge, c.at("outputs_ready_cycle").get<int>()) << where;
      EXPECT_EQ(g.saturations, step.at("saturations").get<int>()) << where;
      const auto y = step.at("y").get<std::vector<int64_t>>();
      for (int i = 0; i < n_outputs; ++i) {
        EXPECT_EQ(golden.output(i), y[i]) << where << " y" << i;
        EXPECT_EQ(dut->read_variable(lay.output_address(i)), y[i]) << where << " y" << i;
      }
      const auto x_next = step.at("x_next").get<std::vector<int64_t>>();
      for (std::size_t i = 0; i < x_next.size(); ++i) {
        EXPECT_EQ(golden.state(static_cast<int>(i)), x_next[i]) << where << " x" << i;
        EXPECT_EQ(dut->read_variable(lay.state_address(static_cast<int>(i))), x_next[i]) << where << " x" << i;
      }
      ++steps;
      if (HasFailure()) return;
    }
    ++cases;
  }
  EXPECT_GE(cases, 7) << "vector file lacks cases for " << lanes << " lanes";
  std::printf("[ info ] %d lanes: %d compiled cases, %d steps bit-exact (emit == golden == HDL)\n",
              lanes, cases, steps);
}

INSTANTIATE_TEST_SUITE_P(Lanes, CompiledVectors, ::testing::Values(1, 2, 4));

// ---- random raw programs (any flags, addresses, values): golden == Verilated ------------------

uint64_t random_word(std::mt19937_64& rng, const MacLayout& lay, double row_end_p, double stop_p) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  MacInstruction ins;
  // coefficients: full range, small, zero and the extremes
  const double pick = uni(rng);
  if (pick < 0.05) ins.coefficient = fx::max_of(28);
  else if (pick < 0.10) ins.coefficient = fx::min_of(28);
  else if (pick < 0.15) ins.coefficient = 0;
  else if (pick < 0.55) ins.coefficient = std::uniform_int_distribution<int64_t>(fx::min_of(28), fx::max_of(28))(rng);
  else ins.coefficient = std::uniform_int_distribution<int64_t>(-(1 << 22), 1 << 22)(rng) >> (rng() % 20);
  ins.source = static_cast<unsigned>(rng() % 256);        // states, inputs, outputs
  ins.destination = static_cast<unsigned>(rng() % 256);   // including the input region
  ins.row_end = uni(rng) < row_end_p;
  ins.stop = uni(rng) < stop_p;
  return ins.encode(lay);
}

int64_t random_variable(std::mt19937_64& rng) {
  const int64_t v = std::uniform_int_distribution<int64_t>(fx::min_of(24), fx::max_of(24))(rng);
  switch (rng() % 6) {
    case 0: return fx::max_of(24);
    case 1: return fx::min_of(24);
    case 2: return 0;
    case 3: return v >> (rng() % 22);
    default: return v;
  }
}

class RandomPrograms : public ::testing::TestWithParam<int> {};

TEST_P(RandomPrograms, GoldenAndHdlAgree) {
  const int lanes = GetParam();
  const MacLayout lay = layout_for(lanes);
  std::mt19937_64 rng(0x5eed0000u + static_cast<unsigned>(lanes));   // same seed, same bits
  int runs = 0, saturations = 0, output_writes = 0;
  for (int program = 0; program < 6; ++program) {
    MacEngineModel golden(lay);
    auto dut = amb::test::make_mac_engine(lanes);
    // program 5 has no stop flags: every lane runs to the end of its RAM
    const double stop_p = (program == 5) ? 0.0 : 0.004 + 0.01 * program;
    const double row_end_p = 0.05 + 0.12 * (program % 4);
    for (int lane = 0; lane < lanes; ++lane) {
      std::vector<uint64_t> words;
      for (int a = 0; a < kDepth; ++a) words.push_back(random_word(rng, lay, row_end_p, stop_p));
      golden.load_program(lane, words);
      dut->load_program(lane, words, kDepth);
    }
    swap_in(golden, *dut);
    for (unsigned a = 0; a < 256; ++a) {
      const int64_t v = random_variable(rng);
      golden.write_variable(a, v);
      dut->write_variable(a, v);
    }
    for (int r = 0; r < 3; ++r) {   // three runs: both banks, and results feeding the next run
      const std::string where = "lanes " + std::to_string(lanes) + " program " + std::to_string(program) +
                                " run " + std::to_string(r);
      const MacRunResult g = golden.run();
      const MacRunResult d = dut->run();
      expect_same_run(g, d, where);
      expect_same_variables(golden, *dut, where);
      ++runs;
      saturations += g.saturations;
      output_writes += static_cast<int>(g.output_writes.size());
      if (HasFailure()) return;
    }
  }
  // the vectors must really exercise saturation and the output strobe
  EXPECT_GT(saturations, 100);
  EXPECT_GT(output_writes, 100);
  std::printf("[ info ] %d lanes: %d random runs bit-exact, %d saturations, %d output writes\n",
              lanes, runs, saturations, output_writes);
}

INSTANTIATE_TEST_SUITE_P(Lanes, RandomPrograms, ::testing::Values(1, 2, 4));

// ---- host ports, start while busy, coefficient rewrite while running --------------------------

class HostPorts : public ::testing::TestWithParam<int> {};

TEST_P(HostPorts, ProgramPortReadsBackEveryLane) {
  const int lanes = GetParam();
  auto dut = amb::test::make_mac_engine(lanes);
  std::mt19937_64 rng(7);
  std::vector<std::vector<uint64_t>> words(lanes);
  for (int lane = 0; lane < lanes; ++lane) {
    for (int a = 0; a < kDepth; a += 37) {
      words[lane].push_back(rng() & ((uint64_t{1} << 46) - 1));
      dut->write_program(lane, a, words[lane].back());
    }
  }
  for (int lane = 0; lane < lanes; ++lane)
    for (int a = 0, n = 0; a < kDepth; a += 37, ++n)
      ASSERT_EQ(dut->read_program(lane, a), words[lane][n]) << "lane " << lane << " address " << a;
}

// y0 = 1.0 * u0 then x0[k+1] = 0.5 * x0 + 0.25 * u0, spread over the lanes
std::vector<uint64_t> small_program(const MacLayout& lay, int lane) {
  std::vector<uint64_t> w;
  auto ins = [&](int64_t c, unsigned s, unsigned d, bool end, bool stop) {
    MacInstruction i;
    i.coefficient = c;
    i.source = s;
    i.destination = d;
    i.row_end = end;
    i.stop = stop;
    w.push_back(i.encode(lay));
  };
  const int64_t one = int64_t{1} << 22;
  if (lane == 0) {
    ins(one, lay.input_address(0), lay.output_address(0), true, false);
    for (int n = 0; n < 20; ++n) ins(one / 64, lay.state_address(1), lay.state_address(0), false, false);
    ins(one / 2, lay.state_address(0), lay.state_address(0), false, false);
    ins(one / 4, lay.input_address(0), lay.state_address(0), true, true);
  } else {
    // lane l ends its row at clock l (lane 0 ends rows at 0 and 22): no collision
    for (int n = 0; n < lane; ++n) ins(0, 0, 0, false, false);
    ins(one, lay.state_address(lane), lay.state_address(lane), true, true);
  }
  return w;
}

TEST_P(HostPorts, StartWhileBusyIsIgnored) {
  const int lanes = GetParam();
  const MacLayout lay = layout_for(lanes);
  MacEngineModel golden(lay);
  auto dut = amb::test::make_mac_engine(lanes);
  for (int lane = 0; lane < lanes; ++lane) {
    golden.load_program(lane, small_program(lay, lane));
    dut->load_program(lane, small_program(lay, lane), kDepth);
  }
  swap_in(golden, *dut);
  for (unsigned a : {lay.input_address(0), lay.state_address(0), lay.state_address(1)}) {
    golden.write_variable(a, 12345 * static_cast<int64_t>(a + 1));
    dut->write_variable(a, 12345 * static_cast<int64_t>(a + 1));
  }
  for (int at : {1, 5, 17}) {
    MacEngineDut::RunEvents ev;
    ev.second_start_at = at;
    const MacRunResult g = golden.run();
    const MacRunResult d = dut->run(ev);
    expect_same_run(g, d, "second start at " + std::to_string(at));
    expect_same_variables(golden, *dut, "second start at " + std::to_string(at));
    EXPECT_FALSE(dut->busy()) << "a start while busy must not start another run";
  }
}

TEST(OneBankEngine, CoefficientRewriteWhileRunning) {
  // The plant emulator's engine (PROG_BANKS = 1): the program port reaches the running program.
  // Instruction n is fetched at clock edge n + 1: a rewrite of address a at an edge before a + 1
  // is used by this run, one after it only by the next run. A swap request changes nothing.
  MacLayout lay;
  lay.prog_banks = 1;
  MacEngineModel golden(lay);
  auto dut = amb::test::make_mac_engine_one_bank();
  golden.load_program(0, small_program(lay, 0));
  dut->load_program(0, small_program(lay, 0), kDepth);
  swap_in(golden, *dut);
  golden.write_variable(lay.input_address(0), 1 << 20);
  dut->write_variable(lay.input_address(0), 1 << 20);
  golden.write_variable(lay.state_address(0), 3 << 20);
  dut->write_variable(lay.state_address(0), 3 << 20);
  const int address = 22;   // the 0.25 * u0 term of lane 0, executed at the end of the run
  MacInstruction changed = MacInstruction::decode(small_program(lay, 0)[address], lay);
  changed.coefficient = -(int64_t{3} << 20);
  for (int at : {3, address + 5}) {   // ahead of the fetch, and after it
    MacEngineDut::RunEvents ev;
    ev.program_write_at = at;
    ev.program_lane = 0;
    ev.program_address = address;
    ev.program_word = changed.encode(lay);
    const bool ahead = at < address + 1;
    if (ahead) golden.write_program_word(0, address, changed.encode(lay));
    const MacRunResult g = golden.run();
    if (!ahead) golden.write_program_word(0, address, changed.encode(lay));
    const MacRunResult d = dut->run(ev);
    expect_same_run(g, d, "rewrite at " + std::to_string(at));
    expect_same_variables(golden, *dut, "rewrite at " + std::to_string(at));
    EXPECT_EQ(dut->active_bank(), 0);
    EXPECT_EQ(dut->swap_count(), 0u);
    // and put the original back for the next round
    golden.write_program_word(0, address, small_program(lay, 0)[address]);
    dut->write_program(0, address, small_program(lay, 0)[address]);
  }
}

TEST_P(HostPorts, BanksPingPongAndClocksFollowThePipeline) {
  // x0[k+1] = x1[k], x1[k+1] = x0[k] (a swap): only correct if x[k+1] never overwrites x[k].
  const int lanes = GetParam();
  const MacLayout lay = layout_for(lanes);
  MacEngineModel golden(lay);
  auto dut = amb::test::make_mac_engine(lanes);
  const int64_t one = int64_t{1} << 22;
  MacInstruction a{one, lay.state_address(1), lay.state_address(0), true, false};
  MacInstruction b{one, lay.state_address(0), lay.state_address(1), true, true};
  std::vector<uint64_t> both = {a.encode(lay), b.encode(lay)};
  a.stop = true;
  golden.load_program(0, lanes == 1 ? both : std::vector<uint64_t>{a.encode(lay)});
  dut->load_program(0, lanes == 1 ? both : std::vector<uint64_t>{a.encode(lay)}, kDepth);
  if (lanes > 1) {
    MacInstruction pad{0, 0, 0, false, false};   // delay lane 1's write by one clock
    golden.load_program(1, {pad.encode(lay), b.encode(lay)});
    dut->load_program(1, {pad.encode(lay), b.encode(lay)}, kDepth);
    for (int lane = 2; lane < lanes; ++lane) {
      MacInstruction nop{0, 0, 0, false, true};
      golden.load_program(lane, {nop.encode(lay)});
      dut->load_program(lane, {nop.encode(lay)}, kDepth);
    }
  }
  swap_in(golden, *dut);
  dut->write_variable(lay.state_address(0), 111);
  dut->write_variable(lay.state_address(1), -222);
  golden.set_state(0, 111);
  golden.set_state(1, -222);
  for (int k = 0; k < 4; ++k) {
    const bool bank_before = dut->bank();
    const MacRunResult d = dut->run();
    const MacRunResult g = golden.run();
    EXPECT_EQ(d.clocks, 2 + MacEngineModel::kPipelineOverhead);
    EXPECT_EQ(g.clocks, d.clocks);
    EXPECT_NE(bank_before, dut->bank());
    EXPECT_EQ(dut->read_variable(lay.state_address(0)), (k % 2 == 0) ? -222 : 111);
    EXPECT_EQ(dut->read_variable(lay.state_address(1)), (k % 2 == 0) ? 111 : -222);
    expect_same_variables(golden, *dut, "swap " + std::to_string(k));
  }
  EXPECT_FALSE(dut->conflict());
}

INSTANTIATE_TEST_SUITE_P(Lanes, HostPorts, ::testing::Values(1, 2, 4));

// ---- program banks: shadow writes and swap requests at random clocks --------------------------

class ProgramBanks : public ::testing::TestWithParam<int> {};

// Two random programs A and B; the host keeps rewriting the shadow (chunks of the other program,
// single random words) and requesting swaps, at random edges inside runs and between them. The
// golden model applies shadow writes and requests in the same order; a run must equal, bit for
// bit, the golden run of the active bank, and the bank, pending flag and swap count must agree
// after every run.
TEST_P(ProgramBanks, RandomShadowWritesAndSwapsBitExact) {
  const int lanes = GetParam();
  const MacLayout lay = layout_for(lanes);
  std::mt19937_64 rng(0xba4c0000u + static_cast<unsigned>(lanes));   // same seed, same bits
  MacEngineModel golden(lay);
  auto dut = amb::test::make_mac_engine(lanes);
  // two sets; short lanes (stop within ~60 words) so a run is short and many runs fit
  std::vector<std::vector<std::vector<uint64_t>>> sets(2, std::vector<std::vector<uint64_t>>(lanes));
  for (auto& set : sets)
    for (auto& words : set)
      for (int a = 0; a < kDepth; ++a) words.push_back(random_word(rng, lay, 0.3, a < 8 ? 0.0 : 0.02));
  for (int lane = 0; lane < lanes; ++lane) {
    golden.load_program(lane, sets[0][lane]);
    dut->load_program(lane, sets[0][lane], kDepth);
  }
  swap_in(golden, *dut);
  for (unsigned a = 0; a < 256; ++a) {
    const int64_t v = random_variable(rng);
    golden.write_variable(a, v);
    dut->write_variable(a, v);
  }
  constexpr int kRuns = 1000;
  int mid_run_writes = 0, idle_writes = 0, mid_run_requests = 0, idle_requests = 0;
  std::vector<int> runs_on(2, 0);
  for (int r = 0; r < kRuns; ++r) {
    const std::string where = "lanes " + std::to_string(lanes) + " run " + std::to_string(r);
    // between runs: a few shadow writes, sometimes a request (pending until the next start)
    const int idle = static_cast<int>(rng() % 4);
    for (int n = 0; n < idle; ++n) {
      const int lane = static_cast<int>(rng() % lanes), address = static_cast<int>(rng() % 64);
      const uint64_t w = sets[rng() & 1u][lane][address];
      golden.write_program_word(lane, address, w);
      dut->write_program(lane, address, w);
      ++idle_writes;
    }
    if (rng() % 3 == 0) {
      swap_in(golden, *dut);
      ++idle_requests;
    }
    // during the run: writes at distinct edges (1..40), maybe a swap request
    MacEngineDut::RunEvents ev;
    std::vector<int> edges;
    for (int e = 1; e <= 40; ++e)
      if (rng() % 4 == 0) edges.push_back(e);
    for (int e : edges) {
      MacEngineDut::ProgramWrite w;
      w.edge = e;
      w.lane = static_cast<int>(rng() % lanes);
      w.address = static_cast<int>(rng() % 64);
      w.word = (rng() % 5 == 0) ? random_word(rng, lay, 0.3, 0.02) : sets[rng() & 1u][w.lane][w.address];
      ev.writes.push_back(w);
    }
    const bool request = rng() % 3 == 0;
    if (request) ev.swap_requests_at.push_back(1 + static_cast<int>(rng() % 30));
    const int bank = golden.swap_pending() ? 1 - golden.active_bank() : golden.active_bank();
    const MacRunResult g = golden.run();   // a pending swap happens at the start edge
    ASSERT_EQ(golden.active_bank(), bank) << where;
    ++runs_on[bank];
    const MacRunResult d = dut->run(ev);
    // what the host did during the run (up to its done edge, where the harness stops) reaches
    // only the shadow and the pending flag
    for (const auto& w : ev.writes) {
      if (w.edge > d.clocks) continue;
      golden.write_program_word(w.lane, w.address, w.word);
      ++mid_run_writes;
    }
    if (request && ev.swap_requests_at.front() <= d.clocks) {
      golden.request_swap();
      ++mid_run_requests;
    }
    expect_same_run(g, d, where);
    expect_same_variables(golden, *dut, where);
    if (HasFailure()) return;
  }
  // the shadow reads back as the golden model's shadow
  for (int lane = 0; lane < lanes; ++lane)
    for (int a = 0; a < 64; ++a)
      ASSERT_EQ(dut->read_program(lane, a), golden.program_word(lane, a)) << "lane " << lane << " address " << a;
  EXPECT_GT(golden.swap_count(), 200u);
  EXPECT_GT(runs_on[0], 200);
  EXPECT_GT(runs_on[1], 200);
  std::printf("[ info ] %d lanes: %d runs bit-exact (%d on bank 0, %d on bank 1), %u swaps; shadow writes "
              "%d mid-run + %d idle, swap requests %d mid-run + %d idle\n",
              lanes, kRuns, runs_on[0], runs_on[1], golden.swap_count(), mid_run_writes, idle_writes,
              mid_run_requests, idle_requests);
}

// A run never sees the shadow: the shadow rewritten with a new program during a run (one word an
// edge from edge 1 on, the words the run is about to fetch among them; the rest after the run)
// leaves that run exactly the run of the active program; the next run, after the swap request,
// is exactly the new program's.
TEST_P(ProgramBanks, ShadowRewriteDuringRunIsInvisibleUntilTheSwap) {
  const int lanes = GetParam();
  const MacLayout lay = layout_for(lanes);
  MacEngineModel old_set(lay), new_set(lay);
  auto dut = amb::test::make_mac_engine(lanes);
  std::mt19937_64 rng(0x51ad0000u + static_cast<unsigned>(lanes));
  std::vector<std::vector<uint64_t>> a(lanes), b(lanes);
  for (int lane = 0; lane < lanes; ++lane) {
    // no stop in the first 40 words: the run is still fetching while the rewrite passes
    for (int n = 0; n < 48; ++n) a[lane].push_back(random_word(rng, lay, 0.3, n < 40 ? 0.0 : 0.5));
    for (int n = 0; n < 48; ++n) b[lane].push_back(random_word(rng, lay, 0.3, n < 40 ? 0.0 : 0.5));
    a[lane].back() |= uint64_t{1} << 45;   // stop
    b[lane].back() |= uint64_t{1} << 45;
    old_set.load_program(lane, a[lane]);
    new_set.load_program(lane, b[lane]);
    dut->load_program(lane, a[lane], kDepth);
  }
  old_set.request_swap();
  new_set.request_swap();
  dut->request_swap();
  for (unsigned v = 0; v < 256; ++v) {
    const int64_t x = random_variable(rng);
    old_set.write_variable(v, x);
    new_set.write_variable(v, x);
    dut->write_variable(v, x);
  }
  MacEngineDut::RunEvents ev;
  constexpr int kDuringRun = 40;   // the run lasts >= 44 edges
  for (int k = 0; k < kDuringRun; ++k) ev.writes.push_back({1 + k, k % lanes, k / lanes, b[k % lanes][k / lanes]});
  ev.swap_requests_at.push_back(3);
  const MacRunResult d1 = dut->run(ev);
  const MacRunResult g1 = old_set.run();
  expect_same_run(g1, d1, "run during the rewrite");
  EXPECT_GE(d1.clocks, kDuringRun + 4);
  EXPECT_TRUE(dut->swap_pending());
  for (int k = kDuringRun; k < 48 * lanes; ++k) dut->write_program(k % lanes, k / lanes, b[k % lanes][k / lanes]);
  // the new set's model continues from the same state: x[k+1] of the run on the old set
  new_set.run();   // does its start-up swap; its results are replaced below
  for (unsigned v = 0; v < 256; ++v) new_set.write_variable(v, old_set.read_variable(v));
  ASSERT_EQ(new_set.bank(), old_set.bank());
  const MacRunResult d2 = dut->run();
  const MacRunResult g2 = new_set.run();
  expect_same_run(g2, d2, "run after the swap");
  EXPECT_FALSE(dut->swap_pending());
  EXPECT_EQ(dut->swap_count(), 2u);
  EXPECT_EQ(dut->active_bank(), 0);   // reset: 0, start-up swap: 1, this swap: 0
}

INSTANTIATE_TEST_SUITE_P(Lanes, ProgramBanks, ::testing::Values(1, 2, 4));

class Collisions : public ::testing::TestWithParam<int> {};   // one lane cannot collide

TEST_P(Collisions, CollidingWriteBacksAreFlagged) {
  // Two lanes ending a row in the same clock: the lowest lane is written, conflict_o sticks.
  const int lanes = GetParam();
  const MacLayout lay = layout_for(lanes);
  MacEngineModel golden(lay);
  auto dut = amb::test::make_mac_engine(lanes);
  for (int lane = 0; lane < lanes; ++lane) {
    MacInstruction i{int64_t{lane + 1} << 22, lay.input_address(0), lay.output_address(0), true, true};
    golden.load_program(lane, {i.encode(lay)});
    dut->load_program(lane, {i.encode(lay)}, kDepth);
  }
  swap_in(golden, *dut);
  golden.set_input(0, 1000);
  dut->write_variable(lay.input_address(0), 1000);
  const MacRunResult g = golden.run();
  const MacRunResult d = dut->run();
  expect_same_run(g, d, "collision");
  EXPECT_TRUE(g.conflict);
  EXPECT_TRUE(dut->conflict());
  EXPECT_EQ(dut->read_variable(lay.output_address(0)), 1000);   // lane 0's row: 1.0 * u0
}

INSTANTIATE_TEST_SUITE_P(Lanes, Collisions, ::testing::Values(2, 4));

// ---- golden model alone ----------------------------------------------------------------------

TEST(MacGolden, InstructionWordRoundTrips) {
  const MacLayout lay;
  std::mt19937_64 rng(3);
  for (int n = 0; n < 1000; ++n) {
    const uint64_t w = rng() & ((uint64_t{1} << lay.instruction_bits()) - 1);
    EXPECT_EQ(MacInstruction::decode(w, lay).encode(lay), w);
  }
  const MacInstruction i = MacInstruction::decode(
      (uint64_t{1} << 45) | (uint64_t{1} << 44) | (uint64_t{0xC3} << 36) | (uint64_t{0x85} << 28) | 0x8000000u, lay);
  EXPECT_TRUE(i.stop);
  EXPECT_TRUE(i.row_end);
  EXPECT_EQ(i.destination, 0xC3u);
  EXPECT_EQ(i.source, 0x85u);
  EXPECT_EQ(i.coefficient, fx::min_of(28));
}

TEST(MacGolden, ProgramBanksSwapAtTheStart) {
  MacLayout lay;
  lay.prog_banks = 2;
  MacEngineModel m(lay);
  const MacInstruction one{int64_t{1} << 22, lay.input_address(0), lay.output_address(0), true, true};
  const MacInstruction two{int64_t{2} << 22, lay.input_address(0), lay.output_address(0), true, true};
  m.load_program(0, {one.encode(lay)});          // into the shadow (bank 1)
  EXPECT_EQ(m.active_program_word(0, 0), 0u);
  EXPECT_EQ(m.program_word(0, 0), one.encode(lay));
  m.set_input(0, 1000);
  m.request_swap();
  m.request_swap();                              // merges into the pending one
  EXPECT_TRUE(m.swap_pending());
  m.run();
  EXPECT_EQ(m.output(0), 1000);
  EXPECT_EQ(m.active_bank(), 1);
  EXPECT_EQ(m.swap_count(), 1u);
  EXPECT_FALSE(m.swap_pending());
  m.load_program(0, {two.encode(lay)});          // shadow = bank 0 now
  m.run();                                       // no request: still the first set
  EXPECT_EQ(m.output(0), 1000);
  m.request_swap();
  m.swap_boundary();                             // an idle boundary edge
  EXPECT_EQ(m.active_bank(), 0);
  m.run();
  EXPECT_EQ(m.output(0), 2000);
  EXPECT_EQ(m.swap_count(), 2u);
  MacEngineModel single{MacLayout{}};            // one bank: requests do nothing
  single.request_swap();
  EXPECT_FALSE(single.swap_pending());
  single.load_program(0, {one.encode(lay)});
  EXPECT_EQ(single.active_program_word(0, 0), one.encode(lay));
  EXPECT_THROW(MacEngineModel(MacLayout{1, 1024, 7, 3}), std::invalid_argument);
}

TEST(MacGolden, RejectsImagesThatDoNotFit) {
  MacEngineModel m{MacLayout{}};
  EXPECT_THROW(m.load_program(0, std::vector<uint64_t>(1025, 0)), std::invalid_argument);
  EXPECT_THROW(m.load_program(0, {uint64_t{1} << 46}), std::invalid_argument);
  const std::string path = ::testing::TempDir() + "short.memh";
  {
    std::ofstream out(path);
    out << "000000000000\n000000000001\n";
  }
  try {
    m.load_program_memh(0, path);
    FAIL() << "a 2-word image must not load into a 1024-word RAM";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("2 words, expected 1024"), std::string::npos) << e.what();
  }
}

}  // namespace
