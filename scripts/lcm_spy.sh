#!/usr/bin/env bash
# Starts lcm-spy (the real one from the lcm==1.5.3 wheel in .venv; Debian's fails on Java 17) with
# the project's LCM types on its classpath, so AMB_SIGNALS / AMB_COUNTERS decode into their fields
# instead of showing "?? <hash>".
#
#   scripts/lcm_spy.sh [URL] [lcm-spy options...]
#
# URL: default $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0 (LCM's default; docs/live_monitoring.md).
# The types jar ($AMB_BUILD_DIR/lcm/amb_types.jar, default build/lcm/amb_types.jar, the same file
# the CMake target amb_types_jar makes) is made only when it is missing or older than
# host/lcm/types/*.lcm or the wheel's lcm.jar: lcm-gen --java, javac against lcm.jar, jar cf (no
# CMake, no build tree needed). An LCM log can be watched with lcm-logplayer on the same URL.
# Note: listening on udpm joins the multicast group on whatever interface the route to
# 239.0.0.0/8 uses; this script warns when that is not the loopback. docs/live_monitoring.md.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
die() { echo "lcm_spy.sh: $*" >&2; exit 2; }

python="$root/.venv/bin/python"
[ -x "$python" ] || die "no $python: run scripts/setup.sh first"
prefix=$("$python" -c 'import lcm,os;print(os.path.dirname(os.path.dirname(lcm.__file__)))') ||
  die "the venv has no lcm package: run scripts/setup.sh (it installs lcm==1.5.3)"
spy="$prefix/bin/lcm-spy"
lcm_jar="$prefix/share/java/lcm.jar"
jchart_jar="$prefix/share/java/jchart2d-3.2.2.jar"
types_jar="${AMB_BUILD_DIR:-$root/build}/lcm/amb_types.jar"
for f in "$spy" "$lcm_jar" "$jchart_jar"; do
  [ -e "$f" ] || die "the lcm wheel lacks $f: reinstall it (scripts/setup.sh)"
done
command -v java >/dev/null || die "no java on PATH: install a JRE (apt-get install -y default-jre)"

# The jar: made only when missing or stale (the same three steps as the CMake target amb_types_jar).
types=("$root"/host/lcm/types/*.lcm)
stale=""
if [ ! -f "$types_jar" ]; then
  stale="missing"
else
  for f in "${types[@]}" "$lcm_jar"; do
    if [ "$f" -nt "$types_jar" ]; then stale="older than $f"; break; fi
  done
fi
if [ -n "$stale" ]; then
  command -v javac >/dev/null && command -v jar >/dev/null ||
    die "no javac/jar to make $types_jar ($stale): apt-get install -y default-jdk-headless"
  echo "lcm_spy.sh: making $types_jar ($stale)" >&2
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  "$prefix/bin/lcm-gen" --java --jpath "$tmp/java" "${types[@]}" >/dev/null
  mkdir -p "$tmp/classes" "$(dirname "$types_jar")"
  javac -nowarn -encoding UTF-8 -cp "$lcm_jar" -d "$tmp/classes" "$tmp"/java/amb/*.java
  jar cf "$types_jar.$$.tmp" -C "$tmp/classes" .
  mv -f "$types_jar.$$.tmp" "$types_jar"   # a rename: a concurrent start never sees half a jar
  rm -rf "$tmp"
  trap - EXIT
fi

url="${1:-${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0}}"
[ $# -gt 0 ] && shift
case "$url" in
  udpm://*|mpudpm://*)
    group=${url#*://}; group=${group%%:*}; group=${group%%\?*}
    if command -v ip >/dev/null && route=$(ip route get "$group" 2>/dev/null) &&
       ! grep -q " dev lo" <<<"$route"; then
      echo "lcm_spy.sh: warning: multicast to $group leaves through: ${route%%$'\n'*}" >&2
    fi
    ;;
esac

export CLASSPATH="$lcm_jar:$jchart_jar:$types_jar${CLASSPATH:+:$CLASSPATH}"
echo "lcm_spy.sh: lcm-spy on $url with $types_jar" >&2
exec "$spy" --lcm-url "$url" "$@"
