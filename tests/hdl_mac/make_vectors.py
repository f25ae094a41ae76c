#!/usr/bin/env python3
"""Shared test vectors for the MAC engine: programs compiled by gen/emit.py and the results of
its integer model (Program.step), for the C++ golden model and the Verilated engine to match.

    make_vectors.py --out build/tests/hdl_mac/mac_vectors.json

Cases (seeded, so the file is the same on every run): random sparse, dense, very sparse
(diagonal), corner values (largest/smallest coefficient and variable, saturation both ways, zero
matrices), no inputs, the widest address map; each for 1, 2 and 4 lanes.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from gen.emit import compile_state_space  # noqa: E402
from gen.fixedpoint import Q_COEFFICIENT, Q_VARIABLE  # noqa: E402

SEED = 20240603
LANES = (1, 2, 4)
COEF_MAX = Q_COEFFICIENT.max_value
COEF_MIN = Q_COEFFICIENT.min_value


def sparse(rng, shape, density, scale):
    return rng.uniform(-scale, scale, shape) * (rng.random(shape) < density)


def systems(rng):
    """(name, A, B, C, D, steps, x0 scale, u scale) of every case."""
    out = []
    n, m, p = 24, 4, 4
    out.append(("random_sparse", sparse(rng, (n, n), 0.25, 0.4), sparse(rng, (n, m), 0.5, 1.0),
                sparse(rng, (p, n), 0.3, 1.0), sparse(rng, (p, m), 0.3, 0.5), 12, 1.0, 1.0))
    n, m, p = 20, 6, 5
    out.append(("dense", rng.uniform(-0.1, 0.1, (n, n)), rng.uniform(-0.2, 0.2, (n, m)),
                rng.uniform(-0.2, 0.2, (p, n)), rng.uniform(-0.2, 0.2, (p, m)), 8, 1.0, 1.0))
    n = 40
    out.append(("very_sparse_diagonal", np.diag(rng.uniform(-0.9, 0.9, n)), np.zeros((n, 1)),
                np.eye(1, n), np.zeros((1, 1)), 5, 1.9, 1.0))
    # corner values: largest and smallest coefficients times largest and smallest variables;
    # rows 0/1 saturate up/down, row 2 is all zero, row 3 sums to exactly half an LSB (ties).
    A = np.zeros((6, 6))
    A[0, :2] = [COEF_MAX, COEF_MAX]
    A[1, :2] = [COEF_MIN, COEF_MAX]
    A[3, 4] = 2.0 ** -22            # x4 = 0.5: exactly half an LSB -> rounds up
    A[4, 4] = 1.0
    A[5, 5] = -1.0
    B = np.zeros((6, 2))
    B[0, 0] = COEF_MIN
    B[5, 1] = 2.0 ** -22
    C = np.zeros((3, 6))
    C[0, 0] = COEF_MIN              # y0 = -32 * x0: saturates
    C[1, 3] = 1.0
    D = np.zeros((3, 2))
    D[2, 1] = -2.0 ** -22           # y2 = -u1 * lsb: negative tie -> rounds up (towards +inf)
    out.append(("corners", A, B, C, D, 4, None, None))
    out.append(("zero", np.zeros((5, 5)), np.zeros((5, 2)), np.zeros((2, 5)), np.zeros((2, 2)), 2, 1.0, 1.0))
    n = 10
    out.append(("no_inputs", sparse(rng, (n, n), 0.4, 0.3), np.zeros((n, 0)), sparse(rng, (3, n), 0.5, 1.0),
                np.zeros((3, 0)), 4, 1.0, 0.0))
    # the widest address map: 128 states, 64 inputs, 64 outputs
    n, m, p = 128, 64, 64
    A = np.diag(rng.uniform(-0.5, 0.5, n))
    B = np.zeros((n, m))
    B[np.arange(n), np.arange(n) % m] = rng.uniform(-0.5, 0.5, n)
    C = np.zeros((p, n))
    C[np.arange(p), 2 * np.arange(p) + 1] = 1.0
    D = np.eye(p, m) * 0.25
    out.append(("widest", A, B, C, D, 3, 1.0, 1.0))
    return out


def initial(rng, name, n, m, steps, x_scale, u_scale):
    lsb = 2.0 ** -22
    if name == "corners":
        top = Q_VARIABLE.max_value
        x0 = [top, Q_VARIABLE.min_value, 0.0, 0.0, 0.5, top]
        us = [[Q_VARIABLE.min_value, 1.0], [top, 0.5], [1.0, -0.5], [-2.0, top]]
        return x0, us
    x0 = (rng.uniform(-x_scale, x_scale, n) * (1 - lsb)).tolist()
    us = (rng.uniform(-u_scale, u_scale, (steps, m)) * (1 - lsb)).tolist()
    return x0, us


def quant(values):
    return [int(v) for v in np.round(np.asarray(values, dtype=float) * 2 ** 22).astype(np.int64)
            .clip(Q_VARIABLE.min_int, Q_VARIABLE.max_int)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(SEED)
    cases = []
    for name, A, B, C, D, steps, xs, us_scale in systems(rng):
        x0, us = initial(rng, name, A.shape[0], B.shape[1], steps, xs, us_scale)
        x0, us = quant(x0), [quant(u) for u in us]
        for lanes in LANES:
            prog = compile_state_space(A, B, C, D, lanes, f"{name}_l{lanes}")
            x = list(x0)
            expect = []
            for u in us:
                x_next, y, sat = prog.step(x, u)
                expect.append({"u": u, "y": y, "x_next": x_next, "saturations": sat})
                x = x_next
            cases.append({
                "name": f"{name}_l{lanes}", "lanes": lanes,
                "prog_depth": prog.layout.prog_depth, "index_bits": prog.layout.index_bits,
                "n_states": prog.n_states, "n_inputs": prog.n_inputs, "n_outputs": prog.n_outputs,
                "programs": [prog.lane_words(n) for n in range(lanes)],
                "cycles_predicted": prog.clocks_predicted,
                "outputs_ready_cycle": prog.outputs_ready_clock,
                "nonzero_coefficients": prog.nonzero_coefficients,
                "x0": x0, "steps": expect,
            })
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"seed": SEED, "cases": cases}) + "\n")
    print(f"make_vectors: {len(cases)} cases -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
