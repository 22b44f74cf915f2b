#!/bin/bash
# Process-level faults on vcan: gantryd and gantry-sim (three CiA 402 drives) as separate
# processes on a kernel CAN bus, each fault injected while a job moves, each with the reaction it
# must cause. In order, on one bus:
#   1. SIGTERM to gantryd: controlled stop, drives disabled, READY=1 then STOPPING=1 on
#      NOTIFY_SOCKET, DONE "aborted" for the job, exit 0.
#   2. SIGKILL of gantryd: every drive quick-stops by itself when the master's heartbeat stops
#      (0x1016 consumer time, 0x6007 = quick stop; EMCY 0x8130). gantryd started again as systemd
#      would (no --power-on) comes up Disabled and moves nothing; a job is refused (wrong_state)
#      until `gantryctl reset` and `gantryctl power on`, then one completes.
#   2b. SIGSTOP of gantryd for 4.5 s, longer than the drives' consumer time: the drives
#      quick-stop by themselves; after SIGCONT gantryd's first cycle wakes 4.5 s late: FAULT
#      cycle_overrun (beyond max_late_us), DONE "faulted"; RESET and POWER on, then a job
#      completes from where the drives stopped.
#   3. gantry-sim killed and started again (the drives reboot: boot-up frames): ErrorStop with a
#      FAULT frame naming the cause, DONE "faulted"; `gantryctl reset` boots and configures the
#      drives again but does not enable them: their new positions are not where they were last
#      known (FAULT implausible_position); a second `gantryctl reset`, `gantryctl power on`, then
#      a job completes.
#   4. A job under a cangen flood (ids 0x6F5 and 0x001, no gap), and a job during which the
#      interface's TX queue is held for 0.2 s (a plug qdisc: a bus that takes no frames, as a real
#      one does under a flood of higher-priority ids): gantryd stays up, logs what its socket
#      could not send, and the job completes.
# Throughout: the setpoints the drives followed never step by more than v_max x cycle, never change
# speed by more than a_max x cycle^2, and every enable starts from where the drive stands.
# e2e_faults_check.py reads the drives' records, candump, the markers
# written here and the notify messages, checks the time bounds and prints the reaction times.
#
# usage: e2e_faults_test.sh GANTRYD GANTRYCTL GANTRY_SIM SOURCE_DIR
set -u
# The script's own timing matters (a queue held 0.2 s, a SIGSTOP of 4.5 s, the markers), and inside
# user-mode Linux a shell at the normal weight waits for the CPU for a second and more. So it runs
# at nice -10 where that is allowed; what it starts goes back to nice 0 (chrt -R: reset on fork).
# Not SCHED_FIFO: a real-time shell waiting on a process that a busy real-time task starves
# would wait for ever.
if [ -z "${GANTRY_FAULTS_NICE:-}" ] && nice -n -10 chrt -o -R 0 true 2> /dev/null; then
  export GANTRY_FAULTS_NICE=1
  exec nice -n -10 chrt -o -R 0 "$0" "$@"
fi
GANTRYD=$1
GANTRYCTL=$2
SIM=$3
SRC=$4
IF=${GANTRY_VCAN:-vcan0}
HERE=$SRC/tests/vcan
umask 022  # gantryd refuses a configuration that group or others can write
if [ -n "${GANTRY_VCAN_WORK:-}" ]; then
  OUT=$GANTRY_VCAN_WORK/e2e_faults
  rm -rf "$OUT" && mkdir -p "$OUT" || exit 1
else
  OUT=$(mktemp -d) || exit 1
