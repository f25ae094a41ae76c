// The double-buffered program banks of the Verilated amb_controller (a coefficient
// update through the BRAM's second port during a run, without a glitch), in a closed loop with
// the linear plant, clock by clock:
//  - BitExact: shadow writes (image words and random words) and swap requests at random clocks,
//    many at the tick edge, in the engine run and at the sample's end edge, against the golden
//    model (host/golden/controller_model.h), which applies them in the HDL's order: every DAC
//    word and clock, the clocks, the bank each sample ran on, the pending flag after each
//    request, the bank and the swap count after every sample.
//  - NoMixture (the glitch test): the controller runs variant A; at random clocks variant B is
//    streamed into the shadow (one word a clock, across ticks and engine runs) and a swap is
//    requested (at a tick edge, next to it, in the run, at the end edge, between samples), then
//    A again, and so on. Every sample's DAC words must equal, bit for bit, those of a reference
//    run of that one sample entirely on A or entirely on B (golden models, the states carried
//    over from the set the sample before ran on), namely the set the swap rule selects from the
//    request clocks alone - never a mixture.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "controller_bench.h"
#include "golden/controller_model.h"

namespace {

using amb::golden::ControllerDacEvent;
using amb::golden::ControllerModel;
using amb::golden::ControllerSampleResult;
using amb::verilated::AmbControllerModel;
using amb::verilated::ControllerDacWrite;
using amb::verilated::ControllerSampleReport;
namespace t = amb::test;

constexpr uint64_t kTs = t::kSampleClocks;


// Two uncompensated variants, if possible two of the same structure (as many non-zero
// coefficients: the same design with other weights, as gain scheduling swaps them).
bool pick_pair(std::string* a, std::string* b) {
  std::vector<std::string> plain;
  for (const std::string& v : t::variants())
    if (!t::read_program(v).compensated) plain.push_back(v);
  if (plain.size() < 2) return false;
  *a = plain[0];
  *b = plain[1];
  for (std::size_t i = 0; i < plain.size(); ++i)
    for (std::size_t j = i + 1; j < plain.size(); ++j)
      if (t::read_program(plain[i]).nonzero_coefficients == t::read_program(plain[j]).nonzero_coefficients) {
        *a = plain[i];
        *b = plain[j];
        return true;
      }
  return true;
}

struct Record {
  std::vector<ControllerDacEvent> writes;
  int compute_clocks = -1, bank = -1;
  bool done = false;
};

// The HDL in the closed loop, clock-exact: tick k is at edge tick(k); the inputs of sample k are
// computed (plant step with the DAC words of sample k-1) just before its tick, or earlier on
// request once sample k-1 has ended.
class Loop {
 public:
  Loop(AmbControllerModel& hdl, uint64_t seed)
      : hdl_(hdl), plant_(t::model_dir() + "/plant.json"), scenario_(t::default_scenario(seed)) {
    hdl_.on_dac_write([this](const ControllerDacWrite& w) {
      rec_[index(w.tick_clock)].writes.push_back({w.offset(), w.channel, w.word});
    });
    hdl_.on_sample_done([this](const ControllerSampleReport& r) {
      Record& x = rec_[index(r.tick_clock)];
      x.compute_clocks = r.compute_clocks;
      x.bank = r.program_bank;
      x.done = true;
    });
  }

  void enable() {
    t0_ = hdl_.clocks() + 1;
    prepare(0);
    hdl_.set_enable(true);
  }
  uint64_t tick(int k) const { return t0_ + kTs * static_cast<uint64_t>(k); }
  int index(uint64_t tick_clock) const { return static_cast<int>((tick_clock - t0_) / kTs); }
  // the sample whose tick is the latest at or before `edge`
  int sample_at(uint64_t edge) const { return edge < t0_ ? -1 : index(edge); }

  // Clock until the next edge is `edge` (clocks() == edge - 1), setting inputs on the way.
  void run_to(uint64_t edge) {
    while (hdl_.clocks() + 1 < edge) {
      const int k = prepared_ + 1;
      if (hdl_.clocks() + 1 == tick(k)) {
        prepare(k);
        continue;
      }
      if (hdl_.clocks() + 1 > tick(k)) throw std::logic_error("Loop: a tick passed without its inputs");
      hdl_.advance(std::min(edge, tick(k)) - 1 - hdl_.clocks());
    }
    if (hdl_.clocks() + 1 == tick(prepared_ + 1)) prepare(prepared_ + 1);
  }

  // Inputs of the next sample now (its predecessor must have ended): before a long shadow stream.
  void prepare_next() { prepare(prepared_ + 1); }
  int prepared() const { return prepared_; }

