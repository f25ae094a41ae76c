#!/usr/bin/env bash
# The command-line fuzzer's long form (tests/fuzz/cli_fuzz.py; docs/testing.md):
#   scripts/fuzz_cli.sh [--runs N] [--seed S] [--tools hil_bench,gen,campaign] [--full-runs K] [--build DIR]
# N command lines in all (default 10000), split evenly over the tools, after the kept regression
# cases; K valid whole runs of each slow command (gen build; default 1). Prints a table per tool
# (runs, exits 0, exits 2, failures) and every failure as a regression case; exit 1 on a failure.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
runs=10000 seed=1 tools=hil_bench,gen,campaign full_runs=1 build="$root/build"
while [ $# -gt 0 ]; do
  case "$1" in --runs|--seed|--tools|--full-runs|--build) [ $# -ge 2 ] || { echo "fuzz_cli.sh: $1 needs a value (see --help)" >&2; exit 2; } ;; esac
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --tools) tools="$2"; shift 2 ;;
    --full-runs) full_runs="$2"; shift 2 ;;
    --build) [ -n "$2" ] && build=$(cd "$2" 2>/dev/null && pwd) || { echo "fuzz_cli.sh: --build '$2': not a folder (give the build folder)" >&2; exit 2; }; shift 2 ;;
    -h|--help) sed -n 2,7p "$0"; exit 0 ;;
    *) echo "fuzz_cli.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
# --runs, --seed, --full-runs and --tools are checked by cli_fuzz.py (their types and ranges, one line).
[ -x "$build/hil_bench" ] || { echo "fuzz_cli.sh: no $build/hil_bench (cmake --build $build --target hil_bench)" >&2; exit 2; }
[ -x "$root/.venv/bin/python" ] || { echo "fuzz_cli.sh: no .venv (scripts/setup.sh)" >&2; exit 2; }
exec "$root/.venv/bin/python" "$root/tests/fuzz/cli_fuzz.py" --runs "$runs" --seed "$seed" --tools "$tools" \
  --full-runs "$full_runs" --hil-bench "$build/hil_bench" --model "$build/model"
