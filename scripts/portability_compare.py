#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""The comparison half of scripts/portability_check.sh: which OpenBLAS kernel a process really runs,
and the generator's artefacts of several BLAS configurations against the first.

    .venv/bin/python scripts/portability_compare.py --kernel-name [--pinned]
    .venv/bin/python scripts/portability_compare.py --runs OUT/runs.tsv --out OUT

Two sets of builds are compared, each against its first (docs/architecture.md, "Across CPUs"):

pinned, ``python -m gen build`` as it runs by default (gen/blas.py: OpenBLAS's generic kernel, one
thread, whatever OPENBLAS_* the environment had): every file but the plots byte for byte.

native, ``AMB_GEN_BLAS=native`` (the kernel the environment or the CPU picks), reported, not a
verdict (the spread the pin removes), file by file against these tolerances:
- the same files (manifest.json);
- every table (``.memh``) byte for byte, and every program image (``prog_lane*.memh``: the quantised
  words the HDL runs) byte for byte but for coefficients one LSB apart: a coefficient that lies on a
  rounding boundary of Q5.22 within the kernels' difference (~1e-9 of the controller matrices, a
  conditioning limit of the LQ/Kalman design in double precision) rounds either way. They are
  counted and reported; an instruction that differs otherwise fails;
- every JSON artefact in structure, strings, booleans (the verdicts) and integers exactly, and in
  floating-point values within FLOAT_REL: a number alone relative to itself, an entry of a vector or
  matrix relative to the array's largest magnitude (FLOAT_ABS absolute for zeros). The last bits of
  an eigenvalue or a Riccati solution may differ with the kernel; the pairing of modes may not;
- the plots (``.png``) are reported, not compared.

Exit 0 when every run's tests passed and every pinned build is the same bits as the first.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from gen import blas  # noqa: E402  (no numpy yet: blas.pin() may still take)

FLOAT_REL = 1e-6     # see the docs (architecture.md, "Across CPUs"): a double eigenvalue splits by ~sqrt(eps)
FLOAT_ABS = 1e-12
# How the rotor fit got there, not where: least_squares takes another path under another kernel
# (54 or 61 evaluations) to values ~1e-8 apart. Reported only.
DIAGNOSTICS = ("rotor.json.summary.calibration.evaluations", "rotor.json.summary.calibration.message")


def compare_json(a, b, path: str, worst: list) -> str | None:
    """None when ``a`` and ``b`` agree (see the module doc); else where and how they differ. Keeps
    the largest relative float difference in ``worst`` ([value, path])."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return f"{path}: keys {sorted(a.keys() ^ b.keys())} in one only"
        for k in a:
            d = compare_json(a[k], b[k], f"{path}.{k}", worst)
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} against {len(b)} entries"
        x, y = numeric(a), numeric(b)
        if x is not None and y is not None:
            return compare_array(x, y, path, worst)
        for i, (x, y) in enumerate(zip(a, b)):
            d = compare_json(x, y, f"{path}[{i}]", worst)
            if d:
                return d
        return None
    if isinstance(a, float) or isinstance(b, float):
        if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
            return f"{path}: {a!r} against {b!r}"
        if math.isnan(a) and math.isnan(b) or a == b:
            return None
        rel = abs(a - b) / max(abs(a), abs(b))
        if rel > worst[0] and abs(a - b) > FLOAT_ABS:
            worst[0], worst[1] = rel, path
        if abs(a - b) > max(FLOAT_REL * max(abs(a), abs(b)), FLOAT_ABS):
            return f"{path}: {a!r} against {b!r} (relative {rel:.2e})"
        return None
    if type(a) is not type(b) or a != b:
        if path in DIAGNOSTICS:
            worst.append(f"{path.rsplit('.', 1)[-1]} {a!r}/{b!r}")
            return None
        return f"{path}: {a!r} against {b!r}"
    return None


def numeric(v):
    """``v`` as a float array when it is a (nested) list of numbers only, else None."""
    import numpy as np

    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return None
    if arr.dtype != float or arr.size == 0 or any(isinstance(e, bool) for e in np.ravel(np.asarray(v, dtype=object))):
        return None
    return arr


def compare_array(x, y, path: str, worst: list) -> str | None:
    """A vector or matrix: each entry within FLOAT_REL of the array's largest magnitude (an entry
    that is rounding noise beside its matrix's scale, 1e-10 beside 10, is compared at that scale)."""
    import numpy as np

    if x.shape != y.shape:
        return f"{path}: shape {x.shape} against {y.shape}"
    if np.array_equal(x, y, equal_nan=True):
        return None
    scale = max(float(np.nanmax(np.abs(x))), float(np.nanmax(np.abs(y))))
    d = np.abs(x - y)
    k = int(np.nanargmax(d))
    rel = float(d.flat[k]) / scale if scale > 0 else math.inf
    where = f"{path}{[int(i) for i in np.unravel_index(k, x.shape)]}"
    if rel > worst[0]:
        worst[0], worst[1] = rel, where
    if float(d.flat[k]) > max(FLOAT_REL * scale, FLOAT_ABS):
        return f"{where}: {x.flat[k]!r} against {y.flat[k]!r} ({rel:.2e} of the array's largest {scale:.3g})"
    return None


def program_flips(name: str, x: bytes, y: bytes) -> int | None:
    """How many words of two MAC program images (``prog_lane*.memh``) differ only by one LSB of the
    coefficient (the same instruction otherwise), or None when they differ in any other way or the
    file is not a program image (a table must be identical)."""
    if not Path(name).name.startswith("prog_lane"):
        return None
    from gen.contract import CONTRACT

    c = CONTRACT.coefficient_bits
    wx, wy = x.decode().split(), y.decode().split()
    if len(wx) != len(wy):
        return None
    flips = 0
    for a, b in zip(wx, wy):
        if a == b:
            continue
        ia, ib = int(a, 16), int(b, 16)
        ca, cb = ((v & ((1 << c) - 1)) for v in (ia, ib))
        ca, cb = (v - (1 << c) if v >> (c - 1) else v for v in (ca, cb))
        if ia >> c != ib >> c or abs(ca - cb) != 1:
            return None
        flips += 1
    return flips


