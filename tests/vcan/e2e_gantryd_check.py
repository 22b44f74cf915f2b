#!/usr/bin/env python3
"""Checks of the gantryd end-to-end run on vcan (see e2e_gantryd_test.sh): the drives' records
against the offline plan, SYNC continuity, jerk continuity, DONE time, STATUS frames."""
import csv
import json
import sys

out = sys.argv[1]
COUNTS = [1000.0, -1000.0, 2000.0]  # counts per mm and sign of x, y, z in systemd/gantryd.toml
PERIOD = float(sys.argv[2]) if len(sys.argv) > 2 else 0.01
failures = []

plan = list(csv.DictReader(open(f"{out}/plan.csv")))
summary = json.load(open(f"{out}/plan.json"))
records = {1: [], 2: [], 3: []}
for r in csv.DictReader(open(f"{out}/sim.csv")):
    records[int(r["node"])].append(r)

for axis, name in enumerate("xyz"):
    rec = records[axis + 1]
    want = [round(float(p[f"{name}_p"]) * COUNTS[axis]) for p in plan]
    targets = [int(r["target"]) for r in rec]
    # The job's setpoints are a contiguous run of the record; find where it starts.
    start = None
    for o in range(0, len(targets) - len(want) + 1):
        if all(abs(targets[o + i] - want[i]) <= 1 for i in range(len(want))):
            start = o
            break
    if start is None:
        failures.append(f"axis {name}: the planned setpoints ({len(want)}) are not in the record "
                        f"({len(targets)} entries) within one count")
        continue
    run = rec[start:start + len(want)]
    syncs = [int(r["sync"]) for r in run]
    gaps = [i for i in range(1, len(syncs)) if syncs[i] != syncs[i - 1] + 1]
    if gaps:
        failures.append(f"axis {name}: SYNC gaps at setpoints {gaps[:5]}")
    if not all(r["followed"] in ("1", "true") for r in run):
        failures.append(f"axis {name}: some setpoints arrived while the drive was not following")
    # Jerk of the received stream over a 10-cycle stencil, and how much it may change per cycle:
    # the plan's snap times the period, plus the quantisation of four targets to counts.
    H = 10
    mm = [t / COUNTS[axis] for t in targets[start:start + len(want)]]
    jerk = [(mm[k + 3 * H] - 3 * mm[k + 2 * H] + 3 * mm[k + H] - mm[k]) / (H * PERIOD) ** 3
            for k in range(len(mm) - 3 * H - 1)]
    pj = [float(p[f"{name}_j"]) for p in plan]
    snap = max(abs(pj[i] - pj[i - 1]) / PERIOD for i in range(1, len(pj) - 1))
    allowed = snap * PERIOD + 8.0 / abs(COUNTS[axis]) / (H * PERIOD) ** 3
    worst = max(abs(jerk[k] - jerk[k - 1]) for k in range(1, len(jerk)))
    if worst > allowed:
        failures.append(f"axis {name}: received jerk jumps by {worst:.1f} mm/s^3 in one cycle "
                        f"(allowed {allowed:.1f})")
    print(f"axis {name}: {len(want)} setpoints match from record entry {start}; SYNC continuous; "
          f"jerk step max {worst:.1f} <= {allowed:.1f} mm/s^3")

frames = [l.split()[2] for l in open(f"{out}/candump.log") if len(l.split()) >= 3]
status = [f for f in frames if f.upper().startswith("681#84")]
done = [f for f in frames if f.upper().startswith("681#8507")]
if len(status) < 3:
    failures.append(f"only {len(status)} STATUS frames in candump")
if not done:
    failures.append("no DONE frame for job 7 in candump")
else:
    elapsed_ms = int.from_bytes(bytes.fromhex(done[0][4:].split("#")[-1][8:16]), "little")
    total_ms = summary["total_time"] * 1000.0
    if abs(elapsed_ms - total_ms) > 2 * PERIOD * 1000 + 1:
        failures.append(f"DONE after {elapsed_ms} ms, planned {total_ms:.1f} ms")
    print(f"DONE after {elapsed_ms} ms; planned {total_ms:.1f} ms; {len(status)} STATUS frames")
if "completed" not in open(f"{out}/submit.log").read():
    failures.append("gantryctl submit did not report completed")

for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)