fi
# FIFOs live on a local file system (inside user-mode Linux the work directory is hostfs).
TMP=${TMPDIR:-/tmp}/gantry-vcan-faults-$$
mkdir -p "$TMP" && mkfifo "$TMP/snooze" "$TMP/tx" "$TMP/tc" "$TMP/simA" "$TMP/simB" || exit 1
PY=/usr/bin/python3
PERIOD_MS=10
CONSUMER_MS=3000  # the drives' consumer time for the master's heartbeat (0x1016)
# The drives' heartbeat period: gantryd counts a drive lost after 3 periods, 6 s, longer than user-
# mode Linux is ever off the CPU as a whole (the drives then send nothing either).
PRODUCER_MS=2000
# How long gantryd is stopped (SIGSTOP) in scenario 2b: well beyond the consumer time, so that the
# drives stop by themselves.
STOP_S=4.5
NOTIFY=@gantry-vcan-faults-$$
sim_pid=""
dump_pid=""
daemon_pid=""
notify_pid=""
tx_pid=""
flood_pids=""
tc_pid=""
cleanup() {
  [ -n "$flood_pids" ] && kill $flood_pids 2>/dev/null
  [ -n "$tc_pid" ] && kill "$tc_pid" 2>/dev/null
  [ -n "$daemon_pid" ] && kill -CONT "$daemon_pid" 2>/dev/null &&
    kill -KILL "$daemon_pid" 2>/dev/null
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null
  [ -n "$tx_pid" ] && kill "$tx_pid" 2>/dev/null
  [ -n "$notify_pid" ] && kill "$notify_pid" 2>/dev/null
  [ -n "$dump_pid" ] && kill $dump_pid 2>/dev/null
  tc qdisc del dev "$IF" root > /dev/null 2>&1
  rm -rf "$TMP"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $1"
  for f in "$OUT"/gantryd*.log; do
    [ -f "$f" ] || continue
    echo "--- $f (last 30 lines)"
    tail -n 30 "$f"
  done
  exit 1
}

