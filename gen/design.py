"""``python -m gen design --config-dir DIR [--write]``: the controllers for *this* rotor.

For each controller variant of DIR/controller.toml this searches the LQ weights (the Bryson
maxima: displacement, rigid-body velocity, flexible modes, integral time) and the prefilter (the
notch width, the low-pass cut-off) until the variant meets the specs of ``[design]``
(:class:`gen.control_config.DesignSpecs`):

* ``spectral_radius_max``: the closed loop, with the controller's coefficients rounded to Q5.22
  and the real ADC-to-DAC delay (``input_delay``), has a spectral radius at most this, at every
  design speed of ``[schedule]`` (each variant at the speeds it is not left out at), with the plant
  the bench runs (the reduced plant.json) and with the full plant (plant_full.json: spillover);
* ``sensitivity_zone``: the input sensitivity peak (the largest |S_jj| of the four axes, the
  reduced plant at standstill) lies in ISO 14839-3 zone A, or A or B;
* ``peak_current_pu``: the coil current stays within this in the paper's step tests (the 0.6 pu
  reference step, the step force of :func:`gen.control.disturbance_test_pu`), predicted linearly;
* ``attenuating_damping_ratio``: flexible_attenuating's least flexible-mode damping is at least
  this times flexible_balanced's.

The search starts at the configured values (a variant that meets every spec with them is kept as
it is), then tries random candidates (log-uniform factors on each searched value, drawn from
``seed``: same config, same design) and then a pattern search from the best of them, up to
``evaluations`` candidates in all; each is screened at standstill before the other speeds. It
stops at the first candidate that meets every spec. It prints a table per variant while it searches; with ``--write`` it
writes the chosen values into DIR/controller.toml (only the values that changed). A spec no
candidate meets is one line naming the spec, the best value reached and what to relax (exit 2).
"""
from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gen.cli_args import PathArg, Text, write_output
from gen.config import CONFIG_DIR, ConfigError

# Searched values and the range of the factor applied to the configured value (log-uniform).
WEIGHT_FACTORS = {"max_displacement_pu": (0.4, 2.5), "max_rigid_velocity_pu": (0.25, 4.0),
                  "integral_time_s": (0.5, 2.0), "max_flexible_mode_pu": (0.25, 4.0)}
PREFILTER_FACTORS = {"prefilter_notch_damping": (0.5, 2.5), "prefilter_cutoff_hz": (0.5, 1.8),
                     "prefilter_notch_scale": (0.88, 1.03)}
LIMITS = {"max_displacement_pu": (1e-3, 1.0), "max_rigid_velocity_pu": (1e-3, 1000.0),
          "integral_time_s": (1e-4, 10.0), "max_flexible_mode_pu": (1e-3, 100.0),
          "prefilter_notch_damping": (0.02, 0.9), "prefilter_cutoff_hz": (10.0, 5000.0),
          "prefilter_notch_scale": (0.5, 2.0)}
# First step factors of the pattern search (1.5 for the others): a notch moves by a few per cent.
PATTERN_STEPS = {"prefilter_notch_scale": 1.03}
MAX_PATTERN_STEP = 4.0
LOWER_BOUND_SPECS = ("attenuating_damping_ratio",)   # met at or above the limit (the others at or below)
ZONE_PEAK = {"A": "A_B", "B": "B_C"}     # the zone's upper limit in gen.sensitivity.ZONE_LIMITS


def searched_keys(spec) -> list[str]:
    """The values searched for a variant: its weights (the flexible-mode weight only when it has
    flexible modes in the observer) and its prefilter's notch width and low-pass cut-off."""
    keys = ["max_displacement_pu", "max_rigid_velocity_pu", "integral_time_s"]
    if spec.flexible_modes_per_plane > 0 and spec.max_flexible_mode_pu > 0:
        keys.append("max_flexible_mode_pu")
    if spec.prefilter == "notch_lowpass":
        keys.append("prefilter_notch_damping")
        if spec.prefilter_notch_modes:
            keys.append("prefilter_notch_scale")
    rest = spec.prefilter_order - (2 * max(len(spec.prefilter_notch_hz), len(spec.prefilter_notch_modes))
                                   if spec.prefilter == "notch_lowpass" else 0)
    if spec.prefilter != "none" and rest > 0:
        keys.append("prefilter_cutoff_hz")
    return keys


