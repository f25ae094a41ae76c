#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Merge the per-part gate figures (DIR/*.json) into one report.

Top-level keys of the parts are united; objects under the same key (e.g. "resources") are merged
one level deep. A key that two parts both set to different values is an error: a figure has one
owner.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(1, str(Path(__file__).resolve().parent.parent))
from gen.cli_args import OneLineParser, PathArg, os_error_line, write_output  # noqa: E402


def merge(parts: list[tuple[str, dict]]) -> dict:
    out: dict = {}
    owner: dict = {}
    for name, data in parts:
        for key, value in data.items():
            if isinstance(value, dict) and isinstance(out.get(key), dict):
                for sub, v in value.items():
                    if sub in out[key] and out[key][sub] != v:
                        raise SystemExit(f"merge_gates: {key}.{sub} set by {owner[key]} and {name}")
                    out[key][sub] = v
            elif key in out and out[key] != value:
                raise SystemExit(f"merge_gates: {key} set by {owner[key]} and {name}")
            else:
                out[key] = json.loads(json.dumps(value))
                owner[key] = name
    return out


def main(argv=None) -> int:
    ap = OneLineParser(prog="merge_gates.py", description=__doc__.splitlines()[0])
    ap.add_argument("--parts", type=PathArg("in", folder=True), required=True)
    ap.add_argument("--out", type=PathArg("out"), required=True)
    args = ap.parse_args(argv)
    files = sorted(args.parts.glob("*.json")) if args.parts.is_dir() else []
    if not files:
        print(f"merge_gates: no part reports in {args.parts}: build the gate targets first", file=sys.stderr)
        return 1
    parts = []
    for f in files:
        try:
            parts.append((f.name, json.loads(f.read_text())))
        except json.JSONDecodeError as exc:
            print(f"merge_gates: {f}: not valid JSON ({exc})", file=sys.stderr)
            return 1
    merged = merge(parts)
    try:
        write_output(args.out, json.dumps(merged, indent=1, sort_keys=True) + "\n")
    except OSError as exc:
        print(f"merge_gates: --out: {os_error_line(exc)}", file=sys.stderr)
        return 2
    print(f"merge_gates: {len(files)} parts -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
