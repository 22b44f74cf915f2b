#!/bin/sh
# [cycle] require_realtime: with it, a CPU the RT thread cannot be pinned to (rt_cpu = 1023) makes
# gantryd refuse to start, exit 4, naming the cause, before it touches the bus; without it the
# same configuration runs (a warning) and stops cleanly on SIGTERM.
#   require_realtime_test.sh GANTRYD SOURCE_DIR WORK_DIR
set -u
GANTRYD=$1
SRC=$2
OUT=$3
rm -rf "$OUT" && mkdir -p "$OUT"
# Copies of the demo configuration name the simulated drives' EDS beside them.
cp "$SRC/examples/gantry-sim.eds" "$OUT/"
fail() { echo "FAIL: $*"; tail -n 20 "$OUT/gantryd.log"; exit 1; }

sed -e 's/^require_realtime = .*/require_realtime = true/' -e 's/^rt_cpu = .*/rt_cpu = 1023/' \
  "$SRC/examples/demo.toml" > "$OUT/required.toml"
sed -e 's/^require_realtime = .*/require_realtime = false/' -e 's/^rt_cpu = .*/rt_cpu = 1023/' \
  "$SRC/examples/demo.toml" > "$OUT/optional.toml"
chmod 644 "$OUT/required.toml" "$OUT/optional.toml"
grep -q '^rt_cpu = 1023' "$OUT/required.toml" || fail "the configuration sed did not apply"

"$GANTRYD" --config "$OUT/required.toml" > "$OUT/gantryd.log" 2>&1
rc=$?
[ $rc -eq 4 ] || fail "gantryd exited $rc with require_realtime and no CPU 1023 (expected 4)"
grep -q "refusing to start: \[cycle\] require_realtime = true, but .*CPU 1023" "$OUT/gantryd.log" ||
  fail "the refusal does not name the cause"
grep -q "in-process bus\|boot done" "$OUT/gantryd.log" && fail "the bus was opened before refusing"

"$GANTRYD" --config "$OUT/optional.toml" > "$OUT/gantryd.log" 2>&1 &
pid=$!
i=0
until grep -q "ready" "$OUT/gantryd.log"; do
  i=$((i + 1))
  [ $i -lt 200 ] || { kill $pid; fail "gantryd without require_realtime did not get ready"; }
  sleep 0.05
done
grep -q "CPU 1023" "$OUT/gantryd.log" || fail "the refused affinity was not reported"
kill -TERM $pid
wait $pid
rc=$?
[ $rc -eq 0 ] || fail "gantryd exited $rc on SIGTERM (expected 0)"
echo PASS
