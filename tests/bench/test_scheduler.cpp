// GoogleTest of the lock-step scheduler (host/bench/scheduler.h) and its loop controllers.
//
// With a fake controller: the ADC words reach the controller at the sample instants (the plant
// at exactly that time), DAC writes reach the plant at its first step boundary at or after the
// writing edge, actions happen at sample instants, per-clock extensions see every edge once and
// change nothing. With the Verilated controller: its ticks are the bench's sample instants, the
// DAC writes carry the latency the HDL counted, skip_idle gives the same bits, and the float loop
// writes its DAC channels at the HDL's offsets.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "bench/extensions.h"
#include "bench/float_loop.h"
#include "bench/hdl_loop.h"
#include "bench/run.h"
#include "bench/scenario.h"
#include "bench/scheduler.h"
#include "model/bundle.h"
#include "plant/model.h"
#include "plant/plant.h"

namespace amb::bench {
namespace {

std::string model_dir() {
  const char* env = std::getenv("AMB_MODEL_DIR");
  return env && *env ? env : AMB_MODEL_DIR;
}

const model::ModelBundle& bundle() {
  static const std::shared_ptr<const model::ModelBundle> b = model::ModelBundle::load(model_dir());
  return *b;
}

const plant::PlantModel& model() { return bundle().plant(); }

// A controller that latches the ADC words at every tick (multiples of 5000 edges) and writes
// DAC channel 0 at tick + offset with a value that encodes the tick: 0.01 pu x (k mod 50).
class FakeLoop final : public LoopController {
 public:
  explicit FakeLoop(int offset) : offset_(offset) {}
  std::string implementation() const override { return "fake"; }
  std::string variant() const override { return "fake"; }
  bool compensation() const override { return false; }
  bool quantised_dac() const override { return false; }
  void set_adc_words(const plant::Words& w) override { presented_ = w; }
  void set_reference_pu(int axis, double pu) override { reference_[static_cast<size_t>(axis)] = pu; }
  void enable() override { enabled_ = true; }
  void run(uint64_t clocks, std::vector<DacWrite>& writes) override {
    for (uint64_t i = 0; i < clocks; ++i, ++edge_) {
      if (!enabled_) continue;
      if (edge_ % kSampleClocks == 0) {
        latched.push_back({edge_, presented_});
        latched_reference.push_back(reference_[0]);
        pending_tick_ = edge_;
        pending_ = true;
      }
      if (pending_ && edge_ == pending_tick_ + static_cast<uint64_t>(offset_)) {
        DacWrite w;
        w.clock = edge_;
        w.tick_clock = pending_tick_;
        w.channel = 0;
        w.pu = 0.01 * static_cast<double>((pending_tick_ / kSampleClocks) % 50);
        writes.push_back(w);
        pending_ = false;
      }
    }
    runs += 1;
    clocks_run += clocks;
  }
  LoopCounters counters() const override { return {}; }

  struct Latch {
    uint64_t edge;
    plant::Words words;
  };
  std::vector<Latch> latched;
  std::vector<double> latched_reference;
  uint64_t runs = 0, clocks_run = 0;

 private:
  int offset_;
  plant::Words presented_{};
  std::array<double, kAxes> reference_{};
  bool enabled_ = false, pending_ = false;
  uint64_t edge_ = 0, pending_tick_ = 0;
};

// Records what the extensions see.
class Recorder final : public Extension {
 public:
  explicit Recorder(unsigned events) : events_(events) {}
  unsigned events() const override { return events_; }
  void on_clock(const Scheduler&, uint64_t clock) override { clocks.push_back(clock); }
  void on_plant_step(const Scheduler& s) override {
    step_clocks.push_back(s.clock());
    step_reference_a.push_back(s.plant().current_reference_a()[0]);
  }
  void on_sample(const Scheduler& s, const SampleEvent& e) override {
    sample_clocks.push_back(e.clock);
    plant_clock_at_sample.push_back(s.plant().clock());
    adc.push_back(s.plant().adc_words());
    disturbance.push_back(s.disturbance_x_n());
  }
  void on_dac_write(const Scheduler& s, const DacWrite& w) override {
    writes.push_back(w);
    plant_clock_at_write.push_back(s.clock());
  }
  std::vector<uint64_t> clocks, step_clocks, sample_clocks, plant_clock_at_sample, plant_clock_at_write;
  std::vector<double> step_reference_a, disturbance;
  std::vector<plant::Words> adc;
  std::vector<DacWrite> writes;

