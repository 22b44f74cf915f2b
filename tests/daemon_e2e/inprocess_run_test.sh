#!/bin/sh
# gantryd end to end on the in-process bus (no CAN interface): the README's demo job runs on three
# simulated drives; the recorded targets must equal the plan within one count at every cycle and
# the daemon must exit 0. Also the threaded test that the TSan build runs.
#   inprocess_run_test.sh GANTRYD SOURCE_DIR WORK_DIR
set -eu
GANTRYD=$1
SRC=$2
OUT=$3
rm -rf "$OUT" && mkdir -p "$OUT"
"$GANTRYD" --config "$SRC/examples/demo.toml" --job "$SRC/examples/pick-and-place.toml" \
  --exit-when-done --record "$OUT" > "$OUT/gantryd.log" 2>&1 || {
  echo "FAIL: gantryd exited $?"; tail -n 30 "$OUT/gantryd.log"; exit 1; }
/usr/bin/python3 - "$OUT/run.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) > 1000, f"only {len(rows)} cycles recorded"
worst = 0.0
for r in rows:
    for a in "xyz":
        worst = max(worst, abs(float(r[a + "_planned"]) - float(r[a + "_target"])))
# 1000 counts per mm: one count is 0.001 mm.
assert worst <= 0.001 + 1e-9, f"a target differs from the plan by {worst} mm"
last = rows[-1]
print(f"{len(rows)} cycles, largest |planned - target| {worst:.6f} mm, ends at t = {last['t']} s")
PY
grep -q "job 1 done" "$OUT/gantryd.log" || { echo "FAIL: no 'job 1 done' in the log"; exit 1; }
echo PASS
