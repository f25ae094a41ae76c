"""LQ position control of the AMB rotor (paper, section V): design, observer, regulators, analysis.

Everything is per-unit (20) and discrete at Ts (ZOH), on a *design model* that is a reduced version
of the plant (:func:`gen.statespace.overall_model` with fewer flexible modes). For each variant:

1. LQ state feedback ``K_s`` with integral action ``K_I`` minimising (12) in its discrete form:
   a discrete LQR on the design model augmented with integrators of the position error at the
   sensors; ``Q1``, ``Q2`` by Bryson's rules (1 / maximum value squared, config/controller.toml).
2. Steady-state Kalman gains of the design model augmented with a disturbance model ``A_w``
   (constant force at the four bearing axes, a random walk): predictor estimator ``L_p``,
   disturbance estimator ``L_w``; current estimator ``L_c = A^-1 L_p`` (16), where ``A`` is the
   augmented transition matrix, so that ``L_c`` is exactly the Kalman measurement-update gain (it
   is computed as that gain, and ``L_p = A L_c``: ``A`` is singular when the model has an input delay).
3. The observer (13)-(15) in discrete form::

       x_i[k+1] = x_i[k] + Ts K_I (x_ref[k] - x_m[k])                   integral states
       xb[k+1]  = (A - L_p C_s) xb[k] + B i_c[k] + B_w wb[k] + L_p x_m[k]   predictor
       wb[k+1]  = wb[k] - L_w C_s xb[k] + L_w x_m[k]                     disturbance estimate
       xh[k]    = (I - L_c C_s) xb[k] + L_c x_m[k]                       current estimate

   (``B_w``: the disturbance force at the bearings acts on the rotor directly, not through the
   current loops; as in the paper it corrects the estimate, it is not fed forward.)
4. Regulator (18) ``i_c = x_i - K_s xh`` or (19), where the rigid-body positions of ``xh`` are
   replaced by those computed from the measurements, ``C_rig^-1 (x_m - C_oth xh_oth)``.
5. The whole controller as ONE discrete state-space system, inputs ``[x_m (4), x_ref (4)]``,
   outputs ``i_c`` (4) -- or, with inverse nonlinearity compensation (section V-B), the force
   references ``F_r`` (4) and the estimated bearing positions (4) the interpolator needs. Its
   states are scaled by powers of two where a test scenario would take them beyond 1 pu, and it is
   checked against the Table IV formats (gen/fixedpoint) and the MAC budget.

The closed loop with the 12-flexible-mode plant (linear, ZOH, per-unit) gives the analysis figures:
stability, the damping ratio of every plant flexible mode (identified by the eigenvector's
participation), and margins (a simultaneous gain-scaling sweep at the plant input and the minimum
return difference there).

The rooms: gen/control_config.py (controller.toml), gen/design_model.py, gen/lq.py (LQ and
Kalman), gen/controller_system.py (observer + regulator as one system), gen/closed_loop.py
(analysis with the evaluation plant), gen/control_budget.py (scenarios, scaling, quantisation,
program budget). This module holds the whole flow (parts, design, analysis at a speed) and names
every public definition of the rooms, so ``gen.control.X`` reaches all of them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from gen.statespace import (BEARING_AXES, SENSOR_AXES,  # noqa: F401  (re-exported)
                            PlantConfig, StateSpace, load_plant_config, overall_model)
from gen.control_config import (  # noqa: F401  (re-exported)
    VARIANTS, REGULATORS, PREFILTERS, CONTROL_INPUTS, NoiseSpec, VariantSpec,
    ControlConfig, NOISE_KEYS, VARIANT_KEYS, load_controller_config, MAX_DESIGN_SPEED_RPM, bryson_weight)
from gen.design_model import (  # noqa: F401  (re-exported)
    DesignModel, disturbance_columns, prefilter_discrete, diagonal_balance, zoh_input_delay, design_model)
from gen.lq import (  # noqa: F401  (re-exported)
    LqDesign, lq_weights, lq_design, Estimator, kalman_design)
from gen.controller_system import (  # noqa: F401  (re-exported)
    Controller, regulator_substitution, assemble_controller, linearised_inverse, scale_states)
from gen.closed_loop import (  # noqa: F401  (re-exported)
    EvaluationPlant, evaluation_plant, input_map, closed_loop, spectral_radius, flexible_mode_damping,
    gain_margins, measurement_noise_gain, frequency_response, return_difference, margin_frequencies, simulate,
    simulate_steps)
from gen.control_budget import (  # noqa: F401  (re-exported)
    REFERENCE_STEP_PU, DISTURBANCE_STEP_PU, RIGID_DISTURBANCE_FRACTION, STATE_PEAK_TARGET_PU, BudgetError, disturbance_test_pu,
    scenario_inputs, SCENARIO_STEPS, fit_state_scaling, quantised_system, quantisation_report,
    coefficient_fitting_shifts, COEFFICIENT_LIMIT, Program, MAX_STATES,
    MAX_IO, compile_program, check_budget)


# ----------------------------------------------------------------------------------------------
# Whole flow: parts, design, analysis
# ----------------------------------------------------------------------------------------------
@dataclass
class Parts:
    """What every variant is designed from and analysed against (loaded once)."""

    cfg: PlantConfig
    rotor: object
    actuator: object
    plant: EvaluationPlant
    _modal: dict = field(default_factory=dict)
    input_delay_s: float = 0.0     # control input delay of the plant and the design models

    def modal(self, n_flexible_per_plane: int):
        if n_flexible_per_plane not in self._modal:
            self._modal[n_flexible_per_plane] = self.rotor.modal_reduction(n_flexible_per_plane=n_flexible_per_plane)
        return self._modal[n_flexible_per_plane]

    @property
    def design_speed_rpm(self) -> float:
        """The rotor speed the design models and the evaluation plant are built at (plant.toml's
        ``rotor.speed_rpm``, 0 by default, or the schedule speed of :meth:`at_speed`)."""
        return self.cfg.speed_rpm

    def at_speed(self, speed_rpm: float) -> "Parts":
        """The same parts at another rotor speed: the speed enters the design models and the
        evaluation plant only through the gyroscopic term of (8) (gen.statespace.overall_model
        reads ``cfg.speed_rpm``); the rotor, the actuator and the modal reductions (which do not
        depend on the speed) are shared, not recomputed."""
        if float(speed_rpm) == self.cfg.speed_rpm:
            return self
        cfg = replace(self.cfg, speed_rpm=float(speed_rpm))
        parts = Parts(cfg, self.rotor, self.actuator, None, self._modal, self.input_delay_s)  # type: ignore[arg-type]
        parts.plant = evaluation_plant(parts.modal(cfg.flexible_modes_per_plane), self.actuator,
                                       self.rotor.stations, cfg, self.input_delay_s)
        return parts


def load_parts(config_dir: Path) -> Parts:
    from gen.actuator import load_actuator
    from gen.rotor import load_rotor

    cfg = load_plant_config(Path(config_dir) / "plant.toml")
    rotor = load_rotor(Path(config_dir) / "rotor.toml")
    act = load_actuator(Path(config_dir) / "actuator.toml")
    cc = load_controller_config(Path(config_dir) / "controller.toml")
    parts = Parts(cfg, rotor, act, None, input_delay_s=input_delay_s(act, cc))  # type: ignore[arg-type]
    parts.plant = evaluation_plant(parts.modal(cfg.flexible_modes_per_plane), act, rotor.stations, cfg,
                                   parts.input_delay_s)
    return parts


def input_delay_s(actuator, cc: ControlConfig) -> float:
    """From the ADC sample to the current loops' input: the DAC word's wait for the plant
    (controller.toml ``input_delay.dac_to_plant_s``) and the PWM modulation delay, a pure delay
    ahead of the loop (3) (actuator.toml ``current_loop.modulation_delay_s``)."""
    return cc.dac_to_plant_s + actuator.params.modulation_delay_s


def notches_from_rotor(spec: VariantSpec, parts: Parts) -> VariantSpec:
    """The variant with its notches given by bending-mode index (``prefilter_notch_modes``) placed
    at the rotor model's free-free frequencies of those modes (the frequencies the plant's modal
    model has at standstill) times ``prefilter_notch_scale``; a variant with notches in Hz, or already placed, is returned as is."""
    if not spec.prefilter_notch_modes or spec.prefilter_notch_hz:
        return spec
    freqs = parts.rotor.free_free_hz(max(spec.prefilter_notch_modes))
    return replace(spec, prefilter_notch_hz=tuple(spec.prefilter_notch_scale * float(freqs[k - 1])
                                                  for k in spec.prefilter_notch_modes))


def design_controller(name: str, spec: VariantSpec, parts: Parts, scale: bool = True,
                      path: str = "controller.toml") -> Controller:
    """Design model, LQ + integral action, Kalman gains, observer + regulator, state scaling
    (a BudgetError names ``path``, the controller.toml the spec came from)."""
    spec = notches_from_rotor(spec, parts)
    modal = parts.modal(spec.flexible_modes_per_plane)
    model = design_model(modal, parts.actuator, parts.rotor.stations, parts.cfg, spec, parts.input_delay_s)
    lq = lq_design(model, spec, parts.cfg.ts_s)
    est = kalman_design(model, spec.noise)
    ctrl = assemble_controller(name, spec, model, lq, est, parts.cfg.ts_s, parts.actuator)
    return fit_state_scaling(ctrl, parts.plant.system, path) if scale else ctrl


REAL_POLE_TOL = 1e-6   # |z| or |Im z| below this: a delay, or a real pole (3 mHz at Ts = 50 us)


def poles_hz_damping(A: np.ndarray, ts: float) -> list[list[float]]:
    """Eigenvalues of a discrete system as [frequency (Hz), damping ratio] of s = ln(z) / Ts
    (upper half plane and real axis), sorted by frequency.

    The list has the same length under every BLAS kernel: a pole within REAL_POLE_TOL of z = 0 (a
    stored input: a defective zero eigenvalue comes out anywhere within ~eps^(1/k) of it) is left
    out, and a pair within REAL_POLE_TOL of the real axis counts as two real poles (a double real
    eigenvalue comes out as two reals or as a pair with a tiny imaginary part, as rounding falls)."""
    out = []
    for z in np.linalg.eigvals(A):
        if abs(z) < REAL_POLE_TOL or z.imag < -REAL_POLE_TOL * max(1.0, abs(z)):
            continue
        s = np.log(complex(z)) / ts
        mag = abs(s)
        out.append([mag / (2 * math.pi), -s.real / mag if mag > 0 else 1.0])
    return sorted(out)


def loop_summary(ctrl_sys: StateSpace, out_map: np.ndarray, parts: Parts) -> dict:
    cl = closed_loop(parts.plant.system, ctrl_sys, out_map)
    rho = spectral_radius(cl.A)
    damp = flexible_mode_damping(cl, parts.plant)
    return {"closed_loop_stable": bool(rho < 1.0), "spectral_radius": rho,
            "min_flexible_mode_damping": min(d["damping_ratio"] for d in damp) if damp else None,
            "flexible_mode_damping": damp}


def loop_margins(plant, ctrl: Controller, G) -> dict:
    """Margins of a stable loop at the plant input: the simultaneous gain-scaling range and the
    minimum return difference over the frequencies that matter (the plant's modes)."""
    gm = gain_margins(plant.system, ctrl.system, G)
    margins = {"gain_lower": gm["lower"], "gain_upper": gm["upper"],
               "gain_lower_db": gm["lower_db"], "gain_upper_db": gm["upper_db"]}
    margins.update(return_difference(plant.system, ctrl.system, G,
                                     margin_frequencies(plant.system.ts, plant.mode_frequency_hz)))
    return margins


def analyse_controller(ctrl: Controller, parts: Parts) -> dict:
    """Closed loop with the 12-flexible-mode plant: stability, flexible-mode damping, margins,
    quantised coefficients, the paper's step tests."""
    plant = parts.plant
    G = input_map(ctrl)
    cl = closed_loop(plant.system, ctrl.system, G)
    out = loop_summary(ctrl.system, G, parts)
    out["closed_loop_poles_hz_damping"] = poles_hz_damping(cl.A, cl.ts)
    out["margins"] = loop_margins(plant, ctrl, G) if out["closed_loop_stable"] else {}
    if out["closed_loop_stable"]:
        out["measurement_noise_gain"] = measurement_noise_gain(plant.system, ctrl.system, G)
    # Quantised coefficients (Table IV) in the same loop.
    q = quantised_system(ctrl.system, ctrl.name)
    clq = closed_loop(plant.system, q, G)
    rho_q = spectral_radius(clq.A)
    out["quantised"] = {"closed_loop_stable": bool(rho_q < 1.0), "spectral_radius": rho_q,
                        "nonzero_coefficients": q.nonzero_coefficients(),
                        "max_abs_coefficient": float(max(np.max(np.abs(m)) for m in (q.A, q.B, q.C, q.D))),
                        "state_scaling": ctrl.state_scaling,
                        **quantisation_report(ctrl.system, q, out["spectral_radius"], rho_q)}
    # The paper's tests (section VII), linear.
    U, names = scenario_inputs(ctrl.spec, plant.system.B.shape[1] - 4)
    ys, peak = simulate_steps(cl, U, SCENARIO_STEPS)
    peak_c = peak[plant.system.A.shape[0]:]
    dc = cl.C @ np.linalg.solve(np.eye(cl.A.shape[0]) - cl.A, cl.B) + cl.D if out["closed_loop_stable"] else None
    ref = ys[:, 0, 0]
    dist = ys[:, 0, 4]
    d_size = disturbance_test_pu(ctrl.spec)
    out["scenarios"] = {
        "steps": SCENARIO_STEPS,
        "reference_step": {"at": "sensor_a.x", "size_pu": REFERENCE_STEP_PU,
                           "peak_pu": float(np.max(ref)), "final_pu": float(ref[-1]),
                           "steady_state_error_pu": (float(REFERENCE_STEP_PU * (1.0 - dc[0, 0]))
                                                     if dc is not None else None),
                           "peak_current_pu": float(np.max(np.abs(ys[:, 4:, 0])))},
        "disturbance_step": {"at": "bearing_a.x", "size_pu": d_size,
                             "peak_pu": float(np.max(np.abs(dist))), "final_pu": float(dist[-1]),
                             "peak_per_pu_force": float(np.max(np.abs(dist)) / d_size),
                             "steady_state_pu": float(d_size * dc[0, 4]) if dc is not None else None,
                             "peak_current_pu": float(np.max(np.abs(ys[:, 4:, 4])))},
        "controller_state_peak_pu": float(np.max(peak_c)),
    }
    if ctrl.spec.prefilter != "none":
        bare = design_controller(ctrl.name, replace(ctrl.spec, prefilter="none"), parts, scale=False)
        out["spillover"] = {"with_prefilter": _brief(out),
                            "without_prefilter": _brief(loop_summary(bare.system, input_map(bare), parts))}
    return out


NOTCH_WHIRL_BAND = 0.15   # a notch follows the whirl frequency within +-15 % of where it was placed


def whirl_frequencies_hz(parts: Parts) -> np.ndarray:
    """Natural frequencies (Hz, |s| / 2 pi, sorted) of the plant's rotor at ``parts``' speed, with
    the bearings' position stiffness: each bending mode is a pair, split by the gyroscopic coupling
    into a backward (lower) and a forward (higher) whirl as the rotor turns."""
    modal = parts.modal(parts.cfg.flexible_modes_per_plane)
    om = overall_model(modal, parts.actuator, parts.rotor.stations, parts.cfg)
    na, nm = om.n_actuator_states, om.n_modes
    w = np.linalg.eigvals(om.continuous.A[na:na + 2 * nm, na:na + 2 * nm])
    return np.sort(np.abs(w[w.imag > 0]) / (2 * math.pi))


def spec_at_speed(spec: VariantSpec, parts: Parts, follow_whirl: bool) -> VariantSpec:
    """The variant as designed at ``parts``' speed: with ``follow_whirl`` each notch of its
    prefilter moves to the forward whirl (the highest natural frequency within +-NOTCH_WHIRL_BAND)
    of the bending mode it was placed on; otherwise, or without a notch, unchanged.

    At 6000 rpm the 5th bending mode (1704 Hz at standstill, the flexible variants' notch) whirls
    at 1681 / 1727 Hz; with the notch left at 1704 Hz flexible_balanced keeps only +0.35 dB of
    upper gain margin and a damping of 2e-5 there, with it at 1727 Hz +6.5 dB and 6e-4."""
    spec = notches_from_rotor(spec, parts)
    if not follow_whirl or spec.prefilter != "notch_lowpass" or parts.design_speed_rpm == 0.0:
        return spec
    freqs = whirl_frequencies_hz(parts)
    moved = []
    for f0 in spec.prefilter_notch_hz:
        near = freqs[np.abs(freqs - f0) <= NOTCH_WHIRL_BAND * f0]
        moved.append(float(np.max(near)) if near.size else f0)
    return replace(spec, prefilter_notch_hz=tuple(moved))


def analyse_at_speed(ctrl: Controller, parts: Parts) -> dict:
    """The analysis of a scheduled design against the 12-flexible-mode plant at its own speed
    (``parts.design_speed_rpm``): stability, the damping of every plant flexible mode, the
    gain-scaling and disk margins at the plant input, the quantised loop's stability, and the
    largest controller state in the paper's step tests (the states must stay within the +-2 pu of
    Q1.22). The paper's step figures, the sensor-noise gain and the spillover study are the
    standstill design's (:func:`analyse_controller`)."""
    plant = parts.plant
    G = input_map(ctrl)
    out = loop_summary(ctrl.system, G, parts)
    out["design_speed_rpm"] = parts.design_speed_rpm
    out["margins"] = loop_margins(plant, ctrl, G) if out["closed_loop_stable"] else {}
    q = quantised_system(ctrl.system, ctrl.name)
    rho_q = spectral_radius(closed_loop(plant.system, q, G).A)
    out["quantised"] = {"closed_loop_stable": bool(rho_q < 1.0), "spectral_radius": rho_q,
                        "nonzero_coefficients": q.nonzero_coefficients(),
                        "max_abs_coefficient": float(max(np.max(np.abs(m)) for m in (q.A, q.B, q.C, q.D))),
                        "state_scaling": ctrl.state_scaling,
                        **quantisation_report(ctrl.system, q, out["spectral_radius"], rho_q)}
    if out["closed_loop_stable"]:
        U, _ = scenario_inputs(ctrl.spec, plant.system.B.shape[1] - 4)
        _, peak = simulate_steps(closed_loop(plant.system, ctrl.system, G), U, SCENARIO_STEPS)
        out["scenarios"] = {"steps": SCENARIO_STEPS,
                            "controller_state_peak_pu": float(np.max(peak[plant.system.A.shape[0]:]))}
    return out


def _brief(s: dict) -> dict:
    worst = min(s["flexible_mode_damping"], key=lambda d: d["damping_ratio"]) if s["flexible_mode_damping"] else None
    return {"closed_loop_stable": s["closed_loop_stable"], "spectral_radius": s["spectral_radius"],
            "min_flexible_mode_damping": s["min_flexible_mode_damping"],
            "least_damped_mode": None if worst is None else
            {k: worst[k] for k in ("plane", "mode", "closed_loop_hz", "damping_ratio")}}
