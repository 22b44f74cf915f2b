#!/bin/sh
# gantryd end to end on the in-process bus (no CAN interface): the README's demo job runs on three
# simulated drives; the record must hold every setpoint of the plan (as many as it has, one per
# cycle, none lost or repeated), each target equal to the plan within one count, and the daemon
# must exit 0. Also the threaded test that the TSan build runs.
#   inprocess_run_test.sh GANTRYD SOURCE_DIR WORK_DIR
set -eu
GANTRYD=$1
SRC=$2
OUT=$3
rm -rf "$OUT" && mkdir -p "$OUT"
"$GANTRYD" --config "$SRC/examples/demo.toml" --job "$SRC/examples/pick-and-place.toml" \
  --exit-when-done --record "$OUT" > "$OUT/gantryd.log" 2>&1 || {
  echo "FAIL: gantryd exited $?"; tail -n 30 "$OUT/gantryd.log"; exit 1; }
/usr/bin/python3 - "$OUT/run.csv" "$OUT/gantryd.log" <<'PY'
import csv, math, re, sys
rows = list(csv.DictReader(open(sys.argv[1])))
# How many setpoints the plan has (one per 1 ms cycle from t = 0, the last at the end of the
# move), as the daemon counted them from the plan, and its duration from the planning line.
log = open(sys.argv[2]).read()
m = re.search(r"the plan has (\d+)\)", log)
assert m, "no record line in the log"
expected = int(m.group(1))
duration = float(re.search(r"job 1: planned, ([0-9.]+) s", log).group(1))
assert abs(expected - (math.floor(duration / 0.001 + 1e-9) + 1.5)) <= 1, \
    f"{expected} setpoints do not fit a plan of {duration} s"
assert len(rows) == expected, f"{len(rows)} cycles recorded, the plan has {expected}"
period = 0.001
worst = 0.0
for i, r in enumerate(rows):
    t = float(r["t"])
    if i + 1 < len(rows):
        assert abs(t - i * period) < 1e-9, f"row {i} is at t = {t}: a setpoint lost or repeated"
    else:
        assert abs(t - duration) < 1e-4, f"the last row is at t = {t}, the plan ends at {duration}"
    for a in "xyz":
        worst = max(worst, abs(float(r[a + "_planned"]) - float(r[a + "_target"])))
# 1000 counts per mm: one count is 0.001 mm.
assert worst <= 0.001 + 1e-9, f"a target differs from the plan by {worst} mm"
print(f"{len(rows)} cycles (the plan's {expected}), every one within {worst:.6f} mm of the plan")
PY
grep -q "job 1 done" "$OUT/gantryd.log" || { echo "FAIL: no 'job 1 done' in the log"; exit 1; }
echo PASS
