#!/bin/sh
# End to end on vcan: the CANopen master (gantry_e2e_master, over SocketCanBus) boots three
# simulated CiA 402 drives (gantry-sim) and streams a short setpoint sequence; candump listens.
# Passes when the drives recorded exactly the streamed setpoints, in order, at consecutive SYNCs,
# the SYNC counter on the wire has no gap, and candump saw the boot, PDO and heartbeat frames.
#
# usage: e2e_canopen_test.sh MASTER_BINARY SIM_COMMAND...
#   SIM_COMMAND is run with "--record FILE" appended; it must play nodes 1, 2 and 3 on
#   $GANTRY_VCAN and write its setpoint record (CSV) to FILE when it gets SIGTERM.
set -u
MASTER=$1
shift
IF=${GANTRY_VCAN:-vcan0}
# Artifacts (candump log, record, sent targets, logs) stay in the harness's work directory, on the
# host file system, so a failed UML run can be examined afterwards.
if [ -n "${GANTRY_VCAN_WORK:-}" ]; then
  OUT=$GANTRY_VCAN_WORK/e2e_canopen
  rm -rf "$OUT" && mkdir -p "$OUT" || exit 1
  KEEP=1
else
  OUT=$(mktemp -d)
  KEEP=0
fi
# 10 ms cycles: UML's timer is coarse (HZ=100) and the run shares the CPU with the simulator and
# candump; the test is about every setpoint arriving, not about the period.
CYCLES=${GANTRY_E2E_CYCLES:-150}
PERIOD_US=${GANTRY_E2E_PERIOD_US:-10000}
sim_pid=""
dump_pid=""
cleanup() {
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null
  [ -n "$dump_pid" ] && kill "$dump_pid" 2>/dev/null
  [ "$KEEP" = 1 ] || rm -rf "$OUT"
}
trap cleanup EXIT

# -r: a large socket receive buffer, because candump falls behind under UML's coarse scheduling and
# a frame it drops would look like a gap on the wire; -d reports any drop it still suffers.
candump -L -d -r 4194304 "$IF" > "$OUT/candump.log" 2> "$OUT/candump.err" &
dump_pid=$!
# wait_for PATTERN WHAT: until candump has logged PATTERN (it flushes every frame), at most 20 s.
wait_for() {
  i=0
  while ! grep -q "$1" "$OUT/candump.log" 2>/dev/null; do
    i=$((i + 1))
    if [ "$i" -gt 200 ]; then echo "FAIL: $2 (after 20 s)"; cat "$OUT/candump.err"; exit 1; fi
    [ -n "${3:-}" ] && cansend "$IF" "$3"
    sleep 0.1
  done
}
# Under load candump may bind late; a frame it would miss could look like a gap. 7E5 is LSS,
# which nothing in this test uses.
wait_for "$IF 7E5#" "candump never saw the probe frame" "7E5#"
"$@" --record "$OUT/record.csv" > "$OUT/sim.log" 2>&1 &
sim_pid=$!
for node in 1 2 3; do
  wait_for "$IF 70$node#00" "no boot-up frame from simulated node $node; simulator log: $(cat "$OUT/sim.log")"
done

"$MASTER" run --interface "$IF" --nodes 1,2,3 --cycles "$CYCLES" --period-us "$PERIOD_US" \
  --sent "$OUT/sent.csv" 2> "$OUT/master.log"
master_rc=$?
sleep 0.2

kill -TERM "$sim_pid"
wait "$sim_pid"
sim_rc=$?
sim_pid=""
# candump reads its socket in order: once it has logged a last probe, it has logged everything
# before it (under load it can lag the master by many frames).
wait_for "$IF 7E5#FF" "candump never saw the closing probe frame" "7E5#FF"
kill -INT "$dump_pid" 2>/dev/null
wait "$dump_pid" 2>/dev/null
dump_pid=""

echo "--- master log"; cat "$OUT/master.log"
echo "--- simulator log"; tail -n 20 "$OUT/sim.log"
echo "--- candump: $(wc -l < "$OUT/candump.log") frames, first lines:"; head -n 5 "$OUT/candump.log"
status=0
if grep -q DROPCOUNT "$OUT/candump.log"; then
  echo "FAIL: candump itself lost frames:"; grep DROPCOUNT "$OUT/candump.log"; status=1
fi
[ "$master_rc" -eq 0 ] || { echo "FAIL: master exit $master_rc"; status=1; }
[ "$sim_rc" -eq 0 ] || { echo "FAIL: simulator exit $sim_rc"; status=1; }
"$MASTER" check --nodes 1,2,3 --sent "$OUT/sent.csv" --record "$OUT/record.csv" \
  --dump "$OUT/candump.log" || status=1
[ "$KEEP" = 1 ] && echo "artifacts: $OUT"
exit "$status"
