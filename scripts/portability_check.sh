#!/usr/bin/env bash
# Runs the generator and its numerical tests under each OpenBLAS kernel this CPU can run, with one
# and two BLAS threads, and compares what they give (docs/architecture.md, "Across CPUs").
# By hand, not in ctest: CI must not set OPENBLAS_* (some machines set them on purpose).
#
#   scripts/portability_check.sh [--out DIR] [--kernels "Haswell Zen SkylakeX Sandybridge"]
#                                [--threads "1 2"] [--no-tests]
#
# For each kernel K and thread count T (OPENBLAS_CORETYPE=K OPENBLAS_NUM_THREADS=T):
#   AMB_GEN_BLAS=native python -m gen build --out DIR/K-T/native   on that kernel
#   python -m gen build --out DIR/K-T/pinned     as by default: gen pins its own kernel (gen/blas.py)
#   pytest tests/gen                             unit, accuracy and portability tests, on that kernel
#   pytest tests/modal/test_modal_damping.py     prediction against the bench (needs build/hil_bench)
# then scripts/portability_compare.py prints one table: the kernel OpenBLAS really ran, each run's
# verdict, and each configuration's artefacts against the first one's: the pinned builds byte for
# byte, the native ones within the stated tolerances. A kernel whose instructions
# the CPU lacks is skipped with a note (SkylakeX needs AVX-512; OpenBLAS would take it and crash).
# Exit 0 when every run passed and every pinned build is the same bits; 1 otherwise; 2 bad usage.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
py=.venv/bin/python
[ -x "$py" ] || { echo "portability_check: no .venv (run scripts/setup.sh first)" >&2; exit 2; }

out=build/portability
kernels="Haswell Zen SkylakeX Sandybridge"
threads="1 2"
tests=1
while [ $# -gt 0 ]; do
  case "$1" in
    --out) [ $# -ge 2 ] && [ -n "$2" ] || { echo "portability_check: --out needs a folder" >&2; exit 2; }; out=$2; shift 2;;
    --kernels) [ $# -ge 2 ] && [ -n "$2" ] || { echo "portability_check: --kernels needs a list such as \"Haswell Zen\"" >&2; exit 2; }; kernels=$2; shift 2;;
    --threads) [ $# -ge 2 ] && [[ "$2" =~ ^[1-9][0-9]?( [1-9][0-9]?)*$ ]] || { echo "portability_check: --threads needs counts 1..99 such as \"1 2\"" >&2; exit 2; }; threads=$2; shift 2;;
    --no-tests) tests=0; shift;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0;;
    *) echo "portability_check: unknown argument $1 (see --help)" >&2; exit 2;;
  esac
done

flags=$(grep -m1 '^flags' /proc/cpuinfo || true)
has() { [[ " ${flags#*:} " == *" $1 "* ]]; }
needs() {   # the instruction-set extensions each kernel's code uses
  case "$1" in
    Sandybridge) echo "avx";;
    Haswell|Zen) echo "avx2 fma";;
    SkylakeX|Cooperlake) echo "avx512f avx512bw avx512vl avx512dq";;
    *) echo "";;
  esac
}

mkdir -p "$out"
runs="$out/runs.tsv"
: > "$runs"
for k in $kernels; do
  missing=""
  for f in $(needs "$k"); do has "$f" || missing="$missing $f"; done
  for t in $threads; do
    d="$out/$k-$t"
    if [ -n "$missing" ]; then
      printf '%s\t%s\tskipped\tthe CPU lacks%s\n' "$k" "$t" "$missing" >> "$runs"
      continue
    fi
    rm -rf "$d"; mkdir -p "$d"
    export OPENBLAS_CORETYPE=$k OPENBLAS_NUM_THREADS=$t
    echo "== $k, $t BLAS thread(s)"
    AMB_GEN_BLAS=native "$py" scripts/portability_compare.py --kernel-name > "$d/kernel.txt"
    "$py" scripts/portability_compare.py --kernel-name --pinned > "$d/kernel_pinned.txt"
    native=ok; pinned=ok; gen_tests=-; modal_tests=-
    AMB_GEN_BLAS=native "$py" -m gen build --out "$d/native" > "$d/gen_build_native.log" 2>&1 || native=FAILED
    "$py" -m gen build --out "$d/pinned" > "$d/gen_build_pinned.log" 2>&1 || pinned=FAILED
    if [ "$tests" = 1 ]; then
      gen_tests=passed
      "$py" -m pytest -q -p no:cacheprovider -m "unit or accuracy or portability" tests/gen \
        > "$d/pytest_gen.log" 2>&1 || gen_tests=FAILED
      if [ -x build/hil_bench ] && [ -f build/model/plant.json ]; then
        modal_tests=passed
        AMB_REPORT_DIR="$d/reports" "$py" -m pytest -q -p no:cacheprovider -m accuracy \
          tests/modal/test_modal_damping.py > "$d/pytest_modal.log" 2>&1 || modal_tests=FAILED
      else
        modal_tests="skipped (no build/hil_bench)"
      fi
    fi
    unset OPENBLAS_CORETYPE OPENBLAS_NUM_THREADS
    printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$k" "$t" "$(cat "$d/kernel.txt")" "$native" \
      "$(cat "$d/kernel_pinned.txt")" "$pinned" "$gen_tests" "$modal_tests" >> "$runs"
  done
done
exec "$py" scripts/portability_compare.py --runs "$runs" --out "$out"
