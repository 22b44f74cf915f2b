#!/usr/bin/env bash
# The main job, for a newcomer: installs what is missing, builds, and runs gantryd with three
# simulated CiA 402 drives on the in-process bus executing the example pick-and-place job. Writes
# out/run.csv (planned vs executed per cycle) and out/run.png (position and jerk per axis).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/setup.sh"
bash "$root/scripts/build.sh"
build="${GANTRY_BUILD_DIR:-$root/build}"
out="$root/out"
mkdir -p "$out"
echo "== the plan (gantryctl plan) =="
"$build/daemon/gantryctl/gantryctl" plan --job "$root/examples/pick-and-place.toml"
echo
echo "== the four methods on the same job =="
"$build/daemon/gantryctl/gantryctl" plan --job "$root/examples/pick-and-place.toml" --method all
echo
echo "== gantryd + simulated drives running the job =="
"$build/daemon/gantryd" --config "$root/examples/demo.toml" --job "$root/examples/pick-and-place.toml" \
  --exit-when-done --record "$out"
/usr/bin/python3 "$root/scripts/plot_run.py" "$out/run.csv" "$out/run.png"
echo "Wrote $out/run.csv and $out/run.png"
