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
E2E_NAME=e2e_late_drive
. "$(dirname "$0")/e2e_common.sh"

e2e_write_config
grep -q "^boot_retry_ms = [1-9]" "$OUT/gantryd.toml" || fail "the shipped configuration has no boot retries"
e2e_start_candump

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
e2e_submit "$OUT/job.toml" 5
grep -q "completed" "$OUT/submit.log" || fail "the job did not complete"

e2e_stop_daemon
grep -E "not there|booted|ready:" "$OUT/gantryd.log"
echo "PASS"
