"""The controller as ONE discrete state-space system: observer (13)-(15) and regulator (18) or
(19), inputs [x_m, x_ref], outputs i_c (or the force references and bearing positions with the
compensation), and its state scaling. Part of the controller design (gen/control.py)."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gen.statespace import BEARING_AXES, SENSOR_AXES, StateSpace
from gen.control_config import VariantSpec
from gen.design_model import DesignModel, prefilter_discrete
from gen.lq import Estimator, LqDesign


@dataclass
class Controller:
    name: str
    spec: VariantSpec
    model: DesignModel
    lq: LqDesign
    estimator: Estimator
    system: StateSpace            # inputs [x_m (4), x_ref (4)], outputs i_c (4) or [F_r (4), x_b (4)]
    state_scale: np.ndarray       # stored state = scale x (unscaled) state; powers of two
    state_base: np.ndarray        # SI value of one unit of each *stored* state
    output_base: np.ndarray
    compensation: dict | None = None   # linearised inverse: i_c = force_gain F_r - position_gain x_b
    prefilter_states: int = 0
    # how state_scale was chosen (gen.control_budget.fit_state_scaling): "test peaks" (states within
    # 1 pu in the step tests) or "coefficient fit" (also every coefficient within Q5.22)
    state_scaling: str = "none"


def regulator_substitution(model: DesignModel, regulator: str) -> tuple[np.ndarray, np.ndarray]:
    """(S, S_y) with xh' = S xh + S_y y: identity for (18); for (19) the rigid-body positions are
    C_rig^-1 (y - C_oth xh_oth), C_r = [C_rig, C_oth] the rotor's sensor rows split (19)."""
    n = model.n
    S = np.eye(n)
    Sy = np.zeros((n, 4))
    if regulator == "18":
        return S, Sy
    rig = model.index["rigid_position"]
    oth = np.setdiff1d(model.rotor, rig)
    C_rig = model.sensor_position[:, rig]
    C_oth = model.sensor_position[:, oth]
    C_rig_inv = np.linalg.inv(C_rig)
    S[rig, :] = 0.0
    S[np.ix_(rig, oth)] = -C_rig_inv @ C_oth
    Sy[rig, :] = C_rig_inv
    return S, Sy


