#!/bin/sh
# gantry-sim on a real (virtual) CAN interface: boot-up frames, an SDO answered, heartbeats that the
# control socket switches off, a setpoint taken over at a SYNC, and SIGTERM writing the record and
# exiting 0. Frames are typed with cansend and watched with candump, so nothing of the project's
# master is involved.
#
# usage: sim_vcan_test.sh GANTRY_SIM_BINARY      (interface: $GANTRY_VCAN, default vcan0)
set -u
SIM=$1
IF=${GANTRY_VCAN:-vcan0}
OUT=$(mktemp -d)
sim_pid=""
dump_pid=""
cleanup() {
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null
  [ -n "$dump_pid" ] && kill "$dump_pid" 2>/dev/null
  rm -rf "$OUT"
}
trap cleanup EXIT
status=0
fail() { echo "FAIL: $*"; status=1; }
count() { grep -c "$1" "$OUT/dump.log"; }
# Sends one control datagram from a bound socket and prints the reply.
control() {
  python3 - "$OUT/ctl.sock" "$OUT/client.sock" "$1" <<'PY'
import socket, sys, os
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
if os.path.exists(sys.argv[2]): os.unlink(sys.argv[2])
s.bind(sys.argv[2]); s.settimeout(5)
s.sendto(sys.argv[3].encode(), sys.argv[1])
print(s.recv(4096).decode())
PY
}

candump -L -r 1048576 "$IF" > "$OUT/dump.log" 2>&1 &
dump_pid=$!
sleep 0.3
# stdin is a FIFO kept open on fd 3, so commands can be typed into it during the run.
mkfifo "$OUT/stdin"
"$SIM" --interface "$IF" --nodes 4,5 --record "$OUT/rec.csv" --control "$OUT/ctl.sock" \
  > "$OUT/sim.log" 2>&1 < "$OUT/stdin" &
sim_pid=$!
exec 3> "$OUT/stdin"
sleep 1
kill -0 "$sim_pid" 2>/dev/null || { echo "FAIL: gantry-sim exited:"; cat "$OUT/sim.log"; exit 1; }

[ "$(count ' 704#00$')" -eq 1 ] || fail "no boot-up frame from node 4"
[ "$(count ' 705#00$')" -eq 1 ] || fail "no boot-up frame from node 5"

cansend "$IF" 604#4000100000000000    # read 0x1000
cansend "$IF" 605#2B17100032000000    # node 5: heartbeat every 50 ms
sleep 0.5
grep -q ' 584#4300100092010200$' "$OUT/dump.log" || fail "node 4 did not answer the 0x1000 upload"
grep -q ' 585#6017100000000000$' "$OUT/dump.log" || fail "node 5 did not confirm 0x1017"
hb=$(count ' 705#7F$')
[ "$hb" -ge 5 ] || fail "node 5 sent $hb heartbeats in 0.5 s (50 ms period)"

reply=$(control "5 heartbeat off")
case "$reply" in ok*) ;; *) fail "control reply: $reply" ;; esac
sleep 0.1
before=$(count ' 705#7F$')
sleep 0.5
after=$(count ' 705#7F$')
[ "$after" -eq "$before" ] || fail "heartbeats went on after 'heartbeat off' ($before -> $after)"
reply=$(control "9 silent on")
case "$reply" in error:*) ;; *) fail "control accepted an unknown node: $reply" ;; esac

# CSP, operational, enable by RPDO1 at SYNCs, then one setpoint: 1000 counts.
cansend "$IF" 604#2F60600008000000
cansend "$IF" 000#0100
for cw in 0600 0700 0F00; do
  cansend "$IF" 204#${cw}00000000
  cansend "$IF" 080#
  sleep 0.05
done
cansend "$IF" 204#0F00E8030000
sleep 0.05
cansend "$IF" 080#
sleep 0.05
cansend "$IF" 080#
sleep 0.2
grep -q ' 184#3712' "$OUT/dump.log" || fail "node 4 never reported operation enabled, CSP (TPDO1 37 12)"

# Commands on stdin: drop node 4's TPDOs; the status reply lands in the simulator's stdout.
echo "4 tpdo off" >&3
echo "status" >&3
sleep 0.3
before=$(count ' 184#')
cansend "$IF" 080#
cansend "$IF" 080#
sleep 0.2
[ "$(count ' 184#')" -eq "$before" ] || fail "node 4 still sent TPDOs after 'tpdo off' on stdin"
[ "$(count ' 185#')" -ge 2 ] || fail "node 5 stopped sending TPDOs too"
grep -q '^node 4: nmt operational, operation enabled' "$OUT/sim.log" ||
  fail "no status reply for node 4 on stdout"
grep -q 'tpdo dropped' "$OUT/sim.log" || fail "status does not show the injected TPDO drop"
exec 3>&-

kill -TERM "$sim_pid"
wait "$sim_pid"
rc=$?
sim_pid=""
[ "$rc" -eq 0 ] || fail "gantry-sim exit status $rc after SIGTERM"
[ -f "$OUT/rec.csv" ] || fail "no record written"
head -n 1 "$OUT/rec.csv" | grep -q '^node,sync,time_ns,target,actual,followed$' || fail "record header"
grep -q '^4,[0-9]*,[0-9]*,1000,[-0-9]*,1$' "$OUT/rec.csv" || fail "setpoint 1000 not recorded"

echo "--- simulator log"; cat "$OUT/sim.log"
echo "--- record"; cat "$OUT/rec.csv"
echo "--- candump: $(wc -l < "$OUT/dump.log") frames"
[ "$status" -eq 0 ] && echo "sim_vcan_test: PASS"
exit "$status"
