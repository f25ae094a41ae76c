#include "bench/sweep.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bench/format.h"

namespace amb::bench {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kCrestPasses = 40;  // clip-and-reproject passes of the multisine's phases
constexpr double kSampleHz = static_cast<double>(kClockHz) / static_cast<double>(kSampleClocks);

// cos / sin of the grid lines of an N-sample period: line k at sample n is the turn k n mod N,
// which keeps every argument exact for any period. Both the multisine and the estimate use it.
class LineTable {
 public:
  explicit LineTable(int n) : n_(n), cos_(static_cast<size_t>(n)), sin_(static_cast<size_t>(n)) {
    for (int t = 0; t < n; ++t) {
      cos_[static_cast<size_t>(t)] = std::cos(2.0 * kPi * t / n);
      sin_[static_cast<size_t>(t)] = std::sin(2.0 * kPi * t / n);
    }
  }
  size_t turn(int k, int n) const { return static_cast<size_t>((static_cast<int64_t>(k) * n) % n_); }
  double cos_at(int k, int n) const { return cos_[turn(k, n)]; }
  double sin_at(int k, int n) const { return sin_[turn(k, n)]; }
  // X[k] = sum_n x[n] e^{-j 2 pi k n / N} over the period starting at x
  std::complex<double> dft(const double* x, int k) const {
    double re = 0.0, im = 0.0;
    for (int t = 0; t < n_; ++t) {
      const size_t w = turn(k, t);
      re += x[t] * cos_[w];
      im -= x[t] * sin_[w];
    }
    return {re, im};
  }

 private:
  int n_;
  std::vector<double> cos_, sin_;
};

}  // namespace

int bearing_axis_of(const std::string& name) {
  for (int j = 0; j < kAxes; ++j)
    if (name == kBearingAxisNames[static_cast<size_t>(j)] || name == std::to_string(j)) return j;
  return -1;
}


Multisine::Multisine(int period_samples, double sample_hz, double f_min_hz, double f_max_hz, int target_lines,
                     double rms)
    : n_(period_samples), sample_hz_(sample_hz) {
  const double df = sample_hz / n_;
  for (int m = 0; m < target_lines; ++m) {
    const double f = target_lines == 1 ? f_min_hz
                                       : f_min_hz * std::pow(f_max_hz / f_min_hz, static_cast<double>(m) / (target_lines - 1));
    const int k = std::max(1, static_cast<int>(std::lround(f / df)));
    if (k < n_ / 2 && (bins_.empty() || k > bins_.back())) bins_.push_back(k);
  }
  const auto lines = static_cast<double>(bins_.size());
  amplitude_ = rms * std::sqrt(2.0 / lines);  // M equal cosines of amplitude A: rms A sqrt(M / 2)
  const LineTable table(n_);
  auto synthesise = [&](const std::vector<double>& phase, std::vector<double>& x) {
    x.assign(static_cast<size_t>(n_), 0.0);
    for (size_t m = 0; m < bins_.size(); ++m) {
      const double c = std::cos(phase[m]), s = std::sin(phase[m]);
      for (int n = 0; n < n_; ++n) {
        // cos(wt + phi) = cos wt cos phi - sin wt sin phi
        x[static_cast<size_t>(n)] += amplitude_ * (table.cos_at(bins_[m], n) * c - table.sin_at(bins_[m], n) * s);
      }
    }
  };
  auto peak_of = [](const std::vector<double>& x) {
    double p = 0.0;
    for (double v : x) p = std::max(p, std::fabs(v));
    return p;
  };
  // Schroeder's phases, then a fixed number of clip-and-reproject passes (the amplitudes stay,
  // the phases move towards a lower crest factor); the lowest peak met is kept. No random draw:
  // the same options give the same signal.
  std::vector<double> phase(bins_.size()), best;
  for (size_t m = 0; m < bins_.size(); ++m)
    phase[m] = -kPi * static_cast<double>(m) * static_cast<double>(m + 1) / lines;
  std::vector<double> x;
  double best_peak = 0.0;
  for (int pass = 0; pass <= kCrestPasses; ++pass) {
    synthesise(phase, x);
    const double p = peak_of(x);
    if (pass == 0 || p < best_peak) {
      best_peak = p;
      best = phase;
    }
    if (pass == kCrestPasses) break;
    const double limit = 0.85 * p;
    for (double& v : x) v = std::clamp(v, -limit, limit);
    for (size_t m = 0; m < bins_.size(); ++m) phase[m] = std::arg(table.dft(x.data(), bins_[m]));
  }
  phases_ = best;
  synthesise(phases_, values_);
  peak_ = peak_of(values_);
}

