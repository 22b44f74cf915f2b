#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) and runs each for SECONDS (default 20)
# on a scratch copy of its checked-in corpus. Prints executions per target; exits non-zero on any
# crash, leaving the crashing input in build-fuzz/crashes/. A target with a dictionary
# (tests/fuzz/<corpus>.dict) gets it. GANTRY_FUZZ_BUILD_DIR picks another build folder.
#   bash scripts/fuzz.sh [SECONDS]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-20}"
build="${GANTRY_FUZZ_BUILD_DIR:-$root/build-fuzz}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DGANTRY_FUZZERS=ON -DGANTRY_SANITIZE_ADDRESS=ON -DGANTRY_BENCHMARKS=OFF >/dev/null
targets=(job_file_fuzz csv_fuzz canopen_frames_fuzz job_frames_fuzz config_fuzz eds_fuzz)
cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"
mkdir -p "$build/crashes"
status=0
printf '| target | seconds | executions | crashes |\n|---|---|---|---|\n'
for t in "${targets[@]}"; do
  corpus="${t%_fuzz}"
  work="$build/corpus/$corpus"
  mkdir -p "$work"
  cp -n "$root/tests/fuzz/corpus/$corpus/"* "$work/" 2>/dev/null || true
  log="$build/$t.log"
  dict=()
  if [ -f "$root/tests/fuzz/$corpus.dict" ]; then dict=(-dict="$root/tests/fuzz/$corpus.dict"); fi
  if "$build/tests/fuzz/$t" -max_total_time="$seconds" -print_final_stats=1 "${dict[@]}" \
      -artifact_prefix="$build/crashes/$t-" "$work" >"$log" 2>&1; then
    crashes=0
  else
    crashes=1
    status=1
  fi
  execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}')
  printf '| %s | %s | %s | %s |\n' "$t" "$seconds" "${execs:-?}" "$crashes"
  if [ "$crashes" -ne 0 ]; then tail -30 "$log"; fi
done
exit $status
