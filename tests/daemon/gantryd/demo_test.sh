#!/usr/bin/env bash
# The README's first command, scripts/demo.sh, on a tree that is built already: it must end 0,
# plan the job, run it to its last setpoint on the simulated drives, and write the trace (CSV of every cycle
# of job 1) and its plot.
set -euo pipefail
src="$1"
build="$2"
out="$3"
rm -rf "$out"
mkdir -p "$out"
fail() { echo "FAIL: $*" >&2; exit 1; }
GANTRY_DEMO_SKIP_BUILD=1 GANTRY_BUILD_DIR="$build" GANTRY_DEMO_OUT="$out" \
  bash "$src/scripts/demo.sh" > "$out/demo.log" 2>&1 || { tail -40 "$out/demo.log"; fail "demo.sh exited $?"; }
grep -q "job 1: last setpoint on the bus" "$out/demo.log" || fail "the job did not run to its end: $(tail -20 "$out/demo.log")"
head -n 1 "$out/run.csv" | grep -q "job 1," || fail "run.csv is not job 1's trace: $(head -n 3 "$out/run.csv")"
rows=$(grep -vc '^#' "$out/run.csv")
[ "$rows" -gt 1000 ] || fail "run.csv holds $rows lines, expected the whole job (thousands of cycles)"
[ -s "$out/run.png" ] || fail "run.png missing or empty"
[ "$(head -c 4 "$out/run.png" | od -An -tx1 | tr -d ' ')" = "89504e47" ] || fail "run.png is not a PNG"
echo "demo: job 1 ran to its end, $rows trace lines, run.png written"
