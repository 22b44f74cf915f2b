#!/bin/sh
# End to end on vcan: gantryd and gantry-sim (three CiA 402 drives) on a real kernel CAN bus.
# Job (a) is typed with the cansend lines of docs/job-protocol.md, job (b) is sent by
# `gantryctl submit`. Passes when: (a) and (b) report DONE completed; the setpoints the drives
# received for (a) equal the plan sampled at the cycle within one count, with no SYNC gap and a
# jerk (finite differences) that is continuous within what the plan's snap allows; DONE reports
# the planned time; STATUS frames appear in candump; `gantryctl trace` fetches job (b)'s trace
# through the control socket, and its targets and actual positions are the drives' record;
# gantryd exits 0 on SIGTERM.
#
# usage: e2e_gantryd_test.sh GANTRYD GANTRYCTL GANTRY_SIM SOURCE_DIR
set -u
E2E_NAME=e2e_gantryd
. "$(dirname "$0")/e2e_common.sh"
PY=/usr/bin/python3
PERIOD_MS=10  # the cycle of e2e_write_config

# The dead-man's time loosened too, for gantryctl jog's refreshes under user-mode Linux's stalls.
e2e_write_config -e 's/^deadman_ms = .*/deadman_ms = 2000/'
e2e_start_candump

"$SIM" --interface "$IF" --nodes 1,2,3 --counts-per-mm 1000,1000,2000 --record "$OUT/sim.csv" \
  > "$OUT/sim.log" 2>&1 &
sim_pid=$!
for node in 1 2 3; do wait_for "$IF 70$node#00" "no boot-up frame from simulated node $node"; done

"$GANTRYD" --config "$OUT/gantryd.toml" --power-on > "$OUT/gantryd.log" 2>&1 &
daemon_pid=$!
# Standstill (state 1) in a STATUS frame: drives booted, configured and enabled.
wait_for "$IF 681#840001" "gantryd never reported Standstill" "" 60

# (a) the documented cansend session, line by line.
$PY - "$SRC/docs/job-protocol.md" > "$OUT/session.sh" <<'PYEOF'
import re, sys
text = open(sys.argv[1]).read()
for block in re.findall(r"```cansend\n(.*?)```", text, re.S):
    for line in block.splitlines():
        if line.startswith("cansend vcan0 "):
            print(line)
