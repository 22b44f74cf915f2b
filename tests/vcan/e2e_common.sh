#!/bin/sh
# shellcheck disable=SC2034  # the variables set here are for the scripts that source it
# What the gantryd-on-vcan scripts share, sourced after they set E2E_NAME (their work folder's
# name) and with their own arguments still in "$@": GANTRYD GANTRYCTL GANTRY_SIM SOURCE_DIR.
# It sets GANTRYD, GANTRYCTL, SIM, SRC, IF and OUT, kills what the script started when it exits,
# and gives the steps every such run takes: the configuration, candump, gantryd's exit.
GANTRYD=$1
GANTRYCTL=$2
SIM=$3
SRC=$4
IF=${GANTRY_VCAN:-vcan0}
if [ -n "${GANTRY_VCAN_WORK:-}" ]; then
  OUT=$GANTRY_VCAN_WORK/$E2E_NAME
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

# $OUT/gantryd.toml: the shipped configuration on this bus, with a 10 ms cycle and loose
# supervision (seconds of silence before a drive counts as lost), because user-mode Linux's timer
# is coarse and its processes stall for hundreds of ms under load; the tests are about every
# setpoint arriving. Extra sed arguments (-e ...) change more.
e2e_write_config() {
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
      "$@" "$SRC/systemd/gantryd.toml" > "$OUT/gantryd.toml"
  chmod 644 "$OUT/gantryd.toml"
}

# candump of the whole bus into $OUT/candump.log, running once it has seen a probe frame.
e2e_start_candump() {
  candump -L -d -r 4194304 "$IF" > "$OUT/candump.log" 2> "$OUT/candump.err" &
  dump_pid=$!
  wait_for "$IF 7E5#" "candump never saw the probe frame" "7E5#"
}
wait_for() {  # PATTERN WHAT [FRAME to send while waiting] [seconds, default 30]
  give_up=$(($(date +%s) + ${4:-30}))
  while ! grep -q "$1" "$OUT/candump.log" 2>/dev/null; do
    if [ "$(date +%s)" -gt "$give_up" ]; then fail "$2"; fi
    [ -n "${3:-}" ] && cansend "$IF" "$3"
    sleep 0.1
  done
}

# gantryctl submit FILE as job ID over the bus, its output in $OUT/submit.log: exit 0 or fail.
e2e_submit() {  # FILE ID
  "$GANTRYCTL" submit "$1" --interface "$IF" --job-id "$2" --timeout 30 > "$OUT/submit.log" 2>&1
  submit_rc=$?
  cat "$OUT/submit.log"
  [ "$submit_rc" -eq 0 ] || fail "gantryctl submit exited $submit_rc"
}

# SIGTERM to gantryd: it must exit 0.
e2e_stop_daemon() {
  kill -TERM "$daemon_pid"
  wait "$daemon_pid"
  daemon_rc=$?
  daemon_pid=""
  [ "$daemon_rc" -eq 0 ] || fail "gantryd exited $daemon_rc on SIGTERM"
}
