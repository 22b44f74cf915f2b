#!/usr/bin/env bash
# The one command that runs every test: installs what is missing, builds, runs ctest (unit tests,
# CLI tests, and the vcan integration tests, natively or inside user-mode Linux).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/setup.sh"
bash "$root/scripts/build.sh"
cd "${GANTRY_BUILD_DIR:-$root/build}"
ctest --output-on-failure -j "$(nproc)" --timeout 900
