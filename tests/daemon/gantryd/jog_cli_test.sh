#!/bin/bash
# gantryctl jog against gantryd on the in-process bus (no CAN interface), through the local
# control socket: --for ends the jog with JOG 0 (at rest, exit 0); SIGINT does the same; a jog into
# x's soft limit stops there (exit 0, "at the soft limit"); a JOG above the machine velocity is
# refused (exit 1) and says why. The daemon's log must show each end, and gantryd must exit 0.
#   jog_cli_test.sh GANTRYD GANTRYCTL SOURCE_DIR WORK_DIR
set -u
GANTRYD=$1
GANTRYCTL=$2
SRC=$3
OUT=$4
rm -rf "$OUT" && mkdir -p "$OUT"
fail() { echo "FAIL: $*"; tail -n 30 "$OUT/gantryd.log"; [ -n "${pid:-}" ] && kill -TERM "$pid"; exit 1; }

# The demo configuration with its EDS paths made absolute and a control socket.
sed -e "s|^eds = \"|eds = \"$SRC/examples/|" "$SRC/examples/demo.toml" > "$OUT/gantryd.toml"
printf '\n[access]\ncontrol_socket = "%s/control"\n' "$OUT" >> "$OUT/gantryd.toml"
"$GANTRYD" --config "$OUT/gantryd.toml" --power-on > "$OUT/gantryd.log" 2>&1 &
pid=$!
ctl() { "$GANTRYCTL" "$@" --socket "$OUT/control" --timeout 10; }
for _ in $(seq 100); do
  ctl status 2> /dev/null | grep -q "state Standstill" && break
  sleep 0.1
done
ctl status | grep -q "state Standstill" || fail "gantryd never reached Standstill"

ctl jog x 20 --for 1 > "$OUT/for.log" 2>&1 || fail "jog --for exited $?: $(cat "$OUT/for.log")"
grep -q "x at rest (JOG velocity 0)" "$OUT/for.log" || fail "jog --for: $(cat "$OUT/for.log")"

# Started directly (not through ctl: $! must be gantryctl itself, to get the signal).
"$GANTRYCTL" jog y 30 --socket "$OUT/control" --timeout 10 > "$OUT/sigint.log" 2>&1 &
jog_pid=$!
sleep 1
kill -INT "$jog_pid"
wait "$jog_pid" || fail "jog ended by SIGINT exited $?: $(cat "$OUT/sigint.log")"
grep -q "y at rest (JOG velocity 0)" "$OUT/sigint.log" || fail "jog + SIGINT: $(cat "$OUT/sigint.log")"

ctl jog x -100 > "$OUT/limit.log" 2>&1 || fail "jog into the limit exited $?: $(cat "$OUT/limit.log")"
grep -q "x stopped at the soft limit" "$OUT/limit.log" || fail "jog into the limit: $(cat "$OUT/limit.log")"

ctl jog z 300 > "$OUT/fast.log" 2>&1
rc=$?
[ "$rc" -eq 1 ] || fail "a jog above the machine velocity exited $rc: $(cat "$OUT/fast.log")"
grep -q "above_machine_limit" "$OUT/fast.log" || fail "no reason: $(cat "$OUT/fast.log")"

# Where x stopped: just inside min_mm = -10 of examples/demo.toml (the stop that keeps the limit
# begins up to a cycle before the last one that could), never beyond.
at=$(sed -n 's/.*jog 3: axis x stopped at the soft limit at \(-*[0-9.]*\) mm.*/\1/p' "$OUT/gantryd.log")
[ -n "$at" ] || fail "the log does not say where x stopped"
awk -v p="$at" 'BEGIN { exit !(p >= -10.0 && p <= -9.0) }' || fail "x stopped at $at mm"
kill -TERM "$pid"
wait "$pid" || { pid=""; fail "gantryd exited $? on SIGTERM"; }
cat "$OUT/for.log" "$OUT/sigint.log" "$OUT/limit.log" "$OUT/fast.log"
echo PASS