# Inside user-mode Linux a process start costs from a few tenths of a second to seconds of the one
# CPU that gantryd and the simulated drives share. So this script starts as few as it can: frames
# go out through one canplayer reading a FIFO, the waits read a candump log line by line from an
# open descriptor, sleeping is a read with a timeout, markers come from EPOCHREALTIME, files are
# written and read with builtins; gantryctl runs only where its own behaviour is the point.
exec 6<> "$TMP/snooze"
snooze() { read -r -t "$1" -u 6 _; }
# Markers: what the test did when, CLOCK_REALTIME in microseconds (the clock of candump's stamps).
mark() { echo "$1 ${EPOCHREALTIME/./}" >> "$OUT/markers"; }
send() { echo "(0.000000) $IF $1" >&7; }  # one frame, e.g. 680#44, through canplayer
# watch.log: replies (0x681), probes (0x7E5), the drives' boot-up and heartbeats (0x701-0x703) and
# EMCY (0x081-0x083), read into WATCH as they come.
WATCH=()
partial=""
poll_watch() {
  local line=""
  while IFS= read -r -u 5 line; do
    WATCH+=("$partial$line")
    partial=""
  done
  partial+=$line  # a line candump has not finished writing
}
now_watch() { poll_watch; W0=${#WATCH[@]}; }  # W0: where "from now on" starts
# wait_watch PATTERN FROM WHAT SECONDS [FRAME to send while waiting]: until a line of watch.log at
# index FROM or later matches PATTERN; the line is left in FOUND, its index in FOUND_AT.
wait_watch() {
  local give_up=$((SECONDS + $4)) i=$2
  while :; do
    poll_watch
    while [ "$i" -lt "${#WATCH[@]}" ]; do
      if [[ ${WATCH[$i]} == *"$1"* ]]; then
        FOUND=${WATCH[$i]}
        FOUND_AT=$i
        return 0
      fi
      i=$((i + 1))
    done
    [ "$SECONDS" -gt "$give_up" ] && fail "$3 (waited $4 s)"
    [ -n "${5:-}" ] && send "$5"
    snooze 0.2
  done
}
# wait_notify N TEXT SECONDS: until the notify file holds N messages containing TEXT.
wait_notify() {
  local give_up=$((SECONDS + $3)) c line
  while :; do
    c=0
    if [ -f "$OUT/notify.log" ]; then
      while IFS= read -r line; do [[ $line == *"$2"* ]] && c=$((c + 1)); done < "$OUT/notify.log"
    fi
    [ "$c" -ge "$1" ] && return 0
    [ "$SECONDS" -gt "$give_up" ] && fail "no $2 number $1 on NOTIFY_SOCKET (waited $3 s)"
    snooze 0.25
  done
}
# wait_exit PID SECONDS WHAT: until the child PID has exited (a zombie not reaped yet counts).
wait_exit() {
  local give_up=$((SECONDS + $2)) st
  while :; do
    st=""
    [ -r "/proc/$1/stat" ] && read -r _ _ st _ < "/proc/$1/stat"
    { [ -z "$st" ] || [ "$st" = Z ]; } && return 0
    [ "$SECONDS" -gt "$give_up" ] && fail "$3 (waited $2 s)"
    snooze 0.1
  done
}
slurp() { IFS= read -r -d '' "$1" < "$2" || true; }  # VAR FILE: the whole file
cfg="" dump="" log="" tclog=""                        # set by slurp
# wait_tc N TEXT WHAT: until tc.log holds N lines containing TEXT.
wait_tc() {
  local give_up=$((SECONDS + 30)) c line
  while :; do
    c=0
    while IFS= read -r line; do [[ $line == *"$2"* ]] && c=$((c + 1)); done < "$OUT/tc.log"
    [ "$c" -ge "$1" ] && return 0
    [ "$SECONDS" -gt "$give_up" ] && fail "$3 (waited 30 s)"
    snooze 0.05
  done
}

# le VAR VALUE BYTES: VALUE as little-endian hex (two's complement for negative values).
le() {
  local _v=$2 _i _o=""
  for ((_i = 0; _i < $3; _i++)); do printf -v _o '%s%02X' "$_o" $(((_v >> (8 * _i)) & 0xFF)); done
  printf -v "$1" '%s' "$_o"
}
# submit_frames ID VMAX POINT...: a 5455 job as the frames of docs/job-protocol.md, sent at once:
# BEGIN with "start when planned", a velocity LIMIT on every axis unless VMAX (0.01 mm/s) is 0,
# the via points ("x,y,z" in um), COMMIT with the checksum (the sum of the data bytes before it).
submit_frames() {
  local id=$1 vmax=$2 j n v a p i k=0 d sum=0
  shift 2
  local -a frames xyz
  le j "$id" 1
  le n "$#" 2
  frames=("01${j}0301${n}0100")
  if [ "$vmax" -gt 0 ]; then
    le v "$vmax" 4
    for a in 00 01 02; do frames+=("20${j}${a}00${v}"); done
  fi
  for p in "$@"; do
    IFS=, read -r -a xyz <<< "$p"
    le i "$k" 2
    for a in 0 1 2; do
      le v "${xyz[$a]}" 4
      frames+=("1${a}${j}${i}${v}")
    done
    k=$((k + 1))
  done
  for d in "${frames[@]}"; do
    for ((i = 0; i < ${#d}; i += 2)); do sum=$((sum + 16#${d:i:2})); done
  done
  le v $((sum & 0xFFFF)) 2
  frames+=("40${j}${n}${v}")
  now_watch
  for d in "${frames[@]}"; do send "680#$d"; done
  JOB=$j
}
# The two moves: out (slower than the machine allows, so that it lasts) and back.
OUT_PTS="0,0,0 90000,60000,20000 200000,140000,50000 300000,220000,80000"
BACK_PTS="300000,220000,80000 200000,140000,50000 90000,60000,20000 0,0,0"
# run_job ID VMAX POINTS [PERCENT]: submit, then wait until it moves (PROGRESS in DiscreteMotion)
# and is PERCENT (default 0) of the way: a fault injected then meets axes at speed.
run_job() {
  local i percent
  # shellcheck disable=SC2086 # the points are words
  submit_frames "$1" "$2" $3
  wait_watch "$IF 681#82${JOB}00" "$W0" "job $1 was not planned" 30
  i=$W0
  while :; do
    wait_watch "$IF 681#83${JOB}03" "$i" "job $1 never reported progress of ${4:-0} %" 30
    percent=${FOUND#*681#83${JOB}03}
    [ $((16#${percent:0:2})) -ge "${4:-0}" ] && break
    i=$((FOUND_AT + 1))
  done
}
# wait_done ID SECONDS [FROM]: the job's DONE frame after its submission (or watch.log index FROM);
# its outcome in OUTCOME (00 completed, 01 stopped, 02 aborted, 03 faulted).
wait_done() {
  le JOB "$1" 1
  wait_watch "$IF 681#85$JOB" "${3:-$W0}" "no DONE for job $1" "$2"
  OUTCOME=${FOUND#*681#85$JOB}
  OUTCOME=${OUTCOME:0:2}
  echo "job $1: DONE, outcome $OUTCOME"
}

# The simulated drives run at nice -15 where that is allowed: real drives have CPUs of their own,
# and inside user-mode Linux an exec of gantryctl can keep a simulator at the normal weight off
# the CPU for seconds, long enough to miss heartbeats. (Not SCHED_FIFO: under the flood, a
# real-time simulator busy with every frame starved all the rest.) Its receive buffer is 8 MB:
# a vcan queue released after being held delivers its backlog at once, which a real bus at
# 1 Mbit/s never does. 1 ms integration steps (default 0.1 ms) are plenty for its 20 Hz loops
# and cost a tenth of the wake-ups in stop ramps.
SIM_PRIO=""
nice -n -15 true 2> /dev/null && SIM_PRIO="nice -n -15"
start_sim() {  # NAME: drives on vcan0, control commands on a FIFO (fd 3), record NAME.csv
  $SIM_PRIO "$SIM" --interface "$IF" --nodes 1,2,3 --counts-per-mm 1000,1000,2000 \
    --substep-us 1000 --receive-buffer 8388608 --record "$OUT/$1.csv" \
    < "$TMP/$1" > "$OUT/$1.log" 2>&1 &
  sim_pid=$!
  exec 3> "$TMP/$1"
  sim_log=$OUT/$1.log
}
stop_sim() {
  kill -TERM "$sim_pid"
  wait_exit "$sim_pid" 20 "gantry-sim did not exit on SIGTERM"
  wait "$sim_pid"
  local rc=$?
  sim_pid=""
  exec 3>&-
  [ "$rc" -eq 0 ] || fail "gantry-sim exited $rc"
}
# sim_states WHEN: every node's NMT and CiA 402 state as gantry-sim tells them ("status" on its
# stdin), in STATES, also appended to sim-states.log; fails if a drive is in operation enabled.
sim_states() {
  local lines before give_up=$((SECONDS + 10)) i
  mapfile -t lines < "$sim_log"
  before=${#lines[@]}
  echo status >&3
  while :; do
    mapfile -t lines < "$sim_log"
    STATES=""
    for ((i = before; i < ${#lines[@]}; i++)); do
      [[ ${lines[$i]} == node* ]] && STATES+="${lines[$i]}"$'\n'
    done
    [[ $STATES == *"node 3:"* ]] && break
    [ "$SECONDS" -gt "$give_up" ] && fail "gantry-sim did not answer 'status'"
    snooze 0.2
  done
  printf '%s' "$STATES"
  printf '%s' "${STATES//node/$1: node}" >> "$OUT/sim-states.log"
  [[ $STATES == *"operation enabled"* ]] && fail "a drive is in operation enabled $1"
  return 0
}
start_gantryd() {  # N [--power-on]
  local n=$1
  shift
  NOTIFY_SOCKET=$NOTIFY "$GANTRYD" --config "$OUT/gantryd.toml" "$@" > "$OUT/gantryd$n.log" 2>&1 &
  daemon_pid=$!
  echo "$n $daemon_pid" >> "$OUT/daemons"
}
ctl() {  # gantryctl COMMAND ... on this bus; its output in CTL, shown and kept in ctl.log
  "$GANTRYCTL" "$@" --interface "$IF" > "$OUT/ctl.out" 2>&1
  local rc=$?
  slurp CTL "$OUT/ctl.out"
  printf '$ gantryctl %s -> exit %d\n%s' "$*" "$rc" "$CTL"
  printf '$ gantryctl %s -> exit %d\n%s' "$*" "$rc" "$CTL" >> "$OUT/ctl.log"
  return $rc
}
STANDSTILL="$IF 681#840001"  # STATUS: no job, Standstill

# The configuration: the example's, on this bus, with a 10 ms cycle and loose supervision (6 s of
# silence, 300 cycles without TPDO before a drive counts as lost), because processes inside
# user-mode Linux stall under load. The drives' consumer time for the master's heartbeat is 3 s:
# user-mode Linux as a whole is sometimes off the host's CPU for a second (then the drives,
# catching up, see the master silent that long; with 1 s they quick-stopped for nothing), and
# 3 s is still quick to measure. The workspace reaches below 0 on every axis: a drive that
# rebooted stands wherever its encoder says. Late cycles in a row are no fault (the timer is
# coarse), but one wake-up 2 s late is: the SIGSTOP of 2b.
sed -e "s/^interface = .*/interface = \"$IF\"/" \
  -e 's/^overrun_fault_cycles = .*/overrun_fault_cycles = 0/' -e 's/^lead_ms = .*/lead_ms = 2000/' \
  -e 's/^max_late_us = .*/max_late_us = 2000000/' \
  -e "s/^period_us = .*/period_us = $((PERIOD_MS * 1000))/" \
  -e 's/^rt_cpu = .*/rt_cpu = -1/' -e 's/^status_period_ms = .*/status_period_ms = 200/' \
  -e "s/^drive_consumer_ms = .*/drive_consumer_ms = $CONSUMER_MS/" \
  -e "s/^drive_producer_ms = .*/drive_producer_ms = $PRODUCER_MS/" \
  -e 's/^tpdo_silence_cycles = .*/tpdo_silence_cycles = 300/' \
  -e 's/^following_error_mm = .*/following_error_mm = 50.0/' \
  -e 's/^min_mm = .*/min_mm = -50.0/' \
  -e "s|^control_socket = .*|control_socket = \"$OUT/control\"|" \
  "$SRC/systemd/gantryd.toml" > "$OUT/gantryd.toml"
slurp cfg "$OUT/gantryd.toml"
[[ $cfg == *"drive_consumer_ms = $CONSUMER_MS"* ]] || fail "the configuration sed did not apply"
# The job files gantryctl sends (scenario 2): a short one, and out.
printf '%s\n' 'name = "short"' 'method = "5455"' 'points = [' '  [ 0.0,  0.0, 0.0],' \
  '  [10.0,  5.0, 2.0],' '  [20.0, 10.0, 4.0],' '  [30.0, 15.0, 6.0],' ']' > "$OUT/short.toml"
printf '%s\n' 'name = "out"' 'method = "5455"' 'points = [' '  [  0.0,   0.0,  0.0],' \
  '  [ 90.0,  60.0, 20.0],' '  [200.0, 140.0, 50.0],' '  [300.0, 220.0, 80.0],' ']' \
  '[limits]' 'velocity = 180' 'acceleration = 2400' 'jerk = 2400' > "$OUT/out.toml"

# candump.log, for the checker: every frame but the flood's (0x6F5, 0x001) and the RPDOs and
# TPDOs (0x180-0x27F, 600 a second, whose content the drives' records hold).
candump -L -d -r 4194304 "$IF,6F5~7FF,001~7FF,180~780,200~780,j" > "$OUT/candump.log" \
  2> "$OUT/candump.err" &
dump_pid=$!
: > "$OUT/watch.log"
exec 5< "$OUT/watch.log"
candump -L -r 1048576 "$IF,681:7FF,7E5:7FF,701:7FF,702:7FF,703:7FF,081:7FF,082:7FF,083:7FF" \
  >> "$OUT/watch.log" 2> "$OUT/watch.err" &
dump_pid="$dump_pid $!"
canplayer -t -g 1 -I "$TMP/tx" > "$OUT/canplayer.log" 2>&1 &
tx_pid=$!
exec 7> "$TMP/tx"
# candump binds late under load: frames count from its first probe on (in both logs).
wait_watch "$IF 7E5#" 0 "candump never saw the probe frame" 30 "7E5#"
give_up=$((SECONDS + 30))
until slurp dump "$OUT/candump.log" && [[ $dump == *"$IF 7E5#"* ]]; do
  [ "$SECONDS" -gt "$give_up" ] && fail "the full candump never saw the probe frame"
  send "7E5#"
  snooze 0.2
done
$PY "$HERE/e2e_faults_notify.py" "$NOTIFY" "$OUT/notify.log" &
notify_pid=$!
wait_notify 1 LISTENING 60

now_watch
start_sim simA
for node in 1 2 3; do
  wait_watch "$IF 70$node#00" "$W0" "no boot-up frame from simulated node $node" 30
done

# ---------------------------------------------------------------- 1. SIGTERM mid-job
echo "=== 1. SIGTERM while job 11 moves"
mark gantryd1_start
now_watch
start_gantryd 1 --power-on
wait_notify 1 READY=1 60
wait_watch "$STANDSTILL" "$W0" "gantryd never reported Standstill" 60
mark job11_submit
run_job 11 18000 "$OUT_PTS" 30
mark sigterm
kill -TERM "$daemon_pid"
wait_exit "$daemon_pid" 20 "gantryd did not exit after SIGTERM"
wait "$daemon_pid"
rc=$?
mark gantryd1_exit
daemon_pid=""
echo "gantryd 1: exit $rc after SIGTERM"
[ "$rc" -eq 0 ] || fail "gantryd exited $rc on SIGTERM mid-job (expected 0)"
wait_done 11 5
[ "$OUTCOME" = 01 ] || [ "$OUTCOME" = 02 ] ||
  fail "job 11 ended with outcome $OUTCOME (expected stopped or aborted)"
slurp log "$OUT/gantryd1.log"
[[ $log == *"drives did not confirm disable"* ]] &&
  fail "gantryd 1 shut down on its deadline, drives not disabled"
sim_states "after SIGTERM"

# ---------------------------------------------------------------- 2. SIGKILL mid-job, restart
echo "=== 2. SIGKILL while job 21 moves; gantryd started again"
mark gantryd2_start
now_watch
start_gantryd 2 --power-on
wait_notify 2 READY=1 60
wait_watch "$STANDSTILL" "$W0" "gantryd 2 never reported Standstill" 60
run_job 21 0 "$BACK_PTS" 30
now_watch
mark sigkill
kill -KILL "$daemon_pid"
wait "$daemon_pid" 2> /dev/null
daemon_pid=""
mark gantryd2_dead
# Every drive reacts to the master's silence by itself: EMCY 0x8130 (heartbeat lost), quick stop.
for node in 1 2 3; do
  wait_watch "$IF 08$node#3081" "$W0" "node $node never reported the lost master heartbeat" 15
done
mark emcy_seen
sim_states "after SIGKILL"
snooze 1  # the quick-stop ramps end: the restarted gantryd meets drives at rest

# As systemd would restart it: no --power-on.
mark gantryd3_start
start_gantryd 3
wait_notify 3 READY=1 60
mark gantryd3_ready
snooze 1.5  # STATUS frames and setpoint records while it stands there
ctl submit "$OUT/short.toml" --job-id 22 --timeout 10
rc=$?
[ "$rc" -eq 1 ] || fail "job 22 before POWER on: gantryctl exited $rc (expected 1, refused)"
[[ $CTL == *wrong_state* ]] || fail "job 22 was not refused with wrong_state"
mark job22_refused
now_watch
ctl reset || fail "RESET refused after the restart"
ctl power on || fail "POWER on refused after the restart"
wait_watch "$STANDSTILL" "$W0" "gantryd 3 never reached Standstill after POWER on" 60
mark gantryd3_powered
ctl submit "$OUT/out.toml" --job-id 23 --timeout 30 ||
  fail "job 23 after RESET + POWER on did not complete"

# ---------------------------------------------------------------- 2b. SIGSTOP mid-job
echo "=== 2b. gantryd stopped (SIGSTOP) for $STOP_S s while job 24 moves"
run_job 24 0 "$BACK_PTS" 30
mark sigstop
kill -STOP "$daemon_pid"
snooze "$STOP_S"
mark sigcont
kill -CONT "$daemon_pid"
wait_watch "$IF 681#8618" "$W0" "no FAULT for job 24 after SIGCONT" 20
fault_at=$FOUND_AT
sim_states "after SIGSTOP"
# RESET and POWER on at once, while the other axes may still brake: gantryd holds the RESET until
# the stop ramp has ended (a drive enabled again into it would jump).
now_watch
send 680#44   # RESET
send 680#4601 # POWER on
wait_done 24 10 "$fault_at"
[ "$OUTCOME" = 03 ] || fail "job 24 ended with outcome $OUTCOME (expected 03, faulted)"
wait_watch "$STANDSTILL" "$W0" "no Standstill after RESET + POWER on (SIGSTOP)" 60
mark stop_recovered
run_job 25 18000 "$OUT_PTS"
wait_done 25 30
[ "$OUTCOME" = 00 ] || fail "job 25 after the SIGSTOP did not complete"

# ---------------------------------------------------------------- 3. gantry-sim restarted mid-job
echo "=== 3. gantry-sim restarted while job 31 moves"
run_job 31 0 "$BACK_PTS" 30
mark sim_kill
stop_sim
mark simB_start
start_sim simB
wait_watch "$IF 681#861F" "$W0" "no FAULT frame for job 31 after the drives rebooted" 30
wait_done 31 10
[ "$OUTCOME" = 03 ] || fail "job 31 ended with outcome $OUTCOME (expected 03, faulted)"
wait_watch "$IF 681#840006" "$FOUND_AT" "STATUS never reported ErrorStop after the reboot" 10
now_watch
mark reset
ctl reset || fail "RESET refused in ErrorStop"
# The new gantry-sim's drives report positions of their own (0 where the old ones stood
# elsewhere), and a drive that was lost cannot have moved: RESET boots them but does not enable
# them, FAULT implausible_position. The second RESET is the operator's word that they stand
# where they say.
wait_watch "$IF 681#86000A" "$W0" "no FAULT implausible_position after the first RESET" 30
mark implausible
now_watch
ctl reset || fail "the second RESET was refused"
ctl power on || fail "POWER on refused after RESET"
wait_watch "$STANDSTILL" "$W0" "no Standstill after RESET + POWER on" 60
mark recovered
run_job 32 18000 "$OUT_PTS"
wait_done 32 30
[ "$OUTCOME" = 00 ] || fail "job 32 after the recovery did not complete"

# ---------------------------------------------------------------- 4. bus flood, held TX queue
echo "=== 4a. job 41 under a cangen flood (ids 0x6F5 and 0x001, no gap)"
read -r tx0 < "/sys/class/net/$IF/statistics/tx_packets"
mark flood_start
cangen "$IF" -g 0 -i -I 6F5 -L 8 -D r > /dev/null 2>&1 &
flood_pids=$!
cangen "$IF" -g 0 -i -I 001 -L 8 -D r > /dev/null 2>&1 &
flood_pids="$flood_pids $!"
snooze 0.5
run_job 41 0 "$BACK_PTS"
wait_done 41 60
kill $flood_pids 2> /dev/null
wait $flood_pids 2> /dev/null
flood_pids=""
mark flood_end
read -r tx1 < "/sys/class/net/$IF/statistics/tx_packets"
echo "flood: $((tx1 - tx0)) frames on $IF while job 41 ran"
echo "flood_frames $((tx1 - tx0))" >> "$OUT/markers"
kill -0 "$daemon_pid" 2> /dev/null || fail "gantryd died under the flood"
if [ "$OUTCOME" != 00 ]; then
  [ "$OUTCOME" = 03 ] ||
    fail "job 41 under the flood ended with outcome $OUTCOME (expected 00, or 03 after a FAULT)"
  now_watch
  send 680#44
  wait_watch "$STANDSTILL" "$W0" "no Standstill after RESET (flood)" 60
fi

echo "=== 4b. job 42 with the TX queue of $IF held for 0.2 s"
# One tc reading commands from a FIFO: the plug and its release are then 0.2 s apart, not a
# process start apart. tc answers "qdisc show" at once, which tells when a command has been done.
tc -force -batch - < "$TMP/tc" > "$OUT/tc.log" 2>&1 &
tc_pid=$!
exec 4> "$TMP/tc"
# The plug qdisc goes in while the axes stand, letting everything through: replacing the root
# qdisc drops the frames sent meanwhile, and the socket is told they went out (the kernel's
# stand-in qdisc answers "congestion", which is no error). Room for 10 frames, like a real
# controller's queue, then ENOBUFS.
echo "qdisc add dev $IF root plug limit 160" >&4
echo "qdisc change dev $IF root plug release_indefinite" >&4
echo "qdisc show dev $IF" >&4
wait_tc 1 "qdisc plug" "the plug qdisc was not added"
run_job 42 18000 "$OUT_PTS" 30
echo "qdisc change dev $IF root plug block" >&4  # hold everything from now on
echo "qdisc show dev $IF" >&4
wait_tc 2 "qdisc plug" "the plug qdisc did not start holding"
slurp tclog "$OUT/tc.log"
[[ $tclog == *[Ff]ail* || $tclog == *nknown* ]] && fail "tc: $tclog"
mark plug
snooze 0.2
echo "qdisc change dev $IF root plug release_indefinite" >&4
mark unplug
# The released plug stays until the bus is quiet: deleting a qdisc drops what it still holds.
wait_done 42 30
kill -0 "$daemon_pid" 2> /dev/null || fail "gantryd died with the held TX queue"
[ "$OUTCOME" = 00 ] || [ "$OUTCOME" = 03 ] ||
  fail "job 42 ended with outcome $OUTCOME (expected 00, or 03 after a FAULT)"

# ---------------------------------------------------------------- end
mark sigterm_end
kill -TERM "$daemon_pid"
wait_exit "$daemon_pid" 20 "gantryd 3 did not exit after SIGTERM"
wait "$daemon_pid"
rc=$?
daemon_pid=""
mark gantryd3_exit
[ "$rc" -eq 0 ] || fail "gantryd 3 exited $rc on SIGTERM"
stop_sim
echo "qdisc del dev $IF root" >&4
exec 4>&-
wait "$tc_pid"
tc_pid=""
kill "$notify_pid"
wait "$notify_pid" 2> /dev/null
notify_pid=""
now_watch
wait_watch "$IF 7E5#FF" "$W0" "candump never saw the closing probe frame" 30 "7E5#FF"
give_up=$((SECONDS + 30))
until grep -q "$IF 7E5#FF" "$OUT/candump.log"; do  # once: grep reads a long log faster
  [ "$SECONDS" -gt "$give_up" ] && fail "the full candump never saw the closing probe frame"
  send "7E5#FF"
  snooze 0.5
done
exec 7>&-
wait "$tx_pid"
tx_pid=""
kill -INT $dump_pid 2> /dev/null
wait $dump_pid 2> /dev/null
dump_pid=""

# The drives' records are stamped with CLOCK_MONOTONIC: note its offset from CLOCK_REALTIME
# (uptime, 10 ms steps), so that the checker can also be run by hand outside this boot.
read -r up _ < /proc/uptime
echo "uptime_at ${EPOCHREALTIME/./} ${up/./}" >> "$OUT/markers"
$PY "$HERE/e2e_faults_check.py" "$OUT" "$PERIOD_MS" "$CONSUMER_MS" || fail "checks failed"
echo "PASS"