@dataclass
class Evaluation:
    """One candidate's figures; ``violations`` maps a spec to (value reached, limit)."""

    spec: object
    rho: float | None = None            # worst spectral radius (quantised; reduced and full; every speed)
    rho_where: str = ""
    sensitivity_peak: float | None = None
    sensitivity_zone: str = ""
    peak_current_pu: float | None = None
    peak_per_pu_force: float | None = None
    min_flexible_damping: float | None = None
    error: str = ""                     # a design that failed outright (budget, numerics)
    violations: dict | None = None

    @property
    def feasible(self) -> bool:
        return not self.error and not self.violations

    def badness(self, specs) -> float:
        """How far from the specs (0 when feasible): the sum of the violations, each relative."""
        if self.error:
            return math.inf
        total = 0.0
        for name, (value, limit) in (self.violations or {}).items():
            total += 1e-6               # every violated spec counts, however near its limit
            if name == "spectral_radius_max":
                # 1e-3 of radius counts as 1, and an unstable loop is worse than any stable one
                total += 1000.0 * max(0.0, value - limit) + (1.0 if value >= 1.0 else 0.0)
            elif name in LOWER_BOUND_SPECS:
                total += max(0.0, 1.0 - value / limit) if limit > 0 else 1.0
            else:
                total += max(0.0, value / limit - 1.0) if limit > 0 else 1.0
        return total


