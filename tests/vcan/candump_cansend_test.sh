#!/bin/sh
# Frames typed with cansend cross the interface and candump sees each of them, byte for byte: the
# kernel path the job protocol's cansend examples rely on.
set -u
IF=${GANTRY_VCAN:-vcan0}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

# -L: log format "(time) vcan0 123#DEADBEEF"; -n 4: exit after four frames.
timeout 10 candump -L -n 4 "$IF" > "$OUT/dump" 2> "$OUT/err" &
DUMP=$!
# candump needs a moment to bind before the first frame goes out.
for _ in 1 2 3 4 5 6 7 8 9 10; do
  [ -s "$OUT/err" ] && break
  grep -q "$IF" /proc/net/can/rcvlist_all 2>/dev/null && break
  sleep 0.1
done
sleep 0.2

cansend "$IF" 123#DEADBEEF || { echo "cansend failed"; exit 1; }
cansend "$IF" 080#
cansend "$IF" 7FF#R
cansend "$IF" 601#2B17100A00000000

if ! wait "$DUMP"; then
  echo "FAIL: candump did not see four frames within 10 s"
  cat "$OUT/dump" "$OUT/err"
  exit 1
fi

status=0
for want in "$IF 123#DEADBEEF" "$IF 080#" "$IF 7FF#R" "$IF 601#2B17100A00000000"; do
  if grep -qF "$want" "$OUT/dump"; then
    echo "ok: $want"
  else
    echo "FAIL: candump did not show '$want'"
    status=1
  fi
done
[ "$status" -eq 0 ] || cat "$OUT/dump"
exit "$status"
