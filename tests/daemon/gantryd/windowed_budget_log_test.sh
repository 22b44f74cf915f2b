#!/bin/sh
# gantryd's [planning] windowed_budget reaches a job file without its own and its planning line
# says so: examples/pick-and-place.toml (5455, kAuto plans it both ways) under a budget of 10
# plans with fewer evaluations than converged (76) and logs "windowed budget 10, budget
# exhausted"; the job then runs to its end on the in-process bus.
#   windowed_budget_log_test.sh GANTRYD SOURCE_DIR WORK_DIR
set -eu
GANTRYD=$1
SRC=$2
OUT=$3
rm -rf "$OUT" && mkdir -p "$OUT"
# The demo's configuration with the budget; its EDS paths made absolute for the copy.
sed "s|^eds = \"|eds = \"$SRC/examples/|" "$SRC/examples/demo.toml" > "$OUT/gantryd.toml"
printf '\n[planning]\nwindowed_budget = 10\n' >> "$OUT/gantryd.toml"
"$GANTRYD" --config "$OUT/gantryd.toml" --job "$SRC/examples/pick-and-place.toml" \
  --exit-when-done > "$OUT/gantryd.log" 2>&1 || {
  echo "FAIL: gantryd exited $?"; tail -n 30 "$OUT/gantryd.log"; exit 1; }
line=$(grep "job 1: planned" "$OUT/gantryd.log") || { echo "FAIL: no planning line"; exit 1; }
echo "$line"
echo "$line" | grep -q ", windowed budget 10, budget exhausted" || {
  echo "FAIL: the planning line does not give the budget and its exhaustion"; exit 1; }
evaluations=$(echo "$line" | sed -n 's/.* \([0-9]*\) evaluations.*/\1/p')
[ "$evaluations" -lt 76 ] || { echo "FAIL: $evaluations evaluations, converged takes 76"; exit 1; }
grep -q "job 1 done" "$OUT/gantryd.log" || { echo "FAIL: no 'job 1 done' in the log"; exit 1; }
echo PASS
