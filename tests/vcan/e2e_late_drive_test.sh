#!/bin/sh
# Drives that come up late, on vcan: gantry-sim powers node 3 (axis z) 12 s after its start
# (gantryd itself takes seconds to start in user-mode Linux), and gantryd starts at once with the
# shipped configuration (boot retries on). Passes when gantryd stays up, says it waits for node 3
# (STATUS state 10 WaitingForDrives with byte 3 = 0x04 on the bus, "node 3 (axis z): not there"
# in its log, POWER refused drives_missing), boots node 3 when it appears ("node 3 (axis z)
# booted"), powers on (--power-on) and a job then completes; and gantryd exits 0 on SIGTERM.
#
# usage: e2e_late_drive_test.sh GANTRYD GANTRYCTL GANTRY_SIM SOURCE_DIR
set -u
GANTRYD=$1
GANTRYCTL=$2
SIM=$3
SRC=$4
IF=${GANTRY_VCAN:-vcan0}
if [ -n "${GANTRY_VCAN_WORK:-}" ]; then
  OUT=$GANTRY_VCAN_WORK/e2e_late_drive
  rm -rf "$OUT" && mkdir -p "$OUT" || exit 1
else
  OUT=$(mktemp -d)
fi
sim_pid=""
dump_pid=""
daemon_pid=""
cleanup() {
  [ -n "$daemon_pid" ] && kill -KILL "$daemon_pid" 2>/dev/null
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null
  [ -n "$dump_pid" ] && kill "$dump_pid" 2>/dev/null
}
trap cleanup EXIT
fail() {
  echo "FAIL: $1"
  echo "--- gantryd log (last 40 lines)"; tail -n 40 "$OUT/gantryd.log" 2>/dev/null
  exit 1
}

# The shipped configuration on this bus, with the loose timing of e2e_gantryd_test.sh (user-mode
# Linux's coarse timer and stalls): a 10 ms cycle, seconds of silence before a drive counts lost.
sed -e "s/^interface = .*/interface = \"$IF\"/" -e "s/^period_us = .*/period_us = 10000/" \
    -e 's/^overrun_fault_cycles = .*/overrun_fault_cycles = 0/' -e 's/^max_late_us = .*/max_late_us = 0/' \
    -e 's/^lead_ms = .*/lead_ms = 2000/' \
    -e 's/^rt_cpu = .*/rt_cpu = -1/' -e 's/^status_period_ms = .*/status_period_ms = 200/' \
    -e 's/^drive_consumer_ms = .*/drive_consumer_ms = 5000/' \
    -e 's/^drive_producer_ms = .*/drive_producer_ms = 1000/' \
    -e 's/^tpdo_silence_cycles = .*/tpdo_silence_cycles = 300/' \
    -e 's/^following_error_mm = .*/following_error_mm = 50.0/' \
    -e 's/^min_mm = .*/min_mm = -50.0/' \
    -e "s|^control_socket = .*|control_socket = \"$OUT/control\"|" \
    "$SRC/systemd/gantryd.toml" > "$OUT/gantryd.toml"
chmod 644 "$OUT/gantryd.toml"
grep -q "^boot_retry_ms = [1-9]" "$OUT/gantryd.toml" || fail "the shipped configuration has no boot retries"

candump -L -d -r 4194304 "$IF" > "$OUT/candump.log" 2> "$OUT/candump.err" &
dump_pid=$!
wait_for() {  # PATTERN WHAT [FRAME to send while waiting] [seconds, default 30]
  give_up=$(($(date +%s) + ${4:-30}))
  while ! grep -q "$1" "$OUT/candump.log" 2>/dev/null; do
    if [ "$(date +%s)" -gt "$give_up" ]; then fail "$2"; fi
    [ -n "${3:-}" ] && cansend "$IF" "$3"
    sleep 0.1
  done
}
wait_for "$IF 7E5#" "candump never saw the probe frame" "7E5#"

"$SIM" --interface "$IF" --nodes 1,2,3 --counts-per-mm 1000,1000,2000 --late 3:12 \
  > "$OUT/sim.log" 2>&1 &
sim_pid=$!
for node in 1 2; do wait_for "$IF 70$node#00" "no boot-up frame from simulated node $node"; done
grep -q "$IF 703#00" "$OUT/candump.log" && fail "node 3 sent its boot-up before its time"

"$GANTRYD" --config "$OUT/gantryd.toml" --power-on > "$OUT/gantryd.log" 2>&1 &
daemon_pid=$!
# STATUS: job 0, state 10 (0x0A) WaitingForDrives, byte 3 = 0x04 (axis z).
wait_for "$IF 681#84000A04" "gantryd never reported WaitingForDrives for axis z" "" 30
kill -0 "$daemon_pid" 2>/dev/null || fail "gantryd exited while node 3 was missing"
# STATUS says WaitingForDrives as soon as nodes 1 and 2 are booted, while node 3's first boot
# still waits for its SDO timeout: the log line comes when that timeout expires.
give_up=$(($(date +%s) + 10))
until grep -q "node 3 (axis z): not there (SDO timeout at 0x1000:00)" "$OUT/gantryd.log"; do
  [ "$(date +%s)" -gt "$give_up" ] && fail "the log does not say node 3 is not there"
  sleep 0.1
done
# POWER on from the bus while node 3 is missing: REJECTED (0x81), command 0x46, drives_missing
# (0x32), field FF, index 0x0004.
if ! grep -q "$IF 681#840001" "$OUT/candump.log"; then
  cansend "$IF" 680#46.01
  wait_for "$IF 681#81004632FF0400" "POWER was not refused with drives_missing" "" 10
fi

# Node 3 is powered 12 s after the sim started: booted on its boot-up, then powered on.
wait_for "$IF 703#00" "node 3 never sent its boot-up" "" 30
wait_for "$IF 681#840001" "gantryd never reported Standstill after node 3 came up" "" 60
grep -q "node 3 (axis z) booted" "$OUT/gantryd.log" || fail "the log does not say node 3 booted"

cat > "$OUT/job.toml" <<'TOML'
name = "after the late drive"
method = "5455"
points = [
  [  0.0,  0.0, 0.0],
  [ 40.0, 20.0, 5.0],
  [ 80.0, 40.0, 0.0],
  [120.0, 20.0, 5.0],
]
TOML
"$GANTRYCTL" submit "$OUT/job.toml" --interface "$IF" --job-id 5 --timeout 30 > "$OUT/submit.log" 2>&1
submit_rc=$?
cat "$OUT/submit.log"
[ "$submit_rc" -eq 0 ] || fail "gantryctl submit exited $submit_rc"
grep -q "completed" "$OUT/submit.log" || fail "the job did not complete"

kill -TERM "$daemon_pid"
wait "$daemon_pid"
daemon_rc=$?
daemon_pid=""
[ "$daemon_rc" -eq 0 ] || fail "gantryd exited $daemon_rc on SIGTERM"
grep -E "not there|booted|ready:" "$OUT/gantryd.log"
echo "PASS"
