#!/bin/sh
# gantryd under signals, on the in-process bus with the demo job (5 s of motion):
#   1. SIGHUP and SIGPIPE mid-job neither kill nor stop it: the job completes, exit 0, and the
#      log says SIGHUP reloaded nothing;
#   2. SIGSTOP for 0.6 s with [cycle] max_late_us = 200000: the first cycle after SIGCONT wakes
#      0.6 s late, FAULT cycle_overrun, the job ends in ErrorStop, exit 3.
#   signals_test.sh GANTRYD SOURCE_DIR WORK_DIR
set -u
GANTRYD=$1
SRC=$2
OUT=$3
rm -rf "$OUT" && mkdir -p "$OUT"
# Copies of the demo configuration name the simulated drives' EDS beside them.
cp "$SRC/examples/gantry-sim.eds" "$OUT/"
fail() { echo "FAIL: $*"; tail -n 30 "$OUT/gantryd.log"; exit 1; }

# Starts gantryd on CONFIG with the demo job; returns once its first setpoint is on the bus.
start() {
  "$GANTRYD" --config "$1" --job "$SRC/examples/pick-and-place.toml" --exit-when-done \
    > "$OUT/gantryd.log" 2>&1 &
  PID=$!
  i=0
  until grep -q "first setpoint on the bus" "$OUT/gantryd.log"; do
    i=$((i + 1))
    [ $i -lt 200 ] || fail "the job did not start within 10 s"
    kill -0 $PID 2>/dev/null || fail "gantryd exited before the job started"
    sleep 0.05
  done
}

start "$SRC/examples/demo.toml"
sleep 0.5
kill -HUP $PID || fail "could not send SIGHUP"
sleep 0.3
kill -PIPE $PID || fail "could not send SIGPIPE"
wait $PID
rc=$?
[ $rc -eq 0 ] || fail "gantryd exited $rc after SIGHUP and SIGPIPE (expected 0: the job completes)"
grep -q "SIGHUP: nothing reloaded" "$OUT/gantryd.log" || fail "SIGHUP was not logged"
grep -q "job 1 done" "$OUT/gantryd.log" || fail "the job did not complete"
cp "$OUT/gantryd.log" "$OUT/hup.log"

sed -e 's/^max_late_us = .*/max_late_us = 200000/' "$SRC/examples/demo.toml" > "$OUT/late.toml"
chmod 644 "$OUT/late.toml"
grep -q '^max_late_us = 200000' "$OUT/late.toml" || fail "the configuration sed did not apply"
start "$OUT/late.toml"
sleep 0.5
kill -STOP $PID || fail "could not send SIGSTOP"
sleep 0.6
kill -CONT $PID
wait $PID
rc=$?
[ $rc -eq 3 ] || fail "gantryd exited $rc after a 0.6 s stop (expected 3: ErrorStop)"
grep -q "RT loop woke .* us after its deadline: a fault" "$OUT/gantryd.log" ||
  fail "the late wake-up was not reported"
grep -q "fault: RT loop late" "$OUT/gantryd.log" || fail "no fault for the late wake-up"
echo PASS