  const std::array<int64_t, 4>& adc(int k) const { return adc_.at(static_cast<size_t>(k)); }
  const std::array<int64_t, 4>& ref(int k) const { return ref_.at(static_cast<size_t>(k)); }
  Record& rec(int k) { return rec_[k]; }

 private:
  void prepare(int k) {
    if (k != prepared_ + 1) throw std::logic_error("Loop: inputs out of order");
    if (k > 0) {
      if (!rec_[k - 1].done) throw std::logic_error("Loop: sample " + std::to_string(k - 1) + " has not ended");
      Eigen::Vector4d i_c;
      for (int j = 0; j < 4; ++j) i_c[j] = t::pu(hdl_.dac_word(j));
      plant_.step(i_c, scenario_.disturbance());
    }
    scenario_.next();
    const Eigen::Vector4d x_m = plant_.output() + scenario_.noise();
    std::array<int64_t, 4> a{}, r{};
    for (int j = 0; j < 4; ++j) {
      a[j] = t::adc_word(x_m[j]);
      r[j] = t::adc_word(scenario_.reference()[j]);
      hdl_.set_adc_word(j, a[j]);
      hdl_.set_reference_word(j, r[j]);
    }
    adc_.push_back(a);
    ref_.push_back(r);
    prepared_ = k;
  }

