#!/usr/bin/env bash
# The one command that runs every test: installs what is missing, then
#   1. ASan + UBSan build: every unit and in-process integration test;
#   2. TSan build: the threaded tests (the daemon on the in-process bus, the in-process CAN bus);
#   3. libFuzzer: each target briefly on its checked-in corpus (scripts/fuzz.sh);
#   4. the normal build: every test, the vcan integration tests included (natively, or inside
#      user-mode Linux where the kernel has no CAN), and the Debian package (tests/package:
#      cpack, lintian without errors or warnings, dpkg -i / upgrade / -r / -P in a mount
#      namespace, the manual pages against --help).
# GANTRY_QUICK=1 runs step 4 only.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
jobs="$(nproc)"
bash "$root/scripts/setup.sh"

if [ "${GANTRY_QUICK:-0}" != 1 ]; then
  echo "== 1/4 AddressSanitizer + UndefinedBehaviorSanitizer =="
  GANTRY_BUILD_DIR="$root/build-asan" bash "$root/scripts/build.sh" \
    -DGANTRY_SANITIZE_ADDRESS=ON -DGANTRY_BENCHMARKS=OFF
  (cd "$root/build-asan" && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --output-on-failure -j "$jobs" --timeout 900 -LE 'vcan|package')

  echo "== 2/4 ThreadSanitizer (threaded tests) =="
  cmake -S "$root" -B "$root/build-tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DGANTRY_SANITIZE_THREAD=ON -DGANTRY_BENCHMARKS=OFF >/dev/null
  cmake --build "$root/build-tsan" -j "$jobs" --target gantryd can_inprocess_bus_test cycle_loop_test \
    fault_test windowed_test
  (cd "$root/build-tsan" && TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
    GANTRY_WINDOWED_CASES=8 ctest --output-on-failure --timeout 900 \
    -R 'gantryd_inprocess_run|InProcess|CycleLoop|Faults|ThreadPool|Windowed\.Threaded|Windowed\.RandomLong')

  echo "== 3/4 libFuzzer, briefly =="
  bash "$root/scripts/fuzz.sh" "${GANTRY_FUZZ_SECONDS:-10}"
fi

echo "== 4/4 every test, normal build =="
bash "$root/scripts/build.sh"
cd "${GANTRY_BUILD_DIR:-$root/build}"
ctest --output-on-failure -j "$jobs" --timeout 900