class Designer:
    """The search of one config folder: the parts, the specs, the full plant at every speed."""

    def __init__(self, config_dir: Path, out=sys.stdout):
        from gen import control as ctl
        from gen.control_config import load_controller_config

        self.ctl = ctl
        self.config_dir = Path(config_dir)
        self.cc = load_controller_config(self.config_dir / "controller.toml")
        self.specs = self.cc.design
        self.parts = ctl.load_parts(self.config_dir)
        self.out = out
        self._full: dict[float, object] = {}

    # -- the plants ---------------------------------------------------------------------------
    def full_plant(self, speed_rpm: float):
        """The spillover plant (every bending mode below plant.toml's full_model_max_hz) at a speed."""
        if speed_rpm not in self._full:
            from gen.statespace_cli import full_flexible_modes
            n = full_flexible_modes(self.parts.rotor, self.parts.cfg)
            at = self.parts.at_speed(speed_rpm)
            self._full[speed_rpm] = self.ctl.evaluation_plant(self.parts.modal(n), self.parts.actuator,
                                                             self.parts.rotor.stations, at.cfg,
                                                             self.parts.input_delay_s).system
        return self._full[speed_rpm]

    def speeds(self, name: str) -> list[float]:
        return [s for s in self.cc.schedule_speeds_rpm if self.cc.scheduled(name, s)]

    # -- one candidate ------------------------------------------------------------------------
    def evaluate(self, name: str, spec, balanced_damping: float | None) -> Evaluation:
        from gen import sensitivity as sens
        from gen.config import ConfigError as CE

        ctl = self.ctl
        ev = Evaluation(spec)
        violations: dict = {}
        worst = (-1.0, "")
        for speed in self.speeds(name):
            parts = self.parts.at_speed(speed)
            s = ctl.spec_at_speed(spec, parts, name in self.cc.schedule_notch_follows_whirl)
            try:
                ctrl = ctl.design_controller(name, s, parts)
                q = ctl.quantised_system(ctrl.system, name, self.cc.path)
                program = ctl.compile_program(ctrl, q, self.cc.lanes, self.cc.program_depth, self.cc.path)
                ctl.check_budget(ctrl, program, self.cc.program_depth, parts.cfg.clocks_per_sample, self.cc.path)
            except (CE, ValueError, ArithmeticError) as exc:
                ev.error = f"at {speed:g} rpm: {' '.join(str(getattr(exc, 'problem', exc)).split())}"
                return ev
            G = ctl.input_map(ctrl)
            for plant_name, plant in (("reduced", parts.plant.system), ("full", self.full_plant(speed))):
                rho = ctl.spectral_radius(ctl.closed_loop(plant, q, G).A)
                if rho > worst[0]:
                    worst = (rho, f"{plant_name} plant, {speed:g} rpm")
            if speed == 0.0:
                cl = ctl.closed_loop(parts.plant.system, ctrl.system, G)
                U, _ = ctl.scenario_inputs(ctrl.spec, parts.plant.system.B.shape[1] - 4)
                ys, _ = ctl.simulate_steps(cl, U, ctl.SCENARIO_STEPS)
                ev.peak_current_pu = float(np.max(np.abs(ys[:, 4:, :])))
                d = ctl.disturbance_test_pu(ctrl.spec)
                ev.peak_per_pu_force = float(np.max(np.abs(ys[:, 0, 4]))) / d
                damp = ctl.flexible_mode_damping(cl, parts.plant)
                ev.min_flexible_damping = min(x["damping_ratio"] for x in damp) if damp else None
                if worst[0] < 1.0:
                    ps = parts.plant.system
                    loop = sens.Loop(name, 0.0, 0.0, "reduced",
                                     ctl.StateSpace(ps.A, ps.B[:, :4], ps.C, ps.D[:, :4], ps.states, ps.inputs[:4],
                                                    ps.outputs, ps.ts),
                                     ctl.StateSpace(q.A, q.B[:, :4], G @ q.C, G @ q.D[:, :4], q.states,
                                                    q.inputs[:4], q.outputs[:4], q.ts),
                                     {}, ps.ts, np.asarray(parts.plant.mode_frequency_hz))
                    peaks = sens.predicted_peaks(loop)
                    top = max(peaks.values(), key=lambda p: p["peak_db"])
                    ev.sensitivity_peak = 10 ** (top["peak_db"] / 20.0)
                    ev.sensitivity_zone = top["zone"]
                # screen at standstill: an unstable or out-of-spec candidate is not taken further
                self._judge(ev, worst, violations, balanced_damping)
                if violations:
                    break
        ev.rho, ev.rho_where = worst
        self._judge(ev, worst, violations, balanced_damping)
        ev.violations = violations
        return ev

    def _judge(self, ev: Evaluation, worst, violations: dict, balanced_damping: float | None) -> None:
        from gen.sensitivity import ZONE_LIMITS

        specs = self.specs
        if worst[0] > specs.spectral_radius_max:
            violations["spectral_radius_max"] = (worst[0], specs.spectral_radius_max)
        limit = ZONE_LIMITS[ZONE_PEAK[specs.sensitivity_zone]]
        if ev.sensitivity_peak is None and worst[0] < 1.0 and ev.peak_current_pu is not None:
            violations["sensitivity_zone"] = (math.inf, limit)
        elif ev.sensitivity_peak is not None and ev.sensitivity_peak >= limit:
            violations["sensitivity_zone"] = (ev.sensitivity_peak, limit)
        if ev.peak_current_pu is not None and ev.peak_current_pu > specs.peak_current_pu:
            violations["peak_current_pu"] = (ev.peak_current_pu, specs.peak_current_pu)
        if (balanced_damping is not None and ev.min_flexible_damping is not None
                and ev.min_flexible_damping < specs.attenuating_damping_ratio * balanced_damping):
            violations["attenuating_damping_ratio"] = (ev.min_flexible_damping / balanced_damping
                                                       if balanced_damping > 0 else 0.0,
                                                       specs.attenuating_damping_ratio)

    # -- the search ---------------------------------------------------------------------------
    def random_candidate(self, spec, keys, rng):
        change = {}
        for k in keys:
            lo, hi = {**WEIGHT_FACTORS, **PREFILTER_FACTORS}[k]
            change[k] = _clipped(k, getattr(spec, k) * math.exp(rng.uniform(math.log(lo), math.log(hi))))
        return replace(spec, **change)

    def design_variant(self, name: str, balanced_damping: float | None) -> Evaluation:
        """The configured values first; then random candidates around them (half the budget);
        then a pattern search from the best so far: each searched value in turn up and down by its
        step factor, a step kept when it brings the candidate closer to the specs (the step then
        doubles, in log scale, up to 4x), a value whose steps both fail has its step halved."""
        spec = self.cc.variants[name]
        keys = searched_keys(spec)
        specs = self.specs
        print(f"{name}: searching {', '.join(keys)} ({specs.evaluations} candidates; speeds "
              f"{', '.join(f'{s:g}' for s in self.speeds(name))} rpm)", file=self.out, flush=True)
        print("   #  " + "  ".join(f"{_short(k):>8}" for k in keys)
              + "   radius (where)                  |S| zone  i peak  x/F     verdict", file=self.out)
        rng = np.random.default_rng([self.specs.seed, list(self.cc.variants).index(name)])
        tried: list[Evaluation] = []

        def run(cand) -> Evaluation:
            ev = self.evaluate(name, cand, balanced_damping)
            print(f"  {len(tried):>2}  " + "  ".join(f"{getattr(cand, k):>8.4g}" for k in keys) + "   " + _row(ev),
                  file=self.out, flush=True)
            tried.append(ev)
            return ev

        def better(a: Evaluation, b: Evaluation | None) -> bool:
            if b is None or (a.feasible and not b.feasible):
                return True
            if b.feasible and not a.feasible:
                return False
            if a.feasible and b.feasible:
                return a.peak_per_pu_force < b.peak_per_pu_force
            return a.badness(specs) < b.badness(specs)

        best = run(spec)
        if not best.feasible:
            for _ in range(specs.evaluations // 2 - 1):
                ev = run(self.random_candidate(spec, keys, rng))
                if better(ev, best):
                    best = ev
                if best.feasible:
                    break
            # pattern search, one value at a time: a step that helps is kept and doubled (in log
            # scale) for the next try of that value, a value whose steps both fail has its step halved
            steps = {k: PATTERN_STEPS.get(k, 1.5) for k in keys}
            while len(tried) < specs.evaluations and max(steps.values()) > 1.01 and not best.feasible:
                for k in keys:
                    if len(tried) >= specs.evaluations or best.feasible or steps[k] <= 1.01:
                        continue
                    for f in (steps[k], 1.0 / steps[k]):
                        value = _clipped(k, getattr(best.spec, k) * f)
                        if value == getattr(best.spec, k) or len(tried) >= specs.evaluations:
                            continue
                        ev = run(replace(best.spec, **{k: value}))
                        if better(ev, best):
                            best = ev
                            steps[k] = min(steps[k] ** 2, MAX_PATTERN_STEP)
                            break
                    else:
                        steps[k] = math.sqrt(steps[k])
        if not best.feasible:
            raise ConfigError(self.cc.path, f"design.{_failed_spec(best)}", _failure(name, best, specs))
        print(f"  chosen #{tried.index(best)}: {', '.join(f'{k} = {getattr(best.spec, k):.4g}' for k in keys)}",
              file=self.out)
        return best

    def design(self, only: str | None = None) -> dict:
        from gen.control_config import VARIANTS
        chosen = {}
        names = list(self.cc.variants)
        if only is not None:
            if only not in VARIANTS:
                raise ConfigError(self.cc.path, "--variant", f"unknown variant {only!r} (known: {', '.join(VARIANTS)})")
            if only not in names:
                raise ConfigError(self.cc.path, only, "variant not configured (add its table)")
        balanced = None
        for name in names:
            if only is not None and name != only and not (only == "flexible_attenuating"
                                                           and name == "flexible_balanced"):
                continue
            ev = self.design_variant(name, balanced if name == "flexible_attenuating" else None)
            chosen[name] = ev
            if name == "flexible_balanced":
                balanced = ev.min_flexible_damping
        return chosen


def _clipped(key: str, value: float) -> float:
    """A searched value inside its limits, to 4 significant digits (what --write writes is what
    was evaluated)."""
    a, b = LIMITS[key]
    return float(f"{min(b, max(a, value)):.4g}")


def _short(key: str) -> str:
    return {"max_displacement_pu": "x_max", "max_rigid_velocity_pu": "v_rigid", "integral_time_s": "T_i",
            "max_flexible_mode_pu": "q_flex", "prefilter_notch_damping": "notch_z",
            "prefilter_cutoff_hz": "f_lp", "prefilter_notch_scale": "notch_f"}[key]


def _fmt(x, spec):
    return "-" if x is None else format(x, spec)


def _row(ev: Evaluation) -> str:
    if ev.error:
        return f"design failed {ev.error}"[:90]
    verdict = "meets every spec" if ev.feasible else "fails " + ", ".join(ev.violations)
    return (f"{_fmt(ev.rho, '.6f')} ({ev.rho_where:<22.22})  {_fmt(ev.sensitivity_peak, '.2f'):>5} "
            f"{ev.sensitivity_zone or '-':<2}  {_fmt(ev.peak_current_pu, '.3f'):>6}  "
            f"{_fmt(ev.peak_per_pu_force, '.3f'):>6}  {verdict}")


RELAX = {"spectral_radius_max": "raise design.spectral_radius_max, leave the speed out ([schedule.leave_out]) or "
                                "give the variant a prefilter against the mode",
         "sensitivity_zone": "allow zone B (design.sensitivity_zone = \"B\") or soften the weights",
         "peak_current_pu": "raise design.peak_current_pu (up to 1 pu) or allow a larger displacement "
                            "(max_displacement_pu)",
         "attenuating_damping_ratio": "lower design.attenuating_damping_ratio",
         "design": "bring the variant's weights back towards the defaults of config/controller.toml"}


def _failed_spec(ev: Evaluation | None) -> str:
    if ev is None or ev.error:
        return "evaluations"
    return next(iter(ev.violations))


def _failure(name: str, ev: Evaluation | None, specs) -> str:
    if ev is None or ev.error:
        return (f"{name}: no candidate could be designed ({ev.error if ev else 'none tried'}); "
                f"{RELAX['design']}, or raise design.evaluations")
    spec_name = _failed_spec(ev)
    value, limit = ev.violations[spec_name]
    best = {"spectral_radius_max": f"best spectral radius {value:.6f} ({ev.rho_where}) against {limit:g}",
            "sensitivity_zone": f"best sensitivity peak {value:.2f} against the zone limit {limit:g}",
            "peak_current_pu": f"best predicted current peak {value:.3f} pu against {limit:g} pu",
            "attenuating_damping_ratio": f"best damping ratio to flexible_balanced {value:.3f} against {limit:g}"}
    return (f"{name}: no candidate of {specs.evaluations} meets {spec_name} ({best[spec_name]}); "
            f"{RELAX[spec_name]}, or raise design.evaluations")


# ---- --write: the chosen values into controller.toml ----------------------------------------------

def rewrite_variant(text: str, variant: str, values: dict) -> str:
    """``text`` (a controller.toml) with ``values`` set in the table ``[variant]``: an existing
    ``key = value`` line keeps its comment, a missing key is added at the table's end."""
    from gen import toml_writer

    lines = text.split("\n")
    start = next((i for i, l in enumerate(lines) if l.strip() == f"[{variant}]"), None)
    if start is None:
        raise ConfigError("controller.toml", variant, "no [table] header to write the design into")
    end = next((i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines))
    for key, value in values.items():
        new = toml_writer.value(value)
        pat = re.compile(rf"^(\s*{re.escape(key)}\s*=\s*)([^#]*?)(\s*(#.*)?)$")
        for i in range(start + 1, end):
            m = pat.match(lines[i])
            if m:   # the comment stays where it was (the value padded to the old one's width)
                comment = m.group(4) or ""
                width = len(m.group(2)) + len(m.group(3)) - len(comment)
                if comment:
                    lines[i] = m.group(1) + (new.ljust(width) if len(new) < width else new + " ") + comment
                else:
                    lines[i] = m.group(1) + new
                break
        else:
            last = max(i for i in range(start, end) if lines[i].strip())
            lines.insert(last + 1, f"{key} = {new}   # python -m gen design")
            end += 1
    return "\n".join(lines)


def add_arguments(p):
    p.add_argument("--config-dir", type=PathArg("in", folder=True), default=CONFIG_DIR, help="folder of the TOML configs")
    p.add_argument("--write", action="store_true", help="write the chosen values into DIR/controller.toml")
    p.add_argument("--variant", type=Text("a controller variant"), default=None, help="design only this variant")


def run(args) -> int:
    designer = Designer(args.config_dir)
    chosen = designer.design(args.variant)
    if args.write:
        path = Path(args.config_dir) / "controller.toml"
        text = path.read_text()
        for name, ev in chosen.items():
            configured = designer.cc.variants[name]
            changed = {k: float(getattr(ev.spec, k)) for k in searched_keys(ev.spec)
                       if getattr(ev.spec, k) != getattr(configured, k)}
            text = rewrite_variant(text, name, changed)
        write_output(path, text)
        print(f"gen design: wrote {', '.join(chosen)} into {path}")
    return 0