  AmbControllerModel& hdl_;
  t::LinearPlant plant_;
  t::Scenario scenario_;
  uint64_t t0_ = 0;
  int prepared_ = -1;
  std::vector<std::array<int64_t, 4>> adc_, ref_;
  std::map<int, Record> rec_;
};

std::string compare(const ControllerSampleResult& g, const Record& h, int k) {
  std::ostringstream out;
  if (!h.done) {
    out << "sample " << k << ": the HDL did not finish it";
  } else if (g.dac_writes.size() != h.writes.size()) {
    out << "sample " << k << ": golden writes " << g.dac_writes.size() << " DAC words, HDL " << h.writes.size();
  } else {
    for (std::size_t n = 0; n < h.writes.size(); ++n) {
      const auto& a = g.dac_writes[n];
      const auto& b = h.writes[n];
      if (a.offset != b.offset || a.channel != b.channel || a.word != b.word) {
        out << "sample " << k << ", DAC write " << n << ": golden (clock " << a.offset << ", ch " << a.channel
            << ", word " << a.word << "), HDL (clock " << b.offset << ", ch " << b.channel << ", word " << b.word
            << ")";
        break;
      }
    }
    if (out.str().empty() && g.compute_clocks != h.compute_clocks)
      out << "sample " << k << ": compute clocks golden " << g.compute_clocks << ", HDL " << h.compute_clocks;
  }
  return out.str();
}

bool same_words(const ControllerSampleResult& g, const Record& h) {
  if (g.dac_writes.size() != h.writes.size()) return false;
  for (std::size_t n = 0; n < h.writes.size(); ++n)
    if (g.dac_writes[n].offset != h.writes[n].offset || g.dac_writes[n].channel != h.writes[n].channel ||
        g.dac_writes[n].word != h.writes[n].word)
      return false;
  return true;
}

// ---- bit-exact against the golden model -------------------------------------------------------

struct Event {
  uint64_t edge = 0;
  bool request = false;   // else a shadow write
  int address = 0;
  uint64_t word = 0;
};

TEST(ControllerBanks, BitExactWithRandomShadowWritesAndSwaps) {
  std::string va, vb;
  ASSERT_TRUE(pick_pair(&va, &vb)) << "need two uncompensated variants in controller.json; " << t::variants_problem();
  const int lanes = AmbControllerModel::kLanes;
  ASSERT_EQ(lanes, 1);
  const int depth = amb::contract::controller_lane_depth(lanes);
  const auto image_a = amb::golden::read_memh(t::image_dir(va) + "/prog_lane0.memh", 46, depth);
  const auto image_b = amb::golden::read_memh(t::image_dir(vb) + "/prog_lane0.memh", 46, depth);
  const int length = t::read_program(va).nonzero_coefficients + 16;

  AmbControllerModel hdl;
  hdl.load_program(t::controller_program(va));
  ControllerModel golden = t::golden_controller(va);
  ASSERT_EQ(hdl.active_bank(), golden.active_bank());
  ASSERT_EQ(hdl.bank_swap_count(), golden.bank_swap_count());
  Loop loop(hdl, 4242);
  std::mt19937_64 rng(0xba4c5eedull);
  constexpr int kSamples = 600;
  int requests = 0, writes = 0, at_tick = 0, in_sample = 0, at_end = 0, between = 0, random_words = 0;
  int last_compute = t::read_program(va).predicted_compute_clocks;
  loop.enable();
  for (int k = 0; k < kSamples; ++k) {
    const uint64_t T = loop.tick(k);
    loop.run_to(T);
    // this interval's events, offsets from the tick (distinct edges, in order)
    std::set<uint64_t> offsets;
    std::map<uint64_t, bool> is_request;
    auto add = [&](uint64_t off, bool req) {
      while (offsets.count(off)) ++off;
      if (off >= kTs - 1) return;   // keep the last clock before the next tick free
      offsets.insert(off);
      is_request[off] = req;
    };
    if (rng() % 2 == 0) {
      static const uint64_t kPlaces[] = {0, 0, 1, 2, 8, 9};
      const int pick = static_cast<int>(rng() % 5);
      uint64_t off;
      if (pick == 0) off = kPlaces[rng() % 6];                                           // at / by the tick
      else if (pick == 1) off = 9 + rng() % static_cast<uint64_t>(last_compute - 9);     // in the engine run
      else if (pick == 2) off = static_cast<uint64_t>(last_compute) - 1 + rng() % 3;    // the end edge +-1
      else off = static_cast<uint64_t>(last_compute) + 1 + rng() % (kTs - 2 - static_cast<uint64_t>(last_compute));
      add(off, true);
    }
    const int n_writes = static_cast<int>(rng() % 7);
    for (int n = 0; n < n_writes; ++n) add(rng() % (kTs - 1), false);
    std::vector<Event> events;
    for (uint64_t off : offsets) {
      Event e;
      e.edge = T + off;
      e.request = is_request[off];
      if (!e.request) {
        e.address = static_cast<int>(rng() % static_cast<uint64_t>(length));
        const int kind = static_cast<int>(rng() % 5);
        if (kind < 2) e.word = image_a[e.address];
        else if (kind < 4) e.word = image_b[e.address];
        else {
          e.word = rng() & ((uint64_t{1} << 45) - 1);   // any word but a stop
          ++random_words;
        }
      }
      events.push_back(e);
    }
    // golden: what happens at the tick edge, then the sample
    for (const Event& e : events) {
      if (e.edge != T) continue;
      if (e.request) golden.request_swap();
      else golden.write_shadow_word(0, e.address, e.word);
    }
    const ControllerSampleResult g = golden.step(loop.adc(k), loop.ref(k));
    const uint64_t E = T + static_cast<uint64_t>(g.compute_clocks);
    last_compute = g.compute_clocks;
    const int bank_of_sample = golden.active_bank();
    // the HDL: the events at their edges
    for (const Event& e : events) {
      loop.run_to(e.edge);
      if (e.request) {
        hdl.request_swap();
        hdl.step();   // edge e.edge
        const bool pending = e.edge > T && e.edge < E;
        ASSERT_EQ(hdl.swap_pending(), pending) << "sample " << k << ": request at tick + " << e.edge - T
                                               << " (the sample ends at + " << E - T << ")";
        ++requests;
        if (e.edge == T) ++at_tick;
        else if (e.edge < E) ++in_sample;
        else if (e.edge == E) ++at_end;
        else ++between;
      } else {
        hdl.write_shadow_word(0, e.address, e.word);
        ++writes;
      }
    }
    loop.run_to(loop.tick(k + 1));
    // golden: the rest in the HDL's order: during the sample's work (up to and including its
    // end edge) writes reach the shadow and a request waits for the end edge; after it, at once
    bool pending = false;
    for (const Event& e : events) {
      if (e.edge == T || e.edge > E) continue;
      if (e.request) pending = true;
      else golden.write_shadow_word(0, e.address, e.word);
    }
    if (pending) golden.request_swap();
    for (const Event& e : events) {
      if (e.edge <= E) continue;
      if (e.request) golden.request_swap();
      else golden.write_shadow_word(0, e.address, e.word);
    }
    const std::string why = compare(g, loop.rec(k), k);
    ASSERT_EQ(why, "");
    ASSERT_EQ(loop.rec(k).bank, bank_of_sample) << "sample " << k;
    ASSERT_EQ(hdl.active_bank(), golden.active_bank()) << "after sample " << k;
    ASSERT_EQ(hdl.bank_swap_count(), golden.bank_swap_count()) << "after sample " << k;
    ASSERT_FALSE(hdl.swap_pending()) << "after sample " << k;
  }
  // the shadow reads back as the golden shadow
  for (int a = 0; a < length; ++a)
    ASSERT_EQ(hdl.read_shadow_word(0, a), golden.shadow_word(0, a)) << "address " << a;
  const auto c = hdl.counters();
  EXPECT_EQ(c.overruns, 0u);
  EXPECT_GT(at_tick, 10);
  EXPECT_GT(in_sample, 10);
  EXPECT_GT(at_end, 10);
  EXPECT_GT(between, 10);
  std::printf("banks bit-exact: %d samples of %s, %d shadow writes (%d random words), %d swap requests "
              "(%d at the tick edge, %d during a sample, %d at its end edge, %d between samples), %u swaps\n",
              kSamples, va.c_str(), writes, random_words, requests, at_tick, in_sample, at_end, between,
              hdl.bank_swap_count() - 1);
}

// ---- the glitch test --------------------------------------------------------------------------

TEST(ControllerBanks, NoSampleMixesTwoCoefficientSets) {
  std::string va, vb;
  ASSERT_TRUE(pick_pair(&va, &vb)) << "need two uncompensated variants in controller.json; " << t::variants_problem();
  AmbControllerModel hdl;
  hdl.load_program(t::controller_program(va));
  const int bank0 = hdl.active_bank();
  Loop loop(hdl, 777);
  std::mt19937_64 rng(0x611c4ull);
  constexpr int kSamples = 1500;
  const uint64_t stream = static_cast<uint64_t>(amb::contract::controller_lane_depth(AmbControllerModel::kLanes));   // clocks of one load
  std::vector<uint64_t> request_edges;
  int streams_across_tick = 0, at_tick = 0, by_tick = 0, in_run = 0, at_end = 0, idle = 0;
  int compute = t::read_program(va).predicted_compute_clocks;
  bool next_is_b = true;
  loop.enable();
  while (true) {
    // 1. stream the other set into the shadow from a random clock
    const int k = loop.sample_at(hdl.clocks() + 1);
    uint64_t start = std::max(hdl.clocks() + 1, loop.tick(k) + 1 + rng() % (kTs - 1));
    if (loop.sample_at(start + stream) >= kSamples - 3) break;
    loop.run_to(start);
    const int ks = loop.sample_at(start);
    if (loop.sample_at(start + stream - 1) != ks) {
      // the stream crosses a tick: that sample's inputs first, so its predecessor must be over
      while (!loop.rec(ks).done) loop.run_to(hdl.clocks() + 2);
      if (loop.prepared() == ks) loop.prepare_next();
      ++streams_across_tick;
    }
    hdl.load_program_shadow(t::controller_program(next_is_b ? vb : va));
    // 2. the request: at a tick edge, next to it, in the engine run, at the end edge, or between
    const int kr = loop.sample_at(hdl.clocks() + 1) + 1;   // the next tick after the stream
    uint64_t at;
    switch (rng() % 6) {
      case 0: at = loop.tick(kr); ++at_tick; break;
      case 1: at = loop.tick(kr) + ((rng() & 1u) ? 1 : 0) - ((rng() & 1u) ? 1 : 0) + 8 * (rng() % 2); ++by_tick; break;
      case 2: at = loop.tick(kr) + 9 + rng() % static_cast<uint64_t>(compute - 10); ++in_run; break;
      case 3: at = loop.tick(kr) + static_cast<uint64_t>(compute); ++at_end; break;
      default: at = loop.tick(kr) + static_cast<uint64_t>(compute) + 1 + rng() % (kTs - 1 - compute); ++idle; break;
    }
    at = std::max(at, hdl.clocks() + 1);
    if (loop.sample_at(at) >= kSamples - 3) break;
    loop.run_to(at);
    hdl.request_swap();
    hdl.step();
    request_edges.push_back(at);
    // 3. wait for the swap before the next set goes into the shadow
    while (hdl.swap_pending()) loop.run_to(hdl.clocks() + 2);
    if (loop.rec(loop.sample_at(at)).compute_clocks > 0) compute = loop.rec(loop.sample_at(at)).compute_clocks;
    next_is_b = !next_is_b;
  }
  loop.run_to(loop.tick(kSamples));
  while (!loop.rec(kSamples - 1).done) hdl.step();
  EXPECT_EQ(hdl.counters().overruns, 0u);
  EXPECT_EQ(hdl.bank_swap_count(), 1 + request_edges.size());   // the start-up load, then one each

  // per sample: both references from the same state, the selected set must match exactly
  ControllerModel ga = t::golden_controller(va), gb = t::golden_controller(vb);
  const int states = t::controller_layout().max_states();
  int checked = 0, discriminating = 0, on_b = 0;
  std::size_t applied = 0;
  for (int k = 0; k < kSamples; ++k) {
    while (applied < request_edges.size() && request_edges[applied] <= loop.tick(k)) ++applied;
    const bool on_set_b = (applied % 2) == 1;
    const ControllerSampleResult ra = ga.step(loop.adc(k), loop.ref(k));
    const ControllerSampleResult rb = gb.step(loop.adc(k), loop.ref(k));
    const Record& h = loop.rec(k);
    const bool is_a = same_words(ra, h), is_b = same_words(rb, h);
    ASSERT_TRUE(is_a || is_b) << "sample " << k << " mixes the two coefficient sets: its DAC words are neither "
                              << va << "'s nor " << vb << "'s (" << compare(on_set_b ? rb : ra, h, k) << ")";
    ASSERT_EQ(on_set_b ? is_b : is_a, true) << "sample " << k << " ran on " << (is_b ? vb : va)
                                            << ", the swap rule selects " << (on_set_b ? vb : va) << " ("
                                            << applied << " requests at or before its tick)";
    ASSERT_EQ(h.bank, bank0 ^ static_cast<int>(applied % 2)) << "sample " << k;
    ASSERT_EQ(h.compute_clocks, (on_set_b ? rb : ra).compute_clocks) << "sample " << k;
    Record as_b;
    as_b.writes = rb.dac_writes;
    if (!same_words(ra, as_b)) ++discriminating;
    on_b += on_set_b ? 1 : 0;
    ++checked;
    // the states carry over from the set this sample ran on
    ControllerModel& from = on_set_b ? gb : ga;
    ControllerModel& to = on_set_b ? ga : gb;
    for (int i = 0; i < states; ++i) to.set_state(i, from.state(i));
  }
  const int swaps = static_cast<int>(request_edges.size());
  EXPECT_GE(swaps, 150);
  EXPECT_GT(discriminating, checked * 9 / 10) << "the two sets hardly differ: the test would not see a mixture";
  std::printf("no mixture: %d samples checked (%d on %s, %d on %s), %d swaps, %d streams of %llu words "
              "(%d across a tick); requests: %d at a tick edge, %d by it (+-1, +8), %d in the engine run, "
              "%d at the end edge, %d between samples; %d samples where %s and %s differ\n",
              checked, checked - on_b, va.c_str(), on_b, vb.c_str(), swaps, swaps,
              static_cast<unsigned long long>(stream), streams_across_tick, at_tick, by_tick, in_run, at_end, idle,
              discriminating, va.c_str(), vb.c_str());
}

// A request that rides on an edge the fast path jumps over (advance_fast: one evaluated edge for
// many idle clocks) swaps exactly as clock by clock: the same DAC writes at the same clocks.
TEST(ControllerBanks, SwapOnASkippedEdgeAsClockByClock) {
  std::string va, vb;
  ASSERT_TRUE(pick_pair(&va, &vb)) << t::variants_problem();
  std::vector<std::vector<ControllerDacWrite>> logs(2);
  std::vector<uint64_t> evaluations(2);
  for (int fast = 0; fast < 2; ++fast) {
    AmbControllerModel hdl;
    hdl.load_program(t::controller_program(va));
    hdl.on_dac_write([&logs, fast](const ControllerDacWrite& w) { logs[fast].push_back(w); });
    auto run = [&](uint64_t n) { fast ? hdl.advance_fast(n) : hdl.advance(n); };
    for (int j = 0; j < 4; ++j) hdl.set_adc_word(j, 50000 * (j + 1));
    const uint64_t t0 = hdl.clocks() + 1;    // the first tick
    hdl.set_enable(true);
    run(2 * kTs + 3000);                     // two samples, then idle in the third period
    ASSERT_TRUE(hdl.quiescent());
    hdl.load_program_shadow(t::controller_program(vb));   // 4096 clocks: across the next tick
    run(t0 + 3 * kTs + 2500 - 1 - hdl.clocks());  // idle again, 2500 clocks after the 4th tick
    ASSERT_TRUE(hdl.quiescent());
    ASSERT_EQ(hdl.bank_swap_count(), 1u);
    hdl.request_swap();                      // rides on the next edge: a jumped one when fast
    run(3 * kTs);
    EXPECT_EQ(hdl.bank_swap_count(), 2u);
    evaluations[fast] = hdl.evaluations();
  }
  ASSERT_EQ(logs[0].size(), logs[1].size());
  for (std::size_t n = 0; n < logs[0].size(); ++n) {
    EXPECT_EQ(logs[0][n].clock, logs[1][n].clock) << n;
    EXPECT_EQ(logs[0][n].word, logs[1][n].word) << n;
  }
  EXPECT_LT(evaluations[1], evaluations[0]);
}

}  // namespace
