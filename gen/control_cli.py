"""``python -m gen control``: the LQ controllers of section V, their analysis and ``controller.json``.

controller.json (read by gen/emit, the HDL controller build and the bench; keys documented in
docs/architecture.md):

* ``ts_s``, ``clock_hz``, ``clocks_per_sample``; ``format``: ``variable_bits`` 24,
  ``coefficient_bits`` 28, ``fraction_bits`` 22 (Table IV); ``variants``: the variant keys in order
* one entry per variant key (``rigid``, ``flexible_balanced``, ``flexible_attenuating``,
  ``flexible_compensated``), each the ONE discrete controller system, per-unit:
  ``states``, ``inputs`` (``x_m.*`` then ``x_ref.*``), ``outputs`` (``i_c.*``, or ``F_r.*`` then
  ``x_b.*`` with compensation), ``A``, ``B``, ``C``, ``D``, ``ts_s``, ``nonzero_coefficients``;
  ``control_input`` ("current" | "force"), ``regulator`` ("18" | "19");
  ``bases``: SI value of one unit of each ``state`` / ``input`` / ``output`` and the power-of-two
  ``state_scale`` applied (stored state = scale x per-unit state);
  ``compensation``: null, or the linearised inverse nonlinearity ``force_gain``, ``position_gain``
  (i_c = force_gain F_r - position_gain x_b, pu) that the interpolator replaces;
  ``program``: ``instructions``, ``cycles``, ``lanes``, ``source`` ("gen.emit" | "estimate");
  ``design``: ``K_s``, ``K_I``, ``L_p``, ``L_c``, ``L_w`` (and ``summary`` norms), the design
  model's ``states``, ``weights``, ``noise``, ``prefilter``, ``lq_poles_hz_damping``,
  ``observer_poles_hz_damping``;
  ``analysis``: ``closed_loop_stable``, ``spectral_radius``, ``min_flexible_mode_damping``,
  ``flexible_mode_damping`` (list: ``plane``, ``mode``, ``open_loop_hz``, ``closed_loop_hz``,
  ``damping_ratio``, ``participation``), ``margins``, ``quantised``, ``scenarios``,
  ``measurement_noise_gain`` (rms control per rms sensor noise, pu),
  ``closed_loop_poles_hz_damping`` and, for a variant with a prefilter, ``spillover``
  (``with_prefilter`` / ``without_prefilter``).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gen.cli_args import PathArg, Text
from gen.config import CONFIG_DIR, ConfigError
from gen.fixedpoint import Q_COEFFICIENT, Q_VARIABLE
from gen.statespace import write_json


def _variants(config_dir: Path, only: str | None):
    from gen.control import VARIANTS, load_controller_config

    path = Path(config_dir) / "controller.toml"
    cc = load_controller_config(path)
    if only is not None:
        if only not in VARIANTS:
            raise ConfigError(path, "--variant", f"unknown variant {only!r} (known: {', '.join(VARIANTS)})")
        if only not in cc.variants:
            raise ConfigError(path, only, "variant not configured (add its table)")
        return cc, {only: cc.variants[only]}
    return cc, cc.variants


def build_controllers(config_dir: Path = CONFIG_DIR, only: str | None = None, speed_rpm: float | None = None,
                      parts=None) -> dict:
    """Design, check and analyse every configured variant; the controller.json document.

    ``speed_rpm``: a design speed of config/controller.toml [schedule] other than 0; the design
    models and the plant the loop is analysed against are at that speed, only the variants
    scheduled there are designed, and they are analysed with :func:`gen.control.analyse_at_speed`.
    None (the default): the design at plant.toml's ``rotor.speed_rpm`` (0), with the full analysis
    (the paper's step tests, spillover): controller.json. ``parts``: the parts to reuse
    (gen.control.load_parts), else loaded.
    """
    from gen import control as ctl

    cc, variants = _variants(config_dir, only)
    parts = parts if parts is not None else ctl.load_parts(config_dir)
    scheduled = speed_rpm is not None
    if scheduled:
        parts = parts.at_speed(speed_rpm)
        variants = {name: ctl.spec_at_speed(spec, parts, name in cc.schedule_notch_follows_whirl)
                    for name, spec in variants.items() if cc.scheduled(name, float(speed_rpm))}
    cfg = parts.cfg
    doc = {"ts_s": cfg.ts_s, "clock_hz": cfg.clock_hz, "clocks_per_sample": cfg.clocks_per_sample,
           "format": {"variable_bits": Q_VARIABLE.bits, "coefficient_bits": Q_COEFFICIENT.bits,
                      "fraction_bits": Q_VARIABLE.frac},
           "variants": list(variants)}
    if scheduled:
        doc["design_speed_rpm"] = float(speed_rpm)
    for name, spec in variants.items():
        try:
            ctrl = ctl.design_controller(name, spec, parts, path=cc.path)
        except (ValueError, ArithmeticError) as exc:   # LinAlgError is a ValueError
            # weights or noise values in range but far apart: the Riccati solvers fail
            problem = " ".join(str(exc).split())
            raise ConfigError(cc.path, name, f"the LQ/Kalman design fails numerically ({problem}); bring the "
                              "variant's weights and noise values within a few decades of the defaults") from None
        q = ctl.quantised_system(ctrl.system, name, cc.path)   # BudgetError if a coefficient does not fit
        program = ctl.compile_program(ctrl, q, cc.lanes, cc.program_depth, cc.path)
        ctl.check_budget(ctrl, program, cc.program_depth, cfg.clocks_per_sample, cc.path)
        if not scheduled:
            analysis = ctl.analyse_controller(ctrl, parts)
        else:
            analysis = ctl.analyse_at_speed(ctrl, parts)
        _check_accepted(cc, name, parts.design_speed_rpm, analysis)
        entry = ctrl.system.to_json()
        entry["nonzero_coefficients"] = q.nonzero_coefficients()
        entry.update({
            "control_input": spec.control_input,
            "regulator": spec.regulator,
            "bases": {"state": ctrl.state_base.tolist(),
                      "input": [parts.actuator.base_position_m] * 8,
                      "output": ctrl.output_base.tolist(),
                      "state_scale": ctrl.state_scale.tolist()},
            "compensation": ctrl.compensation,
            "program": {"instructions": program.instructions, "cycles": program.clocks,
                        "lanes": program.lanes, "source": program.source,
                        "program_depth": cc.program_depth},
            "design": _design_json(ctrl, cfg.ts_s),
            "analysis": analysis,
        })
        doc[name] = entry
    return doc


def _check_accepted(cc, name: str, speed_rpm: float, analysis: dict) -> None:
    """A design (the standstill one or a scheduled one) must hold the plant at its own speed, in
    float and quantised, with its states inside Q1.22: else one ConfigError line naming the
    variant, the speed and the fix. What the bench would run unstable is not built."""
    fix = ("change the variant's weights or prefilter (python -m gen design --config-dir DIR --write "
           "searches them)")
    where = name if speed_rpm == 0.0 else "schedule.speeds_rpm"
    if speed_rpm != 0.0:
        fix = f"leave it out ([schedule.leave_out] {name} = [..., {speed_rpm:g}]) or {fix}"
    if not analysis["closed_loop_stable"]:
        worst = min(analysis["flexible_mode_damping"], key=lambda d: d["damping_ratio"], default=None)
        mode = "" if worst is None else (f"; least damped flexible mode {worst['plane']}{worst['mode']} at "
                                         f"{worst['closed_loop_hz']:.1f} Hz, damping {worst['damping_ratio']:.5f}")
        raise ConfigError(cc.path, where, f"{name} designed at {speed_rpm:g} rpm: "
                          f"the closed loop with the plant at that speed is unstable (spectral radius "
                          f"{analysis['spectral_radius']:.6f}{mode}); {fix}")
    if not analysis["quantised"]["closed_loop_stable"]:
        raise ConfigError(cc.path, where, f"{name} designed at {speed_rpm:g} rpm: "
                          f"unstable with its coefficients rounded to Q5.22; {fix}")
    peak = analysis["scenarios"]["controller_state_peak_pu"]
    if peak >= 2.0:
        raise ConfigError(cc.path, where, f"{name} designed at {speed_rpm:g} rpm: "
                          f"a controller state reaches {peak:.3g} pu in the step tests, beyond the +-2 pu of "
                          f"Q1.22; {fix}")


def speed_folder(speed_rpm: float) -> str:
    """The model folder of a design speed, relative to build/model: "." for 0 rpm (controller.json
    and controller/ themselves), else ``controller_schedule/<rpm>``.

    >>> speed_folder(0.0), speed_folder(6000.0)
    ('.', 'controller_schedule/6000')
    """
    return "." if speed_rpm == 0.0 else f"{SCHEDULE_DIR}/{speed_rpm:.0f}"


SCHEDULE_DIR = "controller_schedule"
SELECTION_RULE = ("nearest design speed of the variant to the rotor speed, the lower one on a tie "
                  "(hil_bench --design-speed auto)")


def schedule_brief(entry: dict) -> dict:
    """The per-speed figures of one variant's analysis (schedule.json, the report's table)."""
    a = entry["analysis"]
    m = a["margins"]
    damp = a["flexible_mode_damping"]
    worst = min(damp, key=lambda d: d["damping_ratio"]) if damp else None
    return {"closed_loop_stable": a["closed_loop_stable"], "spectral_radius": a["spectral_radius"],
            "quantised_closed_loop_stable": a["quantised"]["closed_loop_stable"],
            "min_flexible_mode_damping": a["min_flexible_mode_damping"],
            "least_damped_mode": None if worst is None else
            {k: worst[k] for k in ("plane", "mode", "open_loop_hz", "closed_loop_hz", "damping_ratio")},
            "gain_margin_db": [m.get("gain_lower_db"), m.get("gain_upper_db")],
            "disk_phase_margin_deg": m.get("disk_phase_margin_deg"),
            "min_return_difference": m.get("min_return_difference"),
            "controller_state_peak_pu": a["scenarios"]["controller_state_peak_pu"],
            "state_scale": entry["bases"]["state_scale"]}


def build_schedule(config_dir: Path = CONFIG_DIR, standstill: dict | None = None, parts=None) -> tuple[dict, dict]:
    """Every design speed of [schedule]: ({speed: controller.json document} of the non-zero speeds,
    the schedule.json index). ``standstill``: the 0 rpm document (else designed here)."""
    from gen import control as ctl

    cc, _ = _variants(config_dir, None)
    parts = parts if parts is not None else ctl.load_parts(config_dir)
    if len(cc.schedule_speeds_rpm) > 1 and parts.cfg.speed_rpm != 0.0:
        raise ConfigError(parts.cfg.path, "rotor.speed_rpm", f"{parts.cfg.speed_rpm:g} rpm: the controller "
                          f"schedule's first design is the default one at 0 rpm (set 0, or leave out "
                          f"[schedule] in {cc.path})")
    if standstill is None:
        standstill = build_controllers(config_dir, parts=parts)
    docs = {}
    for speed in cc.schedule_speeds_rpm[1:]:
        docs[speed] = build_controllers(config_dir, speed_rpm=speed, parts=parts)
    index = {"speeds_rpm": list(cc.schedule_speeds_rpm), "selection": SELECTION_RULE,
             "designs": [], "left_out": [], "analysis": {}}
    for speed in cc.schedule_speeds_rpm:
        doc = standstill if speed == 0.0 else docs[speed]
        index["designs"].append({"speed_rpm": speed, "dir": speed_folder(speed), "variants": doc["variants"]})
        for name in doc["variants"]:
            index["analysis"].setdefault(name, []).append({"speed_rpm": speed, **schedule_brief(doc[name])})
    for name, speeds in cc.schedule_leave_out.items():
        for speed in speeds:
            index["left_out"].append({"variant": name, "speed_rpm": speed,
                                      "reason": "left out in config/controller.toml [schedule.leave_out]"})
    return docs, index


def _design_json(ctrl, ts: float) -> dict:
    from gen import control as ctl

    lq, est, m, spec = ctrl.lq, ctrl.estimator, ctrl.model, ctrl.spec
    lq_cl = lq.A_aug - lq.B_aug @ np.hstack([lq.K_I, lq.K_s])
    L = np.vstack([est.L_c, est.L_cw])
    obs = est.A_aug - est.A_aug @ L @ est.C_aug

    def norm(x):
        return {"shape": list(x.shape), "max_abs": float(np.max(np.abs(x))), "frobenius": float(np.linalg.norm(x))}

    return {
        "flexible_modes_per_plane": spec.flexible_modes_per_plane,
        "states": m.system.states,
        "K_s": lq.K_s.tolist(), "K_I": lq.K_I.tolist(),
        "L_p": est.L_p.tolist(), "L_c": est.L_c.tolist(), "L_w": est.L_w.tolist(),
        "summary": {"K_s": norm(lq.K_s), "K_I": norm(lq.K_I), "L_p": norm(est.L_p),
                    "L_c": norm(est.L_c), "L_w": norm(est.L_w)},
        "weights": {"max_displacement_pu": spec.max_displacement_pu, "max_control_pu": spec.max_control_pu,
                    "integral_time_s": spec.integral_time_s,
                    "max_rigid_velocity_pu": spec.max_rigid_velocity_pu,
                    "max_flexible_mode_pu": spec.max_flexible_mode_pu},
        "noise": {"measurement_rms_pu": spec.noise.measurement_rms_pu,
                  "control_input_rms_pu": spec.noise.control_input_rms_pu,
                  "disturbance_rms_pu": spec.noise.disturbance_rms_pu,
                  "flexible_mode_rms_pu": spec.noise.flexible_mode_rms_pu},
        "prefilter": {"kind": spec.prefilter, "order": spec.prefilter_order,
                      "cutoff_hz": spec.prefilter_cutoff_hz, "notch_hz": list(spec.prefilter_notch_hz),
                      "notch_damping": spec.prefilter_notch_damping,
                      "notch_depth_damping": spec.prefilter_notch_depth_damping,
                      "states": ctrl.prefilter_states},
        # closed-loop poles of the LQ design (12) and of the estimator (A - L_p C)
        "lq_poles_hz_damping": ctl.poles_hz_damping(lq_cl, ts),
        "observer_poles_hz_damping": ctl.poles_hz_damping(obs, ts),
    }


def summary(doc: dict) -> dict:
    out = {}
    for name in doc["variants"]:
        e = doc[name]
        a = e["analysis"]
        m = a["margins"]
        out[name] = {
            "states": len(e["states"]), "nonzero_coefficients": e["nonzero_coefficients"],
            "program_instructions": e["program"]["instructions"],
            "predicted_cycles": e["program"]["cycles"], "program_source": e["program"]["source"],
            "closed_loop_stable": a["closed_loop_stable"], "spectral_radius": a["spectral_radius"],
            "quantised_closed_loop_stable": a["quantised"]["closed_loop_stable"],
            "min_flexible_mode_damping": a["min_flexible_mode_damping"],
            "gain_margin_db": [m.get("gain_lower_db"), m.get("gain_upper_db")],
            "disk_phase_margin_deg": m.get("disk_phase_margin_deg"),
            "reference_step_peak_pu": a["scenarios"]["reference_step"]["peak_pu"],
            "disturbance_step_pu": a["scenarios"]["disturbance_step"]["size_pu"],
            "disturbance_peak_pu": a["scenarios"]["disturbance_step"]["peak_pu"],
            "controller_state_peak_pu": a["scenarios"]["controller_state_peak_pu"],
            "measurement_noise_gain": a.get("measurement_noise_gain"),
        }
        if "spillover" in a:
            out[name]["spillover"] = a["spillover"]
    return out


def _fmt(x, spec=".3g"):
    return "-" if x is None else format(x, spec)


def print_summary(doc: dict) -> None:
    print("LQ controllers (section V), closed loop with the 12-flexible-mode plant (linear, ZOH, pu)")
    for name in doc["variants"]:
        e = doc[name]
        a = e["analysis"]
        m = a["margins"]
        sc = a["scenarios"]
        print(f"  {name}  (regulator ({e['regulator']}), {e['design']['flexible_modes_per_plane']} flexible "
              f"modes a plane in the observer, control input {e['control_input']})")
        print(f"    states / non-zero coefficients     {len(e['states'])} / {e['nonzero_coefficients']}")
        print(f"    program ({e['program']['source']})        {e['program']['instructions']} instructions, "
              f"{e['program']['cycles']} clocks of {doc['clocks_per_sample']} ({e['program']['lanes']} lane(s))")
        print(f"    closed-loop stable                 {a['closed_loop_stable']} (spectral radius "
              f"{a['spectral_radius']:.6f}); quantised {a['quantised']['closed_loop_stable']}")
        print(f"    min flexible-mode damping          {_fmt(a['min_flexible_mode_damping'], '.5f')}")
        damp = ", ".join(f"{d['plane']}{d['mode']} {d['damping_ratio']:.4f}" for d in a["flexible_mode_damping"])
        print(f"    flexible-mode damping              {damp}")
        print(f"    gain margin (all inputs)           {_fmt(m.get('gain_lower_db'), '.2f')} / "
              f"+{_fmt(m.get('gain_upper_db'), '.2f')} dB; disk margin {_fmt(m.get('disk_phase_margin_deg'), '.1f')} deg "
              f"(min |I - KP| {_fmt(m.get('min_return_difference'), '.3f')} at {_fmt(m.get('at_hz'), '.0f')} Hz)")
        rs, ds = sc["reference_step"], sc["disturbance_step"]
        print(f"    step {rs['size_pu']} pu at {rs['at']}           peak {rs['peak_pu']:.3f} pu, steady-state error "
              f"{_fmt(rs['steady_state_error_pu'], '.1e')} pu")
        print(f"    step force {ds['size_pu']} pu at {ds['at']}   peak {ds['peak_pu']:.3f} pu "
              f"({ds['peak_per_pu_force']:.3f} per pu force)")
        print(f"    controller state peak              {sc['controller_state_peak_pu']:.3f} pu (limit 2); "
              f"sensor-noise gain {_fmt(a.get('measurement_noise_gain'), '.1f')} pu rms current per pu rms")
        if "spillover" in a:
            for key in ("with_prefilter", "without_prefilter"):
                s = a["spillover"][key]
                w = s["least_damped_mode"]
                print(f"    spillover {key:<18}   stable {s['closed_loop_stable']}, least damped "
                      f"{w['plane']}{w['mode']} at {w['closed_loop_hz']:.1f} Hz: {w['damping_ratio']:.4f}")


def print_schedule(index: dict) -> None:
    """The per-speed analysis of the scheduled designs (schedule.json's ``analysis``)."""
    print(f"Scheduled designs over the rotor speed (config/controller.toml [schedule]); each analysed against the "
          f"12-flexible-mode plant at its own speed; selection: {index['selection']}")
    print(f"  {'variant':<22} {'rpm':>5}  stable  quantised  spectral radius  min flex damping (mode)      "
          f"gain margin dB    disk PM  state peak")
    for name, rows in index["analysis"].items():
        for r in rows:
            w = r["least_damped_mode"]
            mode = "-" if w is None else f"{w['plane']}{w['mode']} {w['closed_loop_hz']:.0f} Hz"
            gm = r["gain_margin_db"]
            print(f"  {name:<22} {r['speed_rpm']:>5.0f}  {str(r['closed_loop_stable']):<6}  "
                  f"{str(r['quantised_closed_loop_stable']):<9}  {r['spectral_radius']:.6f}         "
                  f"{_fmt(r['min_flexible_mode_damping'], '.6f'):>9} ({mode:<14})  "
                  f"{_fmt(gm[0], '.2f'):>6} / +{_fmt(gm[1], '.2f'):<5}  {_fmt(r['disk_phase_margin_deg'], '.1f'):>5} deg"
                  f"  {r['controller_state_peak_pu']:.3f} pu")
    for lo in index["left_out"]:
        print(f"  {lo['variant']:<22} {lo['speed_rpm']:>5.0f}  left out ({lo['reason']})")


def print_report(config_dir: Path = CONFIG_DIR) -> None:
    print_summary(build_controllers(config_dir))


def add_arguments(p):
    p.add_argument("--config-dir", type=PathArg("in", folder=True), default=CONFIG_DIR, help="folder of the TOML configs")
    p.add_argument("--variant", type=Text("a controller variant"), default=None, help="design only this variant")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--schedule", action="store_true",
                   help="also design at every speed of [schedule] and print the analysis per speed")


