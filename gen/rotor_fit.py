"""Calibration of the rotor's unknowns against its config's targets: totals and free-free frequencies.

The targets are the rotor config's own (``[fit]`` of rotor.toml: for the paper rotor its totals,
section III, and its calculated and measured free-free frequencies, Table II). The config marks
the few geometry values it cannot know with ``fit = true`` (a ``[parameters]`` entry with
``value``, ``lo``, ``hi``); :func:`calibrate` moves them, inside their bounds, to minimise the
relative errors of

    mass, Ip, Id (about the centre of mass), and the bending frequencies

that ``[fit]`` gives (the calculated frequencies by default, ``[fit] frequency_target =
"measured"`` for the measured ones). It is a bounded least-squares problem (scipy ``least_squares``, trust
region reflective, finite-difference Jacobian) in unknowns scaled to [0, 1]; it starts from the
config's values, so the same config gives the same bits. One model build is ~3 ms, a fit ~0.1-0.5 s.

>>> from gen.rotor import load_rotor
>>> [name for name, _ in target_values(load_rotor("config/rotor.toml").spec)][:4]
['mass_kg', 'ip_kgm2', 'id_kgm2', 'free_free_1_hz']
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from gen.config import ConfigError

# The totals a fit can aim at (rotor.toml [fit]); length and largest diameter are geometry, not fitted.
FITTED_TOTALS = ("mass_kg", "ip_kgm2", "id_kgm2")


@dataclass(frozen=True)
class FittedUnknown:
    name: str
    start: float
    value: float
    lo: float
    hi: float

    @property
    def at_bound(self) -> bool:
        span = self.hi - self.lo
        return min(self.value - self.lo, self.hi - self.value) < 1e-6 * span


@dataclass(frozen=True)
class TargetFit:
    name: str
    target: float
    ours: float

    @property
    def relative_error(self) -> float:
        return self.ours / self.target - 1.0


@dataclass(frozen=True)
class CalibrationResult:
    """What the fit moved, where it ended, and how well the targets are met."""

    frequency_target: str
    unknowns: tuple[FittedUnknown, ...]
    start: tuple[TargetFit, ...]      # targets at the config's start values
    targets: tuple[TargetFit, ...]    # targets at the fitted values
    evaluations: int
    seconds: float
    message: str

    @property
    def max_relative_error(self) -> float:
        return max((abs(t.relative_error) for t in self.targets), default=0.0)

    @property
    def rms_relative_error(self) -> float:
        return float(np.sqrt(np.mean([t.relative_error ** 2 for t in self.targets]))) if self.targets else 0.0

    def to_json(self) -> dict:
        return {
            "frequency_target": self.frequency_target,
            "unknowns": [{"name": u.name, "start": u.start, "value": u.value, "lo": u.lo, "hi": u.hi,
                          "at_bound": u.at_bound} for u in self.unknowns],
            "targets": [{"name": t.name, "target": t.target, "start": s.ours, "ours": t.ours,
                         "relative_error": t.relative_error} for t, s in zip(self.targets, self.start)],
            "rms_relative_error": self.rms_relative_error,
            "max_relative_error": self.max_relative_error,
            "evaluations": self.evaluations, "message": self.message,   # no time: artefacts are reproducible
        }


def target_values(spec) -> list[tuple[str, float]]:
    """(name, target) of every fit target of the rotor config ``spec`` ([fit]), in residual order."""
    t = spec.fit_targets
    freqs = t.get(f"frequencies_{spec.frequency_target}_hz", ())
    return ([(k, t[k]) for k in FITTED_TOTALS if k in t]
            + [(f"free_free_{k + 1}_hz", f) for k, f in enumerate(freqs)])


def model_figures(rotor, targets: list[tuple[str, float]]) -> list[float]:
    """Our values of ``targets`` (same order)."""
    freqs = rotor.free_free_hz(max(1, sum(n.startswith("free_free_") for n, _ in targets)))
    return [getattr(rotor, n) if n in FITTED_TOTALS else float(freqs[int(n.split("_")[2]) - 1]) for n, _ in targets]


def calibrate(spec, data: dict) -> tuple[dict[str, float], CalibrationResult]:
    """Fit the unknowns of ``spec`` (parsed from ``data``); return their values and a report."""
    from gen.rotor import RotorModel, parse_rotor_config

    t0 = time.perf_counter()
    targets = target_values(spec)
    goal = np.array([v for _, v in targets])
    unknowns = spec.unknowns
    lo = np.array([u.lo for u in unknowns])
    hi = np.array([u.hi for u in unknowns])
    evaluations = 0

    def overrides(u: np.ndarray) -> dict[str, float]:
        return {k.name: float(v) for k, v in zip(unknowns, lo + (hi - lo) * u)}

    def figures(u: np.ndarray | None) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        s = spec if u is None else parse_rotor_config(data, spec.path, overrides(u))
        return np.array(model_figures(RotorModel(s, validate_stations=False), targets))

    start = figures(None)
    if unknowns:
        u0 = np.array([(k.value - k.lo) / (k.hi - k.lo) for k in unknowns])
        try:
            sol = scipy.optimize.least_squares(lambda u: figures(u) / goal - 1.0, u0, bounds=(0.0, 1.0),
                                               method="trf", x_scale=1.0, diff_step=1e-6,
                                               xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
        except ConfigError as exc:
            raise ConfigError(exc.path, exc.field, f"the fit moved a parameter to an invalid value: "
                                                   f"{exc.problem} (narrow its lo/hi)") from None
        u = np.clip(sol.x, 0.0, 1.0)
        fitted = overrides(u)
        final = figures(u)
        message = sol.message
    else:
        fitted, final, message = {}, start, "no parameter is marked fit = true"
    result = CalibrationResult(
        spec.frequency_target,
        tuple(FittedUnknown(k.name, k.value, fitted[k.name], k.lo, k.hi) for k in unknowns),
        tuple(TargetFit(n, p, float(v)) for (n, p), v in zip(targets, start)),
        tuple(TargetFit(n, p, float(v)) for (n, p), v in zip(targets, final)),
        evaluations, time.perf_counter() - t0, message)
    return fitted, result