PYEOF
[ -s "$OUT/session.sh" ] || fail "no cansend lines found in docs/job-protocol.md"
while read -r line; do
  frame=${line#cansend vcan0 }
  cansend "$IF" "$frame"
  sleep 0.1
done < "$OUT/session.sh"
# DONE (0x85) for job 7, outcome completed (0).
wait_for "$IF 681#850700" "job 7 (the cansend session) never reported DONE completed" "" 90

# (b) gantryctl submit: back from where (a) ended.
cat > "$OUT/back.toml" <<'TOML'
name = "back"
method = "5455"
points = [
  [200.0, 100.0,  0.0],
  [120.0,  60.0, 10.0],
  [ 50.0,  20.0,  5.0],
  [  0.0,   0.0,  0.0],
]
TOML
e2e_submit "$OUT/back.toml" 9
"$GANTRYCTL" status --interface "$IF" > "$OUT/status.log" 2>&1 || fail "gantryctl status failed: $(cat "$OUT/status.log")"
cat "$OUT/status.log"
# The same through the local control socket: the same state, and the socket is mode 0660.
"$GANTRYCTL" status --socket "$OUT/control" > "$OUT/status-socket.log" 2>&1 ||
  fail "gantryctl status --socket failed: $(cat "$OUT/status-socket.log")"
cat "$OUT/status-socket.log"
cmp -s "$OUT/status.log" "$OUT/status-socket.log" || fail "the socket's status differs from the bus's"
[ "$(stat -c %a "$OUT/control")" = 660 ] || fail "control socket mode $(stat -c %a "$OUT/control"), not 660"
# The trace of job (b) through the socket, once its settling cycles are over; checked against
# the drives' record below (e2e_trace_check.py).
give_up=$(($(date +%s) + 30))
while :; do
  "$GANTRYCTL" trace --socket "$OUT/control" --out "$OUT/trace.csv" --timeout 30 > "$OUT/trace.log" 2>&1 ||
    fail "gantryctl trace failed: $(cat "$OUT/trace.log")"
  head -n 1 "$OUT/trace.csv" | grep -q "still running" || break
  [ "$(date +%s)" -gt "$give_up" ] && fail "the trace of job 9 never completed: $(head -n 1 "$OUT/trace.csv")"
  sleep 0.5
done
cat "$OUT/trace.log"

# (c) HOLD and RESUME (issue 14): a job with limits below the machine's, so that it has headroom
# for a hold, held mid-way by gantryctl, at rest on its path (its PROGRESS percent stands still in
# state Held, 8), resumed, and completed.
cat > "$OUT/hold.toml" <<'TOML'
name = "hold"
method = "5455"
points = [
  [  0.0,   0.0,  0.0],
  [ 60.0,  30.0,  5.0],
  [150.0,  80.0, 10.0],
  [250.0, 150.0, 20.0],
  [300.0, 200.0,  0.0],
]
[limits]
velocity = 100
acceleration = 1000
jerk = 1000
TOML
"$GANTRYCTL" submit "$OUT/hold.toml" --interface "$IF" --job-id 11 --timeout 30 \
  > "$OUT/hold-submit.log" 2>&1 &
hold_submit_pid=$!
# PROGRESS (0x83) of job 11 (0x0B) in DiscreteMotion (3): it moves.
wait_for "$IF 681#830B03" "job 11 never reported PROGRESS while moving" "" 30
"$GANTRYCTL" hold --interface "$IF" > "$OUT/hold.log" 2>&1 || fail "gantryctl hold: $(cat "$OUT/hold.log")"
cat "$OUT/hold.log"
wait_for "$IF 681#830B08" "job 11 never reported PROGRESS in state Held" "" 10
sleep 5  # the lead (lead_ms = 2000 here) and the hold ramp (about 1 s), then at rest
"$GANTRYCTL" status --interface "$IF" > "$OUT/held-status.log" 2>&1 || fail "gantryctl status failed"
grep -q "state Held, job 11" "$OUT/held-status.log" || fail "not held: $(cat "$OUT/held-status.log")"
held_percent() { grep -o "681#830B08[0-9A-Fa-f]\{2\}" "$OUT/candump.log" | sort -u; }
before=$(held_percent | tail -1)
sleep 1
[ "$(held_percent | tail -1)" = "$before" ] || fail "job 11 moved on while held ($before, then $(held_percent | tail -1))"
"$GANTRYCTL" resume --interface "$IF" > "$OUT/resume.log" 2>&1 || fail "gantryctl resume: $(cat "$OUT/resume.log")"
cat "$OUT/resume.log"
wait "$hold_submit_pid" || fail "gantryctl submit of the held job exited $?: $(cat "$OUT/hold-submit.log")"
grep -q "completed" "$OUT/hold-submit.log" || fail "the held job did not complete: $(cat "$OUT/hold-submit.log")"
echo "hold and resume: held at ${before#*681#830B08} of the path, completed after RESUME"

# The session's jog lines ran at user-mode Linux's pace, against job 7 still moving: a jog of y
# may have been accepted after it, run out on the dead-man and stayed latched (jog_not_released).
# Let go of it as an operator does: wait for Standstill, then JOG 0.
for _ in $(seq 1 40); do
  "$GANTRYCTL" status --interface "$IF" 2>/dev/null | grep -q '^state Standstill' && break
  sleep 0.25
done
cansend "$IF" 680#50.00.00.00000000.00
sleep 0.3

# (d) JOG (issue 14): gantryctl jog moves x at +20 mm/s for 1 s (JOG every 100 ms, the dead-man's
# refresh; deadman_ms = 2000 here, for user-mode Linux's stalls), then JOG 0: x ramps to rest and
# DONE job 0 says so. The drive's record is checked below: x moved on from where job 11 left it.
"$GANTRYCTL" jog x 20 --for 1 --interface "$IF" --timeout 10 > "$OUT/jog.log" 2>&1 ||
  fail "gantryctl jog exited $?: $(cat "$OUT/jog.log")"
cat "$OUT/jog.log"
grep -q "x at rest (JOG velocity 0)" "$OUT/jog.log" || fail "the jog did not end at rest: $(cat "$OUT/jog.log")"
# Jogging (9) was in STATUS or PROGRESS while it ran.
grep -qi "681#8[34]0009" "$OUT/candump.log" || fail "no STATUS / PROGRESS said Jogging (9)"
# Jog by distance: x back by 25 mm at up to 50 mm/s (JOG_DISTANCE every 100 ms until DONE says
# it is at the target); the drive's record is checked below: it ends exactly 25000 counts back.
"$GANTRYCTL" jog x 50 --distance -25 --interface "$IF" --timeout 10 > "$OUT/jog-distance.log" 2>&1 ||
  fail "gantryctl jog --distance exited $?: $(cat "$OUT/jog-distance.log")"
cat "$OUT/jog-distance.log"
grep -q "x at rest at the target" "$OUT/jog-distance.log" ||
  fail "the jog by distance did not end at its target: $(cat "$OUT/jog-distance.log")"
grep -qi "681#85000060" "$OUT/candump.log" || fail "no DONE with why 6 (at the target) for x"

e2e_stop_daemon
kill -TERM "$sim_pid"
wait "$sim_pid"
sim_pid=""
wait_for "$IF 7E5#FF" "candump never saw the closing probe frame" "7E5#FF"
kill -INT "$dump_pid" 2>/dev/null
wait "$dump_pid" 2>/dev/null
dump_pid=""

# The plan gantryd made for job 7, made again offline: the planner is deterministic.
cat > "$OUT/four-point.toml" <<'TOML'
method = "5455"
points = [
  [  0.0,   0.0,  0.0],
  [ 50.0,  20.0,  5.0],
  [120.0,  60.0, 10.0],
  [200.0, 100.0,  0.0],
]
[limits]
velocity = 225
acceleration = 2400
jerk = 2400
TOML
"$GANTRYCTL" plan --job "$OUT/four-point.toml" --sample-period 0.0$PERIOD_MS --out "$OUT/plan.csv" \
  --summary "$OUT/plan.json" --quiet || fail "gantryctl plan failed"
$PY "$SRC/tests/vcan/e2e_gantryd_check.py" "$OUT" "0.0$PERIOD_MS" || fail "checks failed"
$PY "$SRC/tests/vcan/e2e_trace_check.py" "$OUT" 9 || fail "trace checks failed"
# The jogs in the drive's record: x's targets from the last one at job 11's end (300 mm) on: forward
# by 20 mm/s x (1 s + the ramps and the bus's latency), at rest, then back by exactly 25 mm (to the
# count) at up to 50 mm/s; steps within that velocity x the cycle, at rest at the end.
$PY - "$OUT/sim.csv" "0.0$PERIOD_MS" <<'PYEOF' || fail "jog record check failed"
import csv, sys
period = float(sys.argv[2])
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["node"] == "1"]
# Up to the last target the drive followed: after gantryd's SIGTERM the drives are off and the
# master sends each its own actual position (a few um of settling), which is no jog.
last = max(i for i, r in enumerate(rows) if r["followed"] == "1")
t = [int(r["target"]) for r in rows[: last + 1]]
k = max(i for i, v in enumerate(t) if v == 300000)
run = t[k:]
# The velocity jog ends where x turns back: the highest target, held while the JOG 0, the release
# and the next gantryctl go by.
top = max(run)
i_top = run.index(top)  # where x came to rest: held there until the jog by distance starts
forward, back = run[: i_top + 1], run[i_top:]
moved = (top - run[0]) / 1000.0
step = max(abs(forward[i] - forward[i - 1]) for i in range(1, len(forward))) / 1000.0
print(f"jog: x moved {moved:.3f} mm over {len(forward)} cycles, largest step {step:.4f} mm")
assert 10.0 <= moved <= 80.0, f"x moved {moved} mm"
assert step <= 20.0 * period * 1.01 + 0.002, f"step {step} mm"
assert len(back) > 10 and len(set(back[:10])) == 1, "x not at rest before the jog by distance"
back_step = max(abs(back[i] - back[i - 1]) for i in range(1, len(back))) / 1000.0
print(f"jog by distance: x from {top} to {back[-1]} counts, largest step {back_step:.4f} mm")
assert back[-1] == top - 25000, f"x ended at {back[-1]}, not {top - 25000}"
assert min(back) == back[-1], "x went beyond the target"
assert back_step <= 50.0 * period * 1.01 + 0.002, f"step {back_step} mm"
assert len(set(back[-10:])) == 1, "x not at rest at the end"
PYEOF
echo "PASS"