 private:
  unsigned events_;
};

TEST(Scheduler, SampleInstants) {
  EXPECT_EQ(sample_clock_at_or_after(0.0), 0u);
  EXPECT_EQ(sample_clock_at_or_after(0.005), 500000u);
  EXPECT_EQ(sample_clock_at_or_after(0.00500001), 505000u);
  EXPECT_EQ(sample_clock_at_or_after(1e-8), 5000u);
  EXPECT_THROW(sample_clock_at_or_after(-1e-3), std::invalid_argument);
  std::printf("sample instants: 0.005 s -> clock %llu (bound: 500000)\n",
              static_cast<unsigned long long>(sample_clock_at_or_after(0.005)));
}

TEST(Scheduler, AdcWordsAtTheSampleInstants) {
  plant::Plant plant(model());
  FakeLoop loop(1234);
  Scheduler s(model(), plant, loop);
  Recorder rec(Extension::kSample);
  s.add(rec);
  s.schedule_disturbance(0.0004, 200.0, 0.0);  // something to move the rotor
  s.run(30 * kSampleClocks);
  ASSERT_EQ(rec.sample_clocks.size(), 31u);
  ASSERT_EQ(loop.latched.size(), 31u);
  for (size_t k = 0; k < rec.sample_clocks.size(); ++k) {
    EXPECT_EQ(rec.sample_clocks[k], k * kSampleClocks);
    EXPECT_EQ(rec.plant_clock_at_sample[k], k * kSampleClocks) << "the plant is at the sample instant";
    EXPECT_EQ(loop.latched[k].edge, k * kSampleClocks) << "the tick edge is the sample instant";
    EXPECT_EQ(loop.latched[k].words, rec.adc[k]) << "the controller latched the plant's words of that instant";
  }
  // The disturbance scheduled at 0.4 ms starts at the first sample instant at or after it (8 x 50 us).
  EXPECT_EQ(rec.disturbance[7], 0.0);
  EXPECT_EQ(rec.disturbance[8], 200.0);
  // Edges: 0 .. planned, one run() a plant step plus edge 0.
  EXPECT_EQ(loop.clocks_run, 30 * kSampleClocks + 1);
  EXPECT_EQ(loop.runs, 30 * kSampleClocks / static_cast<uint64_t>(plant.step_clocks()) + 1);
  EXPECT_NE(rec.adc.back(), rec.adc.front()) << "the rotor moved (the test would not see a wrong instant otherwise)";
}

TEST(Scheduler, DacWritesReachThePlantAtTheNextStepBoundary) {
  for (int offset : {1, 499, 500, 501, 1234}) {
    plant::Plant plant(model());
    FakeLoop loop(offset);
    Scheduler s(model(), plant, loop);
    Recorder rec(Extension::kDacWrite | Extension::kPlantStep);
    s.add(rec);
    s.run(20 * kSampleClocks);
    const auto step = static_cast<uint64_t>(plant.step_clocks());
    ASSERT_GE(rec.writes.size(), 19u);
    for (size_t i = 0; i < rec.writes.size(); ++i) {
      const DacWrite& w = rec.writes[i];
      EXPECT_EQ(w.clock, w.tick_clock + static_cast<uint64_t>(offset));
      // Handed to the plant at the first step boundary >= the writing edge.
      const uint64_t boundary = (w.clock + step - 1) / step * step;
      EXPECT_EQ(rec.plant_clock_at_write[i], boundary) << "offset " << offset << ", write " << i;
      // ... and the step that starts there integrates with it: after that step the plant holds it.
      const size_t step_index = boundary / step;  // step_clocks[step_index] = boundary + step
      ASSERT_LT(step_index, rec.step_clocks.size());
      EXPECT_EQ(rec.step_clocks[step_index], boundary + step);
      EXPECT_DOUBLE_EQ(rec.step_reference_a[step_index], w.pu * model().current_base_a);
      if (step_index >= 1 && w.pu != 0.0 && i > 0) {
        EXPECT_NE(rec.step_reference_a[step_index - 1], w.pu * model().current_base_a)
            << "not before the boundary (offset " << offset << ")";
      }
    }
  }
  std::printf("DAC writes at edge c act from the plant step boundary ceil(c / P) x P (P = %d clocks)\n",
              plant::Plant(model()).step_clocks());
}

TEST(Scheduler, PerClockExtensionsSeeEveryEdgeAndChangeNothing) {
  constexpr uint64_t kClocks = 4 * kSampleClocks;
  plant::Plant a(model()), b(model());
  FakeLoop la(777), lb(777);
  Scheduler sa(model(), a, la), sb(model(), b, lb);
  Recorder clocks(Extension::kClock);
  sb.add(clocks);
  sa.schedule_disturbance(0.0, 300.0, 0.0);
  sb.schedule_disturbance(0.0, 300.0, 0.0);
  sa.run(kClocks);
  sb.run(kClocks);
  ASSERT_EQ(clocks.clocks.size(), kClocks + 1);
  for (uint64_t i = 0; i < clocks.clocks.size(); ++i) ASSERT_EQ(clocks.clocks[i], i);
  EXPECT_EQ(lb.runs, kClocks + 1) << "one edge a call when an extension asks for clocks";
  for (int j = 0; j < kAxes; ++j) {
    EXPECT_EQ(a.sensor_displacement_m()[static_cast<size_t>(j)], b.sensor_displacement_m()[static_cast<size_t>(j)]);
    EXPECT_EQ(a.adc_words()[static_cast<size_t>(j)], b.adc_words()[static_cast<size_t>(j)]);
  }
  EXPECT_NE(a.sensor_displacement_m()[0], 0.0);
}

TEST(Scheduler, ReferencesLatchedAtTheirSample) {
  plant::Plant plant(model());
  FakeLoop loop(100);
  Scheduler s(model(), plant, loop);
  s.schedule_reference(0.00025, 0, 0.3);  // 5 samples
  s.run(10 * kSampleClocks);
  ASSERT_EQ(loop.latched_reference.size(), 11u);
  EXPECT_EQ(loop.latched_reference[4], 0.0);
  EXPECT_EQ(loop.latched_reference[5], 0.3);
  EXPECT_EQ(s.reference_pu()[0], 0.3);
}

TEST(Scheduler, RejectsAPlantStepThatDoesNotDivideTheSample) {
  plant::PlantOptions o = model().defaults;
  o.step_clocks = 300;  // 3 us: fine for RK4, but 5000 / 300 is not whole
  o.modulation_delay = false;  // (the 25 us delay must be whole steps too)
  plant::Plant plant(model(), o);
  FakeLoop loop(1);
  EXPECT_THROW(Scheduler(model(), plant, loop), std::invalid_argument);
}

// ---- the model bundle (host/model) ------------------------------------------------------------

TEST(ModelBundle, ReadsEachArtefactOnce) {
  const model::ModelBundle& b = bundle();
  const auto first = b.controller_program("flexible_balanced", 1);
  EXPECT_EQ(first.get(), b.controller_program("flexible_balanced", 1).get()) << "the image is read once";
  EXPECT_NE(first.get(), b.controller_program("flexible_balanced", 4).get()) << "another lane count, another image";
  EXPECT_EQ(first->lanes(), 1);
  EXPECT_EQ(first->depth(), contract::kControllerProgramDepth);
  EXPECT_EQ(first->words(), static_cast<uint64_t>(contract::kControllerProgramDepth));
  // four lanes share the bank: a quarter of its words each, the same words in all
  const auto four = b.controller_program("flexible_balanced", 4);
  EXPECT_EQ(four->lanes(), 4);
  EXPECT_EQ(four->depth(), contract::kControllerProgramDepth / 4);
  EXPECT_EQ(four->words(), static_cast<uint64_t>(contract::kControllerProgramDepth));
  EXPECT_EQ(&b.system("flexible_balanced"), &b.system("flexible_balanced", b.dir())) << "\"\" is the bundle's folder";
  EXPECT_EQ(&b.controller_file(), &b.controller_file(b.dir()));
  EXPECT_FALSE(b.designs("flexible_balanced").empty());
}

TEST(ModelBundle, ErrorsNameTheFileTheKeyTheProblemAndTheFix) {
  try {
    model::ModelBundle::load("/nonexistent/model");
    FAIL() << "no error for a missing model folder";
  } catch (const model::ModelError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/model");
    EXPECT_EQ(e.key(), "<folder>");
    EXPECT_EQ(std::string(e.what()), "/nonexistent/model: <folder>: no such model folder (build it: cmake --build "
                                     "build --target model, or give --model DIR)");
  }
  try {
    bundle().system("no_such_variant");
    FAIL() << "no error for a missing variant";
  } catch (const model::ModelError& e) {
    EXPECT_EQ(e.file(), bundle().dir() + "/controller.json");
    EXPECT_EQ(e.key(), "no_such_variant");
    EXPECT_EQ(e.problem(), "missing");
    EXPECT_FALSE(e.fix().empty());
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
  try {
    bundle().controller_program("no_such_variant", 1);
    FAIL() << "no error for a missing program image";
  } catch (const model::ModelError& e) {
    EXPECT_EQ(e.file(), bundle().dir() + "/controller/no_such_variant/lanes1/program.json");
    EXPECT_EQ(e.key(), "<file>");
  }
}

// ---- the Verilated controller --------------------------------------------------------------

HdlLoopOptions hdl_options(const std::string& variant, bool skip_idle = false) {
  HdlLoopOptions o;
  o.program = bundle().controller_program(variant, o.lanes);
  o.table_dir = bundle().interp_dir();
  o.variant = variant;
  o.skip_idle = skip_idle;
  return o;
}

TEST(HdlLoop, TicksAreTheSampleInstantsAndWritesCarryTheCountedLatency) {
  plant::Plant plant(model());
  HdlLoop loop(hdl_options("flexible_balanced"));
  Scheduler s(model(), plant, loop);
  Recorder rec(Extension::kDacWrite);
  s.add(rec);
  s.schedule_disturbance(0.0005, 300.0, 0.0);
  s.run(40 * kSampleClocks);
  const LoopCounters c = s.counters();
  EXPECT_EQ(c.samples, 41u) << "ticks at clocks 0, 5000, ..., 200000";
  EXPECT_EQ(c.overruns, 0u);
  // Four DAC channels a sample; the tick at the run's last clock writes after the end.
  ASSERT_EQ(rec.writes.size(), 4u * 40u);
  int max_offset = 0;
  for (const DacWrite& w : rec.writes) {
    EXPECT_EQ(w.tick_clock % kSampleClocks, 0u);
    EXPECT_GT(w.clock, w.tick_clock);
    max_offset = std::max(max_offset, static_cast<int>(w.clock - w.tick_clock));
  }
  EXPECT_EQ(rec.writes.front().tick_clock, 0u) << "the first tick is bench clock 0";
  EXPECT_EQ(max_offset, c.adc_to_dac_clocks_max) << "the last DAC write is the HDL's ADC-to-DAC count";
  std::printf("HDL flexible_balanced: ADC-to-DAC %d clocks (last write), compute %d clocks, bound Ts = 5000\n",
              c.adc_to_dac_clocks_max, c.compute_clocks_max);
}

TEST(HdlLoop, SkipIdleGivesTheSameBits) {
  Trajectory t[2];
  LoopCounters c[2];
  for (int fast = 0; fast < 2; ++fast) {
    plant::Plant plant(model());
    HdlLoop loop(hdl_options("flexible_balanced", fast == 1));
    Scheduler s(model(), plant, loop);
    SignalSink sink;
    sink.keep_trajectory(200);
    s.add(sink);
    s.schedule_disturbance(0.0005, 400.0, 0.0);
    s.run(100 * kSampleClocks);
    t[fast] = sink.trajectory();
    c[fast] = s.counters();
  }
  ASSERT_EQ(t[0].sensor_pu.size(), t[1].sensor_pu.size());
  for (size_t i = 0; i < t[0].sensor_pu.size(); ++i) ASSERT_EQ(t[0].sensor_pu[i], t[1].sensor_pu[i]) << "sample " << i;
  EXPECT_EQ(c[0].adc_to_dac_clocks_max, c[1].adc_to_dac_clocks_max);
  EXPECT_LT(c[1].evaluations, c[0].evaluations);
  std::printf("skip_idle: %llu of %llu clock edges evaluated, same bits\n",
              static_cast<unsigned long long>(c[1].evaluations), static_cast<unsigned long long>(c[0].evaluations));
}

TEST(FloatLoop, WritesAtTheOffsetsTheHdlMeasured) {
  const auto offsets = measure_hdl_dac_offsets(bundle(), "flexible_balanced", false,
                                               verilated::Interpolator::kSumOfAreas);
  plant::Plant plant(model());
  FloatLoop loop(controller::FloatController::load(model_dir(), "flexible_balanced"), "flexible_balanced", offsets);
  Scheduler s(model(), plant, loop);
  Recorder rec(Extension::kDacWrite);
  s.add(rec);
  s.run(10 * kSampleClocks);
  ASSERT_EQ(rec.writes.size(), 4u * 10u);  // the last tick (the run's end) writes after it
  for (const DacWrite& w : rec.writes)
    EXPECT_EQ(w.clock - w.tick_clock, static_cast<uint64_t>(offsets[static_cast<size_t>(w.channel)]));
  std::printf("float loop: DAC offsets from the HDL probe %d %d %d %d clocks\n", offsets[0], offsets[1], offsets[2],
              offsets[3]);
}

TEST(Run, SuffixOfTheSecondRunsFiles) {
  EXPECT_EQ(with_suffix("out/run.csv", "uncompensated"), "out/run.uncompensated.csv");
  EXPECT_EQ(with_suffix("trace.fst", "float"), "trace.float.fst");
  EXPECT_EQ(with_suffix("", "float"), "");
  EXPECT_EQ(with_suffix("a.csv", ""), "a.csv");
}

TEST(Run, SameSeedSameTrajectoryOtherSeedNot) {
  const Scenario& sc = *find_scenario("disturbance");
  BenchRequest rq;
  rq.duration_s = 0.01;
  RunSpec spec;
  spec.implementation = "hdl";
  spec.variant = "flexible_balanced";
  spec.keep_trajectory = true;
  rq.seed = 7;
  const RunResult a = run_once(bundle(), sc, rq, spec);
  const RunResult b = run_once(bundle(), sc, rq, spec);
  rq.seed = 8;
  const RunResult c = run_once(bundle(), sc, rq, spec);
  ASSERT_EQ(a.trajectory.sensor_pu.size(), 201u);
  EXPECT_EQ(a.trajectory.sensor_pu, b.trajectory.sensor_pu);
  EXPECT_NE(a.trajectory.sensor_pu, c.trajectory.sensor_pu) << "the seed reaches the noise";
}

}  // namespace
}  // namespace amb::bench