def assemble_controller(name: str, spec: VariantSpec, model: DesignModel, lq: LqDesign, est: Estimator,
                        ts: float, actuator=None) -> Controller:
    """Stack prefilter (if any), integrators, predictor and disturbance estimate into one system."""
    n = model.n
    s = model.system
    A, B, C, Bw = s.A, s.B, s.C, model.disturbance_input
    # Prefilter in front: y = C_pf x_pf + D_pf x_m (else y = x_m).
    if spec.prefilter != "none":
        fa, fb, fc, fd = prefilter_discrete(spec, ts)
        Apf, Bpf, Cpf, Dpf = (np.kron(np.eye(4), m) for m in (fa, fb, fc, fd))
    else:
        Apf, Bpf, Cpf, Dpf = np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((4, 0)), np.eye(4)
    npf = Apf.shape[0]
    # y = Y_pf x_pf + Y_m x_m
    Y_pf, Y_m = Cpf, Dpf
    # current estimate xh = Mx xb + Ly y; (19) substitution; u = x_i + Ux xb + Uy y
    Mx = np.eye(n) - est.L_c @ C
    S, Sy = regulator_substitution(model, spec.regulator)
    Ux = -lq.K_s @ S @ Mx
    Uy = -lq.K_s @ (S @ est.L_c + Sy)
    # Controller states: [x_pf, x_i, xb, wb]
    nc = npf + 4 + n + 4
    i_pf, i_i, i_x, i_w = (np.arange(npf), npf + np.arange(4), npf + 4 + np.arange(n),
                           npf + 4 + n + np.arange(4))
    # u = Cu xc + Du_m x_m  (x_ref does not enter u directly)
    Cu = np.zeros((4, nc))
    Cu[:, i_pf] = Uy @ Y_pf
    Cu[:, i_i] = np.eye(4)
    Cu[:, i_x] = Ux
    Du_m = Uy @ Y_m
    # y as a function of the controller state and x_m
    Cy = np.zeros((4, nc))
    Cy[:, i_pf] = Y_pf
    Ac = np.zeros((nc, nc))
    Bc = np.zeros((nc, 8))   # [x_m, x_ref]
    # prefilter
    Ac[np.ix_(i_pf, i_pf)] = Apf
    Bc[i_pf, :4] = Bpf
    # integrators: x_i += Ts K_I (x_ref - y)
    Ac[np.ix_(i_i, i_i)] = np.eye(4)
    Ac[i_i, :] += -ts * lq.K_I @ Cy
    Bc[i_i, :4] += -ts * lq.K_I @ Y_m
    Bc[i_i, 4:] += ts * lq.K_I
    # predictor: xb+ = (A - L_p C) xb + B u + B_w wb + L_p y
    Ac[np.ix_(i_x, i_x)] += A - est.L_p @ C
    Ac[np.ix_(i_x, i_w)] += Bw
    Ac[i_x, :] += B @ Cu + est.L_p @ Cy
    Bc[i_x, :4] += B @ Du_m + est.L_p @ Y_m
    # disturbance: wb+ = wb - L_w C xb + L_w y
    Ac[np.ix_(i_w, i_w)] += np.eye(4)
    Ac[np.ix_(i_w, i_x)] += -est.L_w @ C
    Ac[i_w, :] += est.L_w @ Cy
    Bc[i_w, :4] += est.L_w @ Y_m

    force_input = spec.control_input == "force"
    states = ([f"x_pf.{k}" for k in range(npf)] + [f"x_i.{a}" for a in BEARING_AXES]
              + [f"xb.{st}" for st in s.states] + [f"wb.{a}" for a in BEARING_AXES])
    inputs = [f"x_m.{a}" for a in SENSOR_AXES] + [f"x_ref.{a}" for a in SENSOR_AXES]
    base_x = actuator.base_position_m
    compensation = None
    if force_input:
        # Estimated bearing positions from the current estimate: x_b = C_b xh.
        Cb = np.zeros((4, nc))
        Cb[:, i_pf] = model.bearing_position @ est.L_c @ Y_pf
        Cb[:, i_x] = model.bearing_position @ Mx
        Db = model.bearing_position @ est.L_c @ Y_m
        Cc = np.vstack([Cu, Cb])
        Dc = np.zeros((8, 8))
        Dc[:4, :4] = Du_m
        Dc[4:, :4] = Db
        outputs = [f"F_r.{a}" for a in BEARING_AXES] + [f"x_b.{a}" for a in BEARING_AXES]
        output_base = np.array([actuator.force_1pu_n] * 4 + [base_x] * 4)
        compensation = linearised_inverse(actuator)
    else:
        Cc = Cu
        Dc = np.zeros((4, 8))
        Dc[:, :4] = Du_m
        outputs = [f"i_c.{a}" for a in BEARING_AXES]
        output_base = np.full(4, actuator.base_current_a)
    state_base = np.concatenate([np.full(npf, base_x), np.full(4, model.input_base[0]),
                                 model.state_base, np.full(4, actuator.force_1pu_n)])
    system = StateSpace(Ac, Bc, Cc, Dc, states, inputs, outputs, ts)
    return Controller(name, spec, model, lq, est, system, np.ones(nc), state_base, output_base,
                      compensation, npf)


def linearised_inverse(actuator) -> dict:
    """The inverse nonlinearity i_c(F, x) linearised at the centre, in per-unit:
    i_c = force_gain F_r - position_gain x_b (F = k_i i_c + k_x x inverted, eq. (2))."""
    current_stiffness = actuator.current_stiffness     # k_i, eq. (2)
    position_stiffness = actuator.position_stiffness   # k_x, eq. (2)
    per_pu_current = current_stiffness * actuator.base_current_a
    return {"force_gain": actuator.force_1pu_n / per_pu_current,
            "position_gain": position_stiffness * actuator.base_position_m / per_pu_current}


def scale_states(ctrl: Controller, scale: np.ndarray) -> Controller:
    """Stored states x_s = diag(scale) x: A' = T A T^-1, B' = T B, C' = C T^-1."""
    s = ctrl.system
    t = np.asarray(scale, dtype=float)
    sys2 = StateSpace(t[:, None] * s.A / t[None, :], t[:, None] * s.B, s.C / t[None, :], s.D.copy(),
                      s.states, s.inputs, s.outputs, s.ts)
    return replace(ctrl, system=sys2, state_scale=ctrl.state_scale * t,
                   state_base=ctrl.state_base / t)