def compare_models(ref: Path, other: Path, exact: bool) -> tuple[bool, str]:
    """(agree, a line saying how) for two ``gen build`` folders. ``exact`` (the pinned builds): every
    file but the plots byte for byte. Otherwise (the native kernels) every file is looked at and the
    line counts what differs and how (see the module doc); agree is whether all of it is within the
    stated tolerances."""
    try:
        fa = json.loads((ref / "manifest.json").read_text())["files"]
        fb = json.loads((other / "manifest.json").read_text())["files"]
    except (OSError, ValueError, KeyError) as e:
        return False, f"no manifest ({e})"
    if fa != fb:
        return False, f"other files: {sorted(set(fa) ^ set(fb))[:3]}"
    same = words = floats = plots = 0
    flipped: list[str] = []
    beyond: list[str] = []        # what is outside the tolerances: the first difference of each file
    worst = [0.0, ""]
    program_words = 0
    for name in fa:
        x, y = (ref / name).read_bytes(), (other / name).read_bytes()
        if Path(name).name.startswith("prog_lane"):
            program_words += len(x.split())
        if x == y:
            same += 1
            continue
        if name.endswith(".png"):
            plots += 1
            continue
        if exact:
            return False, f"{name} differs ({same} files identical before it)"
        if name.endswith(".json"):
            mine = [0.0, ""]
            d = compare_json(json.loads(x), json.loads(y), name, mine)
            if d:
                beyond.append(d)
                continue
            floats += 1
            if mine[0] > worst[0]:
                worst[0], worst[1] = mine[0], mine[1]
            worst.extend(mine[2:])
            continue
        flips = program_flips(name, x, y)
        if flips is None:
            beyond.append(f"{name}: differs beyond one coefficient LSB (quantised words)")
            continue
        words += flips
        flipped.append(name)
    line = f"{same}/{len(fa)} files identical"
    if words:
        line += (f", {words} of {program_words} program words 1 LSB apart in {len(flipped)} images (a coefficient on a rounding "
                 f"boundary, e.g. {flipped[0]})")
    if floats:
        line += f", {floats} JSON within {FLOAT_REL:g} (largest {worst[0]:.1e} at {worst[1]})"
    if beyond:
        line += f", {len(beyond)} files beyond the tolerances (first: {beyond[0]})"
    if worst[2:]:
        line += f"; the rotor fit's path differs ({', '.join(worst[2:])})"
    if plots:
        line += f", {plots} plots differ (not compared)"
    return not beyond, line


def report(runs: Path, out: Path) -> int:
    rows = [line.rstrip("\n").split("\t") for line in runs.read_text().splitlines() if line.strip()]
    if not rows:
        print(f"portability_compare: {runs} lists no run", file=sys.stderr)
        return 1
    ok = True
    refs: dict[str, Path] = {}

    def against_first(mode: str, build: str, model: Path) -> str:
        nonlocal ok
        if build != "ok":
            ok = False
            return "no artefacts"
        if mode not in refs:
            refs[mode] = model
            return "(the reference)"
        agree, line = compare_models(refs[mode], model, exact=(mode == "pinned"))
        if mode == "pinned":     # what gen build gives by default: must be the same bits
            ok &= agree
            return ("" if agree else "DIFFER: ") + line
        return line              # the native kernels: the spread the pin removes, reported

    print("| OPENBLAS_CORETYPE | BLAS threads | kernel run (native) | tests/gen | modal.damping "
          "| native: artefacts against the first | pinned (gen's default): artefacts against the first |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        k, t = r[0], r[1]
        if r[2] == "skipped":
            print(f"| {k} | {t} | skipped: {r[3]} | - | - | - | - |")
            continue
        core, native_build, pinned_core, pinned_build, gen_tests, modal_tests = r[2:8]
        native = against_first("native", native_build, out / f"{k}-{t}" / "native")
        pinned = against_first("pinned", pinned_build, out / f"{k}-{t}" / "pinned")
        ok &= "FAILED" not in (gen_tests, modal_tests)
        print(f"| {k} | {t} | {core} | {gen_tests} | {modal_tests} | {native} | {pinned} ({pinned_core}) |")
    if not refs:
        print("portability_compare: no configuration ran (every kernel skipped?)", file=sys.stderr)
        return 1
    print("portability: " + ("every configuration agrees" if ok else "configurations DISAGREE or a run failed"))
    return 0 if ok else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kernel-name", action="store_true", help="print the OpenBLAS core this process runs")
    ap.add_argument("--pinned", action="store_true", help="with --kernel-name: after gen's pin (gen/blas.py)")
    ap.add_argument("--runs", type=Path, help="runs.tsv of scripts/portability_check.sh")
    ap.add_argument("--out", type=Path, help="the folder with one <kernel>-<threads>/model per run")
    a = ap.parse_args(argv)
    if a.kernel_name:
        if a.pinned:
            blas.pin()
        print(blas.kernel_name())
        return 0
    if a.runs is None or a.out is None:
        ap.error("give --kernel-name, or --runs and --out")
    if not a.runs.is_file():
        print(f"portability_compare: {a.runs}: no such file (run scripts/portability_check.sh)", file=sys.stderr)
        return 2
    return report(a.runs, a.out)


if __name__ == "__main__":
    sys.exit(main())
