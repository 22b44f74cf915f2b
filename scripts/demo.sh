#!/usr/bin/env bash
# The main job, for a newcomer: installs what is missing, builds, and plans the example
# pick-and-place job time-optimally with the paper's limits, printing its summary.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/setup.sh"
bash "$root/scripts/build.sh"
build="${GANTRY_BUILD_DIR:-$root/build}"
out="$root/out"
mkdir -p "$out"
"$build/daemon/gantryctl/gantryctl" plan --job "$root/examples/pick-and-place.toml" \
  --sample-period 0.001 --out "$out/pick-and-place.csv" --summary "$out/pick-and-place.json"
echo
echo "Comparison of the four methods on the same job:"
"$build/daemon/gantryctl/gantryctl" plan --job "$root/examples/pick-and-place.toml" --method all
echo
echo "Wrote $out/pick-and-place.csv (sampled at 1 ms) and $out/pick-and-place.json"