std::vector<double> Multisine::frequencies_hz() const {
  std::vector<double> f;
  for (int k : bins_) f.push_back(k * sample_hz_ / n_);
  return f;
}

void Sweep::check(const SweepOptions& o) {
  if (o.axes.empty()) throw std::invalid_argument("--sweep-axes: give at least one bearing axis");
  for (size_t i = 0; i < o.axes.size(); ++i) {
    if (o.axes[i] < 0 || o.axes[i] >= kAxes)
      throw std::invalid_argument("--sweep-axes: axis " + std::to_string(o.axes[i]) + " is not 0..3");
    for (size_t k = 0; k < i; ++k)
      if (o.axes[k] == o.axes[i])
        throw std::invalid_argument(std::string("--sweep-axes: ") + kBearingAxisNames[static_cast<size_t>(o.axes[i])] +
                                    " is given twice");
  }
  if (o.period_samples < kMinPeriodSamples || o.period_samples > kMaxPeriodSamples)
    throw std::invalid_argument("--sweep-period-samples " + std::to_string(o.period_samples) + ": must be in [" +
                                std::to_string(kMinPeriodSamples) + ", " + std::to_string(kMaxPeriodSamples) +
                                "] (the line spacing is 20 kHz / N)");
  if (o.periods < kMinPeriods || o.periods > kMaxPeriods)
    throw std::invalid_argument("--sweep-periods " + std::to_string(o.periods) + ": must be in [" +
                                std::to_string(kMinPeriods) + ", " + std::to_string(kMaxPeriods) +
                                "] (a coherence needs at least two averages)");
  if (o.transient_periods < 1)
    throw std::invalid_argument("the sweep needs at least one transient period before it averages");
  if (!(o.rms_pu > 0.0 && o.rms_pu <= kMaxSweepRmsPu))
    throw std::invalid_argument("--sweep-amplitude " + fmt(o.rms_pu) + ": must be in (0, " + fmt(kMaxSweepRmsPu) +
                                "] pu rms (a small signal: the estimate is of the linear loop)");
  if (!(o.f_min_hz > 0.0 && o.f_max_hz > o.f_min_hz && o.f_max_hz < kSampleHz / 2))
    throw std::invalid_argument("the sweep's band must satisfy 0 < f_min < f_max < 10 kHz");
  if (o.f_max_hz / (kSampleHz / o.period_samples) < 2.0)
    throw std::invalid_argument("--sweep-period-samples " + std::to_string(o.period_samples) +
                                ": too few lines in the band; give a longer period");
}

Sweep::Sweep(const SweepOptions& o, double current_base_a)
    : options_(o),
      base_a_(current_base_a),
      signal_((check(o), o.period_samples), kSampleHz, o.f_min_hz, o.f_max_hz, o.target_lines, o.rms_pu * current_base_a) {
  records_.resize(o.axes.size());
  // every averaged sample's room up front: nothing allocates in the scheduler's loop
  const auto averaged = static_cast<size_t>(o.periods) * static_cast<size_t>(o.period_samples);
  for (Record& r : records_) {
    r.d.reserve(averaged);
    r.c.reserve(averaged);
    r.u.reserve(averaged);
  }
}

