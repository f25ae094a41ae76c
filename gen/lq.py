"""LQ state feedback with integral action (12) and the steady-state Kalman estimators of the design
model with its disturbance model (13)-(16). Part of the controller design (gen/control.py)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from gen.control_config import NoiseSpec, VariantSpec, bryson_weight
from gen.design_model import DesignModel


@dataclass
class LqDesign:
    K_s: np.ndarray       # state feedback (4 x n)
    K_I: np.ndarray       # integral feedback (4 x 4), per second: x_i' = K_I (x_ref - x_m)
    P: np.ndarray         # DARE solution of the augmented problem
    A_aug: np.ndarray
    B_aug: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def lq_weights(model: DesignModel, spec: VariantSpec, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Q1 (integrators first, then the model states) and Q2 by Bryson's rules."""
    n = model.n
    q = np.zeros((n, n))
    q += model.sensor_position.T @ model.sensor_position * bryson_weight(spec.max_displacement_pu)
    for i in model.index["rigid_velocity"]:
        q[i, i] += bryson_weight(spec.max_rigid_velocity_pu)
    if spec.max_flexible_mode_pu > 0:
        for i in np.concatenate([model.index["flexible_position"], model.index["flexible_velocity"]]):
            q[i, i] += bryson_weight(spec.max_flexible_mode_pu)
    q_int = np.eye(4) * bryson_weight(spec.max_displacement_pu * spec.integral_time_s)
    Q1 = scipy.linalg.block_diag(q_int, q)
    Q2 = np.eye(4) * bryson_weight(spec.max_control_pu)
    return Q1, Q2


def lq_design(model: DesignModel, spec: VariantSpec, ts: float) -> LqDesign:
    """Discrete LQR (12) on the model augmented with error integrators z[k+1] = z[k] + Ts (y - r).

    u = -K_z z - K_s x; with the integral state x_i = -K_z z this is i_c = x_i - K_s x and
    x_i[k+1] = x_i[k] + Ts K_z (r - y), i.e. K_I = K_z.
    """
    s = model.system
    n = model.n
    A = np.block([[np.eye(4), ts * s.C], [np.zeros((n, 4)), s.A]])
    B = np.vstack([np.zeros((4, 4)), s.B])
    Q, R = lq_weights(model, spec, ts)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return LqDesign(K[:, 4:], K[:, :4], P, A, B, Q, R)


@dataclass
class Estimator:
    L_p: np.ndarray       # predictor gain of the states (n x 4)
    L_w: np.ndarray       # predictor gain of the disturbance (4 x 4)
    L_c: np.ndarray       # current-estimator gain of the states, (16) (n x 4)
    L_cw: np.ndarray      # current-estimator gain of the disturbance (4 x 4)
    P: np.ndarray         # a-priori error covariance (DARE solution) of [x; w]
    A_aug: np.ndarray     # [[A, B_w], [0, I]] (A_w = I: constant force)
    C_aug: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def kalman_design(model: DesignModel, noise: NoiseSpec) -> Estimator:
    """Steady-state Kalman predictor of [x; w] with w[k+1] = w[k] (A_w = I: constant bearing forces).

    Process noise: the control inputs' rms inaccuracy (through the undelayed B), a random walk of the bearing
    forces and (optionally) the per-sample uncertainty of the flexible modal velocities (the modal
    model is not exact: Table II); measurement noise: the rms accuracy of the position measurements.
    """
    s = model.system
    n = model.n
    A = np.block([[s.A, model.disturbance_input], [np.zeros((4, n)), np.eye(4)]])
    C = np.hstack([s.C, np.zeros((4, 4))])
    Gu = np.vstack([s.B if model.control_noise_input is None else model.control_noise_input, np.zeros((4, 4))])
    Gw = np.vstack([np.zeros((n, 4)), np.eye(4)])
    Q = noise.control_input_rms_pu ** 2 * Gu @ Gu.T + noise.disturbance_rms_pu ** 2 * Gw @ Gw.T
    flex_v = model.index["flexible_velocity"]
    Q[flex_v, flex_v] += noise.flexible_mode_rms_pu ** 2
    R = noise.measurement_rms_pu ** 2 * np.eye(4)
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)
    Lc = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)           # measurement-update gain [L_c; L_cw]
    L = A @ Lc                                               # predictor gain [L_p; L_w]
    # (16) L_c = A^-1 L_p, written the other way round: with an input delay A is singular (its
    # stored past inputs are a shift register), yet the measurement-update gain is well defined.
    return Estimator(L[:n], L[n:], Lc[:n], Lc[n:], P, A, C, Q, R)
