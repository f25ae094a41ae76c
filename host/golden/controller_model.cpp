#include "golden/controller_model.h"

#include <algorithm>
#include <map>
#include <memory>
#include <stdexcept>

#include "golden/fixed_point.h"
#include "golden/interp_model.h"

namespace amb::golden {

InterpolationFunction make_interpolation(ControllerInterpolator method, const std::string& table_dir) {
  if (method == ControllerInterpolator::kQuadratic) {
    auto model = std::make_shared<QuadraticModel>(QuadraticModel::load(table_dir + "/quadratic"));
    return [model](int64_t position, int64_t force) {
      const InterpResult r = model->evaluate(position, force);
      return InterpolatedCurrent{r.current, r.clamped, r.saturated};
    };
  }
  auto model = std::make_shared<BilinearModel>(BilinearModel::load(table_dir + "/bilinear"));
  return [model](int64_t position, int64_t force) {
    const InterpResult r = model->evaluate(position, force);
    return InterpolatedCurrent{r.current, r.clamped, r.saturated};
  };
}

ControllerModel::ControllerModel(MacLayout layout, ControllerInterpolator method,
                                 InterpolationFunction interpolation)
    : engine_(layout), method_(method), interpolation_(std::move(interpolation)) {}

void ControllerModel::load_program_shadow_dir(const std::string& image_dir) {
  for (int lane = 0; lane < layout().lanes; ++lane)
    engine_.load_program_memh(lane, image_dir + "/prog_lane" + std::to_string(lane) + ".memh");
}

void ControllerModel::load_program_dir(const std::string& image_dir) {
  load_program_shadow_dir(image_dir);
  request_swap();
}

void ControllerModel::request_swap() {
  engine_.request_swap();
  engine_.swap_boundary();   // between samples: at once
}

void ControllerModel::clear_states() {
  for (int i = 0; i < layout().max_states(); ++i) engine_.set_state(i, 0);
}

ControllerSampleResult ControllerModel::step(const std::array<int64_t, kAxes>& adc,
                                             const std::array<int64_t, kAxes>& x_ref) {
  // The input registers hold 24-bit words; the load writes x_m to inputs 0..3, x_ref to 4..7.
  for (int j = 0; j < kAxes; ++j) {
    engine_.set_input(j, fx::sign_extend(fx::to_word(adc[j], fx::kVariableBits), fx::kVariableBits));
    engine_.set_input(kAxes + j, fx::sign_extend(fx::to_word(x_ref[j], fx::kVariableBits), fx::kVariableBits));
  }
  const MacRunResult run = engine_.run();
  ControllerSampleResult out;
  out.mac_clocks = run.clocks;
  out.mac_saturations = run.saturations;
  out.conflict = run.conflict;
  const int engine_seen = kEngineStart + run.clocks + 1;   // the edge that sees done_o
  if (compensation_) {
    compensate(run, out);
  } else {
    for (const MacOutputWrite& w : run.output_writes) {
      if (w.index >= kAxes) continue;
      out.dac_writes.push_back({kEngineStart + w.edge + 1, w.index, w.word});
    }
    out.compute_clocks = engine_seen;
  }
  unsigned written = 0;
  for (const ControllerDacEvent& e : out.dac_writes) {
    dac_[e.channel] = e.word;
    written |= 1u << e.channel;
    out.adc_to_dac_clocks = std::max(out.adc_to_dac_clocks, e.offset);
  }
  out.dac_missing = written != (1u << kAxes) - 1;
  return out;
}

// The edge-by-edge sequencing of hdl/amb_compensation.sv and the interpolator's handshake.
void ControllerModel::compensate(const MacRunResult& run, ControllerSampleResult& out) {
  if (!interpolation_)
    throw std::logic_error("ControllerModel: compensation on, but no interpolation model was given");
  const int latency = method_ == ControllerInterpolator::kQuadratic ? kQuadraticLatency : kBilinearLatency;
  // interp_quadratic accepts 8 clocks after its previous accept at the earliest; interp_bilinear
  // not 1, 3 or 5 clocks after an accept (their header comments give the schedules)
  constexpr int kQuadraticInterval = 8;
  const int engine_seen = kEngineStart + run.clocks + 1;
  // Words registered at an edge: edge -> (output index, word).
  std::multimap<int, std::pair<int, int64_t>> arrivals;
  for (const MacOutputWrite& w : run.output_writes)
    if (w.index < 2 * kAxes) arrivals.insert({kEngineStart + w.edge + 1, {w.index, w.word}});

  std::array<int64_t, kAxes> force{}, position{};
  unsigned have_force = 0, have_position = 0, issued = 0;
  // the request stage (hdl/amb_compensation.sv): the selected axis' words, taken by the interpolator
  bool stage_valid = false;
  int stage_axis = 0;
  int in_flight = 0;
  std::vector<int> accepts;                               // edges of this sample's accepts
  std::map<int, std::pair<int, InterpolatedCurrent>> results;   // registered at edge -> (axis, value)

  const int limit = engine_seen + 64 * kAxes * (latency + 2) + 1024;
  for (int edge = kEngineStart + 1; edge < limit; ++edge) {
    // ---- combinational, before the edge
    const unsigned ready_axes = have_force & have_position & ~issued & ((1u << kAxes) - 1);
    const bool sel_valid = ready_axes != 0;
    int axis = 0;
    while (sel_valid && !((ready_axes >> axis) & 1u)) ++axis;
    bool req_ready;
    if (method_ == ControllerInterpolator::kQuadratic) {
      req_ready = accepts.empty() || edge >= accepts.back() + kQuadraticInterval;
    } else {
      req_ready = true;
      for (const int ago : {1, 3, 5})
        req_ready = req_ready && std::find(accepts.begin(), accepts.end(), edge - ago) == accepts.end();
    }
    const bool accept = stage_valid && req_ready;
    const bool load = sel_valid && (!stage_valid || req_ready);
    const auto result = results.find(edge - 1);          // res_valid_o high before this edge
    const bool res_valid = result != results.end();
    const bool out_valid = arrivals.count(edge) > 0;      // engine strobe high before this edge
    const bool settled = !sel_valid && !stage_valid && !out_valid && in_flight == (res_valid ? 1 : 0);
    const bool finished = edge >= engine_seen;

    // ---- the edge
    if (res_valid) {
      const auto& [res_axis, value] = result->second;
      out.dac_writes.push_back({edge, res_axis, value.current});
      out.interp_saturations += value.saturated;
      out.interp_clamps += value.clamped;
      interp_saturations_ += value.saturated;
      interp_clamps_ += value.clamped;
    }
    if (finished && settled) {
      out.compute_clocks = edge;
      return;
    }
    if (accept) {   // an axis' two words do not change once both are in: the stage holds them
      accepts.push_back(edge);
      results[edge + latency] = {stage_axis, interpolation_(position[stage_axis], force[stage_axis])};
    }
    if (load) {
      issued |= 1u << axis;
      stage_axis = axis;
    }
    stage_valid = load || (stage_valid && !accept);
    in_flight += (accept ? 1 : 0) - (res_valid ? 1 : 0);
    const auto [first, last] = arrivals.equal_range(edge);
    for (auto it = first; it != last; ++it) {
      const auto& [index, word] = it->second;
      if (index < kAxes) {
        force[index] = word;
        have_force |= 1u << index;
      } else {
        position[index - kAxes] = word;
        have_position |= 1u << (index - kAxes);
      }
    }
  }
  throw std::logic_error("ControllerModel: the compensation never settled (model error)");
}

}  // namespace amb::golden
