#!/usr/bin/env bash
# The main job, for a newcomer: installs what is missing, builds, and runs gantryd with three
# simulated CiA 402 drives on the in-process bus executing the example pick-and-place job, and
# fetches the job's trace through gantryd's control socket (gantryctl trace, docs/trace.md):
# out/run.csv (commanded vs actual per cycle) and out/run.png (position and following error per
# axis).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
# GANTRY_DEMO_SKIP_BUILD=1 runs it on a tree built already (the test gantry_demo does so, with
# GANTRY_BUILD_DIR and GANTRY_DEMO_OUT), so that what the README promises is tested.
if [ "${GANTRY_DEMO_SKIP_BUILD:-0}" != 1 ]; then
  bash "$root/scripts/setup.sh"
  bash "$root/scripts/build.sh"
fi
build="${GANTRY_BUILD_DIR:-$root/build}"
out="${GANTRY_DEMO_OUT:-$root/out}"
mkdir -p "$out"
echo "== the plan (gantryctl plan) =="
"$build/daemon/gantryctl/gantryctl" plan --job "$root/examples/pick-and-place.toml"
echo
echo "== the four methods on the same job =="
"$build/daemon/gantryctl/gantryctl" plan --job "$root/examples/pick-and-place.toml" --method all
echo
echo "== gantryd + simulated drives running the job =="
# The demo's configuration with a control socket in out/ (gantryctl trace reads through it).
sock="$out/gantryd.sock"
{
  cat "$root/examples/demo.toml"
  printf '\n[access]\ncontrol_socket = "%s"\ncontrol_group = "%s"\n' "$sock" "$(id -gn)"
} > "$out/demo.toml"
chmod 644 "$out/demo.toml"
# Its drives' EDS goes with it: the configuration names it relative to its own folder.
cp "$root/examples/gantry-sim.eds" "$out/gantry-sim.eds"
"$build/daemon/gantryd" --config "$out/demo.toml" --job "$root/examples/pick-and-place.toml" &
daemon=$!
trap 'kill -TERM "$daemon" 2>/dev/null || true' EXIT
# The trace is complete once the job and its settling cycles are over.
give_up=$(($(date +%s) + 120))
while :; do
  if [ -S "$sock" ] && "$build/daemon/gantryctl/gantryctl" trace --socket "$sock" \
      --out "$out/run.csv" > /dev/null 2>&1 &&
      head -n 1 "$out/run.csv" | grep -q "job 1," &&
      ! head -n 1 "$out/run.csv" | grep -q "still running"; then
    break
  fi
  kill -0 "$daemon" 2>/dev/null || { echo "gantryd ended before the job did" >&2; exit 1; }
  [ "$(date +%s)" -gt "$give_up" ] && { echo "the job did not end within 120 s" >&2; exit 1; }
  sleep 0.5
done
echo "== the job's trace (gantryctl trace) =="
"$build/daemon/gantryctl/gantryctl" trace --socket "$sock" --out "$out/run.csv" --plot "$out/run.png"
kill -TERM "$daemon"
wait "$daemon"
trap - EXIT
echo "Wrote $out/run.csv and $out/run.png"
