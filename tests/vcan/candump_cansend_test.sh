#!/bin/sh
# Frames typed with cansend cross the interface and candump sees each of them, byte for byte: the
# kernel path the job protocol's cansend examples rely on.
set -u
IF=${GANTRY_VCAN:-vcan0}
OUT=$(mktemp -d)
dump_pid=""
trap '[ -n "$dump_pid" ] && kill "$dump_pid" 2>/dev/null; rm -rf "$OUT"' EXIT

# -L: log format "(time) vcan0 123#DEADBEEF", flushed frame by frame.
timeout 60 candump -L "$IF" > "$OUT/dump" 2> "$OUT/err" &
dump_pid=$!

# probe FRAME: sends FRAME until candump has logged it (at most 20 s). candump may bind late under
# load; and once it logged a probe, it logged everything sent before it.
probe() {
  i=0
  until grep -q "$IF $1\$" "$OUT/dump" 2>/dev/null; do
    i=$((i + 1))
    if [ "$i" -gt 200 ]; then
      echo "FAIL: candump did not log the probe $1 within 20 s"
      cat "$OUT/dump" "$OUT/err"
      exit 1
    fi
    cansend "$IF" "$1" || { echo "FAIL: cansend $IF $1"; exit 1; }
    sleep 0.1
  done
}

probe 7E5#
for frame in 123#DEADBEEF 080# 7FF#R 601#2B17100A00000000; do
  cansend "$IF" "$frame" || { echo "FAIL: cansend $IF $frame"; exit 1; }
done
probe 7E5#FF

status=0
for want in 123#DEADBEEF 080# 7FF#R 601#2B17100A00000000; do
  n=$(grep -c "$IF $want\$" "$OUT/dump")
  if [ "$n" -eq 1 ]; then
    echo "ok: $IF $want"
  else
    echo "FAIL: candump showed '$IF $want' $n times, expected once"
    status=1
  fi
done
[ "$status" -eq 0 ] || cat "$OUT/dump"
exit "$status"