def run(args) -> int:
    if args.schedule and args.variant is not None:
        raise ConfigError(Path(args.config_dir) / "controller.toml", "--schedule",
                          "designs every variant at every speed: leave out --variant")
    doc = build_controllers(args.config_dir, args.variant)   # ConfigError / BudgetError: one line, exit 2
    index = build_schedule(args.config_dir, standstill=doc)[1] if args.schedule else None
    if args.json:
        out = summary(doc)
        if index is not None:
            out = {"standstill": out, "schedule": index}
        print(json.dumps(out, indent=1))
    else:
        print_summary(doc)
        if index is not None:
            print()
            print_schedule(index)
    return 0


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    """controller.json (the standstill design) and the scheduled designs:
    controller_schedule/<rpm>/controller.json and controller_schedule/schedule.json."""
    from gen import control as ctl

    out_dir = Path(out_dir)
    parts = ctl.load_parts(config_dir)
    standstill = build_controllers(config_dir, parts=parts)
    written = [write_json(out_dir / "controller.json", standstill)]
    docs, index = build_schedule(config_dir, standstill=standstill, parts=parts)
    for speed, doc in docs.items():
        folder = out_dir / speed_folder(speed)
        folder.mkdir(parents=True, exist_ok=True)
        written.append(write_json(folder / "controller.json", doc))
    sched = out_dir / SCHEDULE_DIR
    sched.mkdir(parents=True, exist_ok=True)
    written.append(write_json(sched / "schedule.json", index))
    return written
