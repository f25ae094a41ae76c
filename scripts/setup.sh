#!/usr/bin/env bash
# Installs what amb-hil needs, and nothing when it is already there:
# Debian packages (apt-get, only the missing ones) and the pinned Python packages in .venv.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

debs=(cmake ninja-build g++ pkg-config verilator libeigen3-dev libgtest-dev yosys iverilog
      nlohmann-json3-dev libcli11-dev libglib2.0-dev python3-venv
      clang libclang-rt-14-dev    # clang + its libFuzzer/sanitizer runtimes: tests/fuzz_libfuzzer
      strace)                     # tests/fmi: what a copied FMU opens at run time
missing=()
for p in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# Python: a project venv with the versions pinned in requirements.txt.
py=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$py" -m venv .venv
fi
stamp=.venv/.requirements.sha256
want=$(sha256sum requirements.txt | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup: installing Python packages from requirements.txt"
  .venv/bin/pip install -q --disable-pip-version-check -r requirements.txt
  echo "$want" > "$stamp"
fi
