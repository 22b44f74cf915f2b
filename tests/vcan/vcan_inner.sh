#!/bin/sh
# The part of the vcan run that needs a kernel with CAN: sets up the interface and runs every test
# in the manifest. Runs as PID 1 of user-mode Linux (mode "uml", started through the generated init
# script) or directly on the host (mode "native"). Results go to files in RESULT_DIR, which the host
# side reads: in UML the exit status of this script is lost.
#
# usage: vcan_inner.sh MODE MANIFEST RESULT_DIR
set -u
MODE=$1
MANIFEST=$2
RESULT=$3
IF=${GANTRY_VCAN:-vcan0}
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
export GANTRY_VCAN="$IF"
# Where a test may leave files for a person to look at after the run (host file system).
export GANTRY_VCAN_WORK="$RESULT"
LOG="$RESULT/log"
: > "$LOG"
: > "$RESULT/status"

say() { echo "$*" >> "$LOG"; }
now() { date +%s.%N; }
finish() {
  echo "$1" > "$RESULT/exit"
  sync
  if [ "$MODE" = uml ]; then halt -f || poweroff -f || echo o > /proc/sysrq-trigger; fi
  exit "$1"
}

say "vcan: mode $MODE, kernel $(uname -r), started $(now)"
echo "$(now)" > "$RESULT/started"

if [ "$MODE" = uml ]; then
  mount -t proc proc /proc
  mount -t sysfs sysfs /sys
  # Scratch space of our own on a tmpfs at /run; /tmp stays the host's (hostfs), because the build
  # tree and the work directory may live under it (CI may clone there).
  mount -t tmpfs tmpfs /run 2>/dev/null
  mkdir -p /run/tmp
  export TMPDIR=/run/tmp
  [ -e /dev/null ] || mount -t devtmpfs devtmpfs /dev
  MODDIR=/usr/lib/uml/modules/$(uname -r)/kernel
  # vcan echo=1: local sockets see a frame when it leaves the interface's TX queue, as with real
  # controllers (IFF_ECHO), not before the queue; sch_plug lets the tests hold that queue.
  for m in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko \
           "drivers/net/can/vcan.ko echo=${GANTRY_VCAN_ECHO:-1}" net/sched/sch_plug.ko; do
    # shellcheck disable=SC2086 # "module.ko param=value" splits into file and parameter
    if ! insmod $MODDIR/$m >> "$LOG" 2>&1; then
      say "vcan: FAIL: insmod $MODDIR/$m"
      finish 90
    fi
  done
  ip link set up lo >> "$LOG" 2>&1
  ip link add dev "$IF" type vcan >> "$LOG" 2>&1 || { say "vcan: FAIL: cannot create $IF"; finish 91; }
else
  # Native: the host side checked that vcan can be created; an existing interface is reused.
  modprobe sch_plug 2>/dev/null
  if ! ip link show "$IF" > /dev/null 2>&1; then
    ip link add dev "$IF" type vcan >> "$LOG" 2>&1 || { say "vcan: FAIL: cannot create $IF"; finish 91; }
    CREATED=1
  fi
fi
ip link set up "$IF" >> "$LOG" 2>&1 || { say "vcan: FAIL: cannot bring $IF up"; finish 92; }
say "vcan: $IF is up at $(now)"

overall=0
count=0
while IFS= read -r line || [ -n "$line" ]; do
  case "$line" in ''|'#'*) continue ;; esac
  name=${line%%	*}
  cmd=${line#*	}
  count=$((count + 1))
  say ""
  say "===== $name: $cmd"
  t0=$(now)
  # Each test gets its own shell so that one test's environment cannot leak into the next.
  sh -c "$cmd" >> "$LOG" 2>&1 < /dev/null
  rc=$?
  t1=$(now)
  secs=$(echo "$t1 $t0" | awk '{printf "%.2f", $1 - $2}')
  say "===== $name: exit $rc in ${secs} s"
  echo "$name $rc $secs" >> "$RESULT/status"
  [ "$rc" -eq 0 ] || overall=1
  # Put the interface back as the next test expects it, whatever this one did.
  tc qdisc del dev "$IF" root > /dev/null 2>&1
done < "$MANIFEST"

if [ "$count" -eq 0 ]; then
  say "vcan: FAIL: the manifest $MANIFEST lists no tests"
  overall=1
fi
[ "${CREATED:-0}" = 1 ] && ip link del dev "$IF" > /dev/null 2>&1
say ""
say "vcan: finished $(now), overall exit $overall"
finish "$overall"