uint64_t Sweep::axis_samples(const SweepOptions& o) {
  return static_cast<uint64_t>(o.transient_periods + o.periods) * static_cast<uint64_t>(o.period_samples);
}

uint64_t Sweep::run_samples(const SweepOptions& o) { return axis_samples(o) * o.axes.size() + 1; }

double Sweep::current_a(int channel, uint64_t sample) const {
  const uint64_t i = sample / axis_samples();
  if (i >= options_.axes.size() || options_.axes[i] != channel) return 0.0;
  return signal_.value(static_cast<int>((sample % axis_samples()) % static_cast<uint64_t>(options_.period_samples)));
}

void Sweep::on_sample(const Scheduler& s, const SampleEvent& e) {
  if (e.sample == 0) return;
  const uint64_t k = e.sample - 1;  // the sample whose DAC writes the plant holds now
  const uint64_t i = k / axis_samples();
  if (i >= options_.axes.size()) return;
  const uint64_t offset = k % axis_samples();
  const auto skip = static_cast<uint64_t>(options_.transient_periods) * static_cast<uint64_t>(options_.period_samples);
  if (offset < skip) return;
  const auto j = static_cast<size_t>(options_.axes[i]);
  const plant::Plant& p = s.plant();
  Record& r = records_[i];
  const double d = p.current_excitation_a()[j], c = p.dac_current_a()[j], u = p.current_reference_a()[j];
  r.d.push_back(d);
  r.c.push_back(c);
  r.u.push_back(u);
  if (u != c + d) ++r.clipped;
  r.max_abs_u = std::max(r.max_abs_u, std::fabs(u));
}

std::vector<AxisResponse> Sweep::estimate() const {
  std::vector<AxisResponse> out;
  const int n = options_.period_samples;
  const std::vector<int>& bins = signal_.bins();
  const std::vector<double> freqs = signal_.frequencies_hz();
  const LineTable table(n);
  for (size_t i = 0; i < records_.size(); ++i) {
    const Record& r = records_[i];
    const size_t periods = r.d.size() / static_cast<size_t>(n);
    if (periods < static_cast<size_t>(options_.periods)) continue;  // the run stopped early
    AxisResponse a;
    a.axis = options_.axes[i];
    a.frequencies_hz = freqs;
    a.averages = static_cast<int>(periods);
    a.clipped_samples = r.clipped;
    a.max_current_pu = r.max_abs_u / base_a_;
    a.first_sample = i * axis_samples() + static_cast<uint64_t>(options_.transient_periods) * static_cast<uint64_t>(n);
    a.last_sample = (i + 1) * axis_samples() - 1;
    for (size_t m = 0; m < bins.size(); ++m) {
      std::complex<double> s_du, s_dc;
      double s_dd = 0.0, s_uu = 0.0;
      for (size_t p = 0; p < periods; ++p) {
        const size_t first = p * static_cast<size_t>(n);
        const std::complex<double> D = table.dft(&r.d[first], bins[m]), C = table.dft(&r.c[first], bins[m]),
                                   U = table.dft(&r.u[first], bins[m]);
        s_du += std::conj(D) * U;
        s_dc += std::conj(D) * C;
        s_dd += std::norm(D);
        s_uu += std::norm(U);
      }
      const std::complex<double> S = s_du / s_dd;
      a.sensitivity.push_back(S);
      a.open_loop.push_back(-s_dc / s_du);
      a.coherence.push_back(s_uu > 0.0 ? std::norm(s_du) / (s_dd * s_uu) : 0.0);
      if (std::abs(S) > a.peak_magnitude) {
        a.peak_magnitude = std::abs(S);
        a.peak_hz = freqs[m];
      }
    }
    a.zone = sensitivity_zone(a.peak_magnitude);
    out.push_back(std::move(a));
  }
  return out;
}

}  // namespace amb::bench
