#!/usr/bin/env bash
# README.md and docs/*.md as tests (tests/docs; docs/testing.md, "The docs as tests"):
#   scripts/check_docs.sh [--all] [--build DIR] [-- PYTEST-ARGS...]
# Runs every command block and inline command of the docs from the repository root, as written,
# and checks exit status, the files they name and the output they show. Without --all, commands
# marked long (minutes; they rebuild build/ or run ctest) are skipped; --all runs them too (do not
# run it beside scripts/test.sh: it rebuilds build/). Ends with a table per document: run, failed,
# skipped, and every skip reason. Exit 0 when none failed.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
all=0 build="$root/build"
while [ $# -gt 0 ]; do
  case "$1" in
    --all) all=1; shift ;;
    --build) [ $# -ge 2 ] && [ -n "$2" ] || { echo "check_docs.sh: --build needs a folder (see --help)" >&2; exit 2; }
             build=$(cd "$2" 2>/dev/null && pwd) || { echo "check_docs.sh: --build '$2': not a folder" >&2; exit 2; }
             shift 2 ;;
    --) shift; break ;;
    -h|--help) sed -n 2,8p "$0"; exit 0 ;;
    *) echo "check_docs.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
# The docs' commands name build/ itself: another build folder cannot stand in for it.
[ "$build" = "$root/build" ] || { echo "check_docs.sh: the docs' commands use build/; $build is another folder (configure build/ with scripts/configure.sh)" >&2; exit 2; }
[ -x "$root/build/hil_bench" ] || { echo "check_docs.sh: no build/hil_bench (scripts/test.sh or cmake --build build)" >&2; exit 2; }
[ -x "$root/.venv/bin/python" ] || { echo "check_docs.sh: no .venv (scripts/setup.sh)" >&2; exit 2; }
cd "$root"
AMB_DOCS_ALL=$all PYTHONPATH="$root/tests/docs${PYTHONPATH:+:$PYTHONPATH}" PYTHONDONTWRITEBYTECODE=1 MPLBACKEND=Agg \
  exec "$root/.venv/bin/python" -m pytest -p doc_plugin -p no:cacheprovider -q -rfs --tb=short \
  --rootdir "$root" README.md docs "$@"
