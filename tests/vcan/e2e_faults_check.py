#!/usr/bin/env python3
"""Checks of the process-level fault run on vcan (e2e_faults_test.sh), from what it left in OUT:
candump.log (every frame but the flood's and the PDOs, CLOCK_REALTIME stamps), markers (what the
script did when), notify.log (sd_notify messages), simA.csv / simB.csv (every setpoint each drive
took, per SYNC), sim-states.log, daemons and gantryd<N>.log. Prints the measured reaction times;
exits 1 if a check fails.

usage: e2e_faults_check.py OUT PERIOD_MS CONSUMER_MS
"""
import csv
import re
import sys
import time

out = sys.argv[1]
PERIOD = float(sys.argv[2]) / 1000.0
CONSUMER_MS = float(sys.argv[3])
COUNTS = {1: 1000.0, 2: 1000.0, 3: 2000.0}  # counts per mm of nodes 1..3 (x, y, z)
V_MAX, A_MAX = 225.0, 2400.0                # machine limits of systemd/gantryd.toml, every axis
REPLY = 0x681
STATE = {0: "Disabled", 1: "Standstill", 2: "Planning", 3: "DiscreteMotion",
         4: "ContinuousMotion", 5: "Stopping", 6: "ErrorStop", 7: "Homing", 8: "Held",
         9: "Jogging", 10: "WaitingForDrives"}
FAULT = {1: "following_error", 2: "tpdo_silence", 3: "heartbeat_lost", 4: "drive_fault",
         5: "bus_off", 6: "setpoint_underrun", 7: "enable_failed", 8: "cycle_overrun",
         9: "stop_failed", 10: "implausible_position", 11: "homing_failed"}
OUTCOME = ["completed", "stopped", "aborted", "faulted"]
failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL:", msg)


def info(msg):
    print("  " + msg)


def ms(us):
    return us / 1000.0


# --- inputs -----------------------------------------------------------------------------------
marks = {}
uptime_at = None
for line in open(f"{out}/markers"):
    name, value, *more = line.split()
    marks[name] = int(value)  # microseconds, CLOCK_REALTIME (flood_frames: a count)
    if name == "uptime_at":
        uptime_at = marks[name] - int(more[0]) * 10_000  # CLOCK_REALTIME - uptime, us

frames = []  # (t_us, id, data bytes)
for line in open(f"{out}/candump.log"):
    m = re.match(r"\((\d+)\.(\d+)\)\s+\S+\s+([0-9A-Fa-f]+)#([0-9A-Fa-f]*)", line)
    if m:
        frames.append((int(m.group(1)) * 1_000_000 + int(m.group(2)), int(m.group(3), 16),
                       bytes.fromhex(m.group(4))))
END = frames[-1][0] + 1 if frames else 0


def window(t0, t1, ident=None, first=None):
    """Frames with t0 <= t < t1, of one id, whose data start with the bytes `first`."""
    return [f for f in frames if t0 <= f[0] < t1 and (ident is None or f[1] == ident)
            and (first is None or f[2][:len(first)] == bytes(first))]


def first_of(t0, ident, data, t1=None):
    w = window(t0, t1 or END, ident, data)
    return w[0] if w else None


daemon_pid = {}
for line in open(f"{out}/daemons"):
    n, pid = line.split()
    daemon_pid[int(n)] = pid
logs = {n: open(f"{out}/gantryd{n}.log", errors="replace").read() for n in daemon_pid}
underruns_logged = any("setpoint ring empty" in t for t in logs.values())

notes = []  # (t_us, pid, message)
for line in open(f"{out}/notify.log"):
    parts = line.split(maxsplit=2)
    if len(parts) == 3:
        notes.append((int(parts[0]) // 1000, parts[1], parts[2].strip()))


def notify_of(n):
    return [(t, m) for t, p, m in notes if p == daemon_pid.get(n)]


sim_states = [l.strip() for l in open(f"{out}/sim-states.log")]

# The drives' records are stamped with CLOCK_MONOTONIC: moved onto CLOCK_REALTIME like candump's,
# with this system's offset, or the one the script noted if this is another boot (run by hand).
offset_us = (time.time_ns() - time.monotonic_ns()) // 1000
if uptime_at is not None and abs(offset_us - uptime_at) > 1_000_000:
    offset_us = uptime_at
records = {}
for name in ("simA", "simB"):
    records[name] = [{"node": int(r["node"]), "sync": int(r["sync"]),
                      "t": int(r["time_ns"]) // 1000 + offset_us, "target": int(r["target"]),
                      "actual": int(r["actual"]), "followed": r["followed"] in ("1", "true")}
                     for r in csv.DictReader(open(f"{out}/{name}.csv"))]


# --- the drives' setpoints --------------------------------------------------------------------
def followed_runs(rows, node, t0=0, t1=None):
    """Runs of consecutive record entries of `node` in which the drive followed its target."""
    runs, cur = [], []
    for r in rows:
        if r["node"] != node or r["t"] < t0 or (t1 is not None and r["t"] >= t1):
            continue
        if r["followed"]:
            cur.append(r)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    return runs


def speeds(run):
    """Target change per cycle (counts); a SYNC the drive did not see is not counted as a jump."""
    return [(b["target"] - a["target"]) / max(1, b["sync"] - a["sync"])
            for a, b in zip(run, run[1:])]


def check_run(name, node, run, before):
    """No step beyond v_max x cycle, no speed change beyond a_max x cycle^2 (counts, with a
    margin), and the first target where the drive stood: an enable commands the actual position
    the drive last reported, i.e. one of its positions in the cycles just before (`before`, its
    record entries while it was not following; the axis may still ring a little then)."""
    cpm = COUNTS[node]
    v_lim = V_MAX * PERIOD * cpm * 1.02 + 2
    a_lim = A_MAX * PERIOD * PERIOD * cpm * 1.5 + 4
    first = run[0]
    near = [r["actual"] for r in before[-5:]] + [first["actual"]]
    if not min(near) - 5 <= first["target"] <= max(near) + 5:
        fail(f"{name} node {node}: enabled with target {first['target']} while it stood at "
             f"{min(near)}..{max(near)} (a jump)")
    vel = speeds(run)
    bad = 0
    for k, v in enumerate(vel):
        if abs(v) > v_lim:
            bad += 1
            if bad <= 3:
                fail(f"{name} node {node}: target step of {v:.0f} counts/cycle at SYNC "
                     f"{run[k + 1]['sync']} (limit {v_lim:.0f}: v_max x cycle)")
    for k in range(1, len(vel)):
        dv = abs(vel[k] - vel[k - 1])
        if dv <= a_lim:
            continue
        bad += 1
        if bad <= 3:
            fail(f"{name} node {node}: speed changes by {dv:.0f} counts/cycle in one cycle at "
                 f"SYNC {run[k + 1]['sync']} (limit {a_lim:.0f}: a_max x cycle^2)")


def at_rest_at_end(name, t0, t1, what):
    """The last followed run in [t0, t1) of every node ends at rest; returns when motion ended."""
    ends = []
    for node in (1, 2, 3):
        runs = followed_runs(records[name], node, t0, t1)
        if not runs:
            fail(f"{what}: node {node} followed no setpoints")
            continue
        vel = speeds(runs[-1])
        if not vel or abs(vel[-1]) > 5:
            fail(f"{what}: node {node} was still moving ({vel[-1] if vel else 0:.0f} "
                 f"counts/cycle) when it stopped following")
            continue
        moving = [i for i, v in enumerate(vel) if abs(v) > 1]
        ends.append(runs[-1][moving[-1] + 1]["t"] if moving else runs[-1][0]["t"])
    return max(ends) if ends else None


def peak_speed(name, t0, t1):
    """Highest speed of any axis (mm/s) in the setpoints followed in [t0, t1)."""
    peak = 0.0
    for node in (1, 2, 3):
        for run in followed_runs(records[name], node, t0, t1):
            for v in speeds(run):
                peak = max(peak, abs(v) / COUNTS[node] / PERIOD)
    return peak


def drives_react_to_silence(t_from, t_to, what):
    """Each drive's EMCY 0x8130 (master heartbeat lost) after t_from, timed from the master's last
    heartbeat before it: the consumer time, plus what the simulator's wake-up adds."""
    emcy = {}
    for node in (1, 2, 3):
        e = first_of(t_from, 0x080 + node, [0x30, 0x81], t_to)
        if e:
            emcy[node] = e[0]
        else:
            fail(f"{what}: node {node} sent no EMCY 0x8130 (master heartbeat lost)")
    if not emcy:
        return
    hb = window(0, min(emcy.values()), 0x77F)
    if not hb:
        fail(f"{what}: no master heartbeat before the EMCY frames")
        return
    t_hb = hb[-1][0]
    info(f"the master's last heartbeat: {ms(t_hb - t_from):+.0f} ms from the {what}")
    for node, t in sorted(emcy.items()):
        delay = ms(t - t_hb)
        info(f"node {node}: EMCY 'master heartbeat lost' {delay:.0f} ms after the master's last "
             f"heartbeat (consumer time {CONSUMER_MS:.0f} ms)")
        if delay < CONSUMER_MS - 50 or delay > CONSUMER_MS + 1500:
            fail(f"{what}: node {node} reacted {delay:.0f} ms after the master's last heartbeat "
                 f"(expected {CONSUMER_MS - 50:.0f} .. {CONSUMER_MS + 1500:.0f} ms)")


def done(job, t0, what, allowed):
    d = first_of(t0, REPLY, [0x85, job])
    if d is None:
        fail(f"{what}: no DONE frame for job {job}")
        return None
    o = d[2][2]
    info(f"DONE job {job}: {OUTCOME[o] if o < 4 else o} after "
         f"{int.from_bytes(d[2][4:8], 'little')} ms")
    if o not in allowed:
        fail(f"{what}: job {job} ended {OUTCOME[o] if o < 4 else o}, expected "
             f"{' or '.join(OUTCOME[a] for a in allowed)}")
    return d


def standstill_after(t0, what):
    s = first_of(t0, REPLY, [0x84, 0x00, 0x01])
    if s is None:
        fail(f"no Standstill after {what}")
        return None
    return s[0]


# --- 1. SIGTERM mid-job -----------------------------------------------------------------------
print("1. SIGTERM while job 11 moves")
t_term, t_exit1 = marks["sigterm"], marks["gantryd1_exit"]
info(f"gantryd exited {ms(t_exit1 - t_term):.0f} ms after SIGTERM, exit code 0 (the script checks)")
if t_exit1 - t_term > 10_000_000:
    fail(f"gantryd took {ms(t_exit1 - t_term):.0f} ms to stop after SIGTERM (bound 10 s)")
kinds = [(t, m) for t, m in notify_of(1) if m in ("READY=1", "STOPPING=1")]
if [m for _, m in kinds] != ["READY=1", "STOPPING=1"] or kinds[1][0] < t_term:
    fail(f"gantryd 1 notified {[m for _, m in kinds]} (expected READY=1, then STOPPING=1 after "
         f"SIGTERM)")
else:
    info(f"sd_notify: READY=1, then STOPPING=1 {ms(kinds[1][0] - t_term):.0f} ms after SIGTERM")
done(11, marks["job11_submit"], "SIGTERM", (1, 2))
peak = peak_speed("simA", t_term, t_exit1)
rest = at_rest_at_end("simA", marks["gantryd1_start"], t_exit1, "SIGTERM")
info(f"fastest axis after SIGTERM: {peak:.0f} mm/s; at rest "
     f"{ms(rest - t_term) if rest else float('nan'):.0f} ms after SIGTERM")
if peak < 20:
    fail(f"the axes were nearly at rest when SIGTERM came ({peak:.0f} mm/s): nothing was stopped")
for l in sim_states:
    if l.startswith("after SIGTERM"):
        info(l.split(", target")[0])

# --- 2. SIGKILL mid-job, restart --------------------------------------------------------------
print("2. SIGKILL while job 21 moves; gantryd started again without --power-on")
t_kill, t3 = marks["sigkill"], marks["gantryd3_start"]
drives_react_to_silence(t_kill, t3, "SIGKILL")
for l in sim_states:
    if l.startswith("after SIGKILL"):
        info(l.split(", target")[0])
if window(marks["gantryd2_dead"] + 20_000, t3, 0x080):
    fail("SYNC frames while no gantryd ran")
if any(m == "STOPPING=1" for _, m in notify_of(2)):
    fail("the killed gantryd 2 sent STOPPING=1")
t3r, t_ref, t3p = marks["gantryd3_ready"], marks["job22_refused"], marks["gantryd3_powered"]
idle = [r for r in records["simA"] if t3 <= r["t"] < t_ref]
if any(r["followed"] for r in idle):
    fail(f"{sum(r['followed'] for r in idle)} setpoints followed before POWER on after the restart")
wander = {}
for node in (1, 2, 3):
    rows = [r for r in idle if r["node"] == node]
    if not rows:
        continue
    # The master sends a drive that is not enabled its own position; the simulated axis still
    # settles a few um after its quick stop (its structural mode rings down), nothing more.
    off = max(abs(r["target"] - r["actual"]) for r in rows)
    ac = [r["actual"] for r in rows]
    wander[node] = (max(ac) - min(ac)) / COUNTS[node] * 1000.0
    if off > 0.02 * COUNTS[node]:  # the position one cycle before (the last TPDO) vs now
        fail(f"node {node}: a target {off} counts away from the drive's position before POWER on")
    if wander[node] > 100.0:
        fail(f"node {node} moved {wander[node]:.0f} um before POWER on")
info(f"from the restart to the refused job: {len(idle)} setpoints taken, none followed, every "
     f"target the drive's own position; positions settled within "
     f"{max(wander.values(), default=0):.0f} um")
status = window(t3r, t_ref, REPLY, [0x84])
states = sorted({f[2][2] for f in status})
info(f"STATUS before POWER on: {len(status)} frames, states {[STATE.get(s, s) for s in states]}")
# Right after the start the drives are being booted: STATUS may say WaitingForDrives (10) until
# they are, then Disabled (0) and nothing else before POWER on.
seq = [f[2][2] for f in status]
settled = seq[seq.index(0):] if 0 in seq else []
if len(status) < 3 or not set(seq) <= {0, 10} or not settled or set(settled) != {0}:
    fail(f"the restarted gantryd reported states {seq} (expected WaitingForDrives while the "
         f"drives boot, then only Disabled; >= 3 frames)")
if window(t3, t3p, REPLY, [0x83]):
    fail("PROGRESS frames before POWER on after the restart")
rej = first_of(t3r, REPLY, [0x81, 22], t_ref + 1)
if rej is None or rej[2][3] != 30:
    fail(f"job 22 was not refused with wrong_state (30): {rej[2].hex() if rej else 'no REJECTED'}")
else:
    info(f"job 22 refused: REJECTED {rej[2].hex()} (COMMIT, wrong_state, in state "
         f"{STATE[int.from_bytes(rej[2][5:7], 'little')]})")
t_ss = standstill_after(t_ref, "RESET + POWER on after the restart")
if t_ss:
    info(f"RESET + POWER on (gantryctl) to Standstill: {ms(t_ss - t_ref):.0f} ms")
done(23, t3p, "after the restart", (0,))

# --- 2b. SIGSTOP ------------------------------------------------------------------------------
print("2b. gantryd stopped (SIGSTOP) longer than the consumer time while job 24 moves")
t_stop, t_cont = marks["sigstop"], marks["sigcont"]
info(f"stopped for {ms(t_cont - t_stop):.0f} ms")
drives_react_to_silence(t_stop, t_cont + 500_000, "SIGSTOP")
fl = first_of(t_stop, REPLY, [0x86, 24])
if fl is None:
    fail("no FAULT frame for job 24 after SIGCONT")
else:
    code = fl[2][2]
    info(f"FAULT {FAULT.get(code, code)} (axis {fl[2][3]}) {ms(fl[0] - t_cont):.0f} ms after "
         f"SIGCONT")
    if code != 8 or int.from_bytes(fl[2][4:8], "little") != 1:
        fail(f"FAULT {fl[2].hex()} after SIGSTOP (expected code 8, cycle_overrun, detail 1: the "
             f"first cycle woke seconds late)")
    if fl[0] < t_cont or fl[0] > t_cont + 2_000_000:
        fail(f"FAULT {ms(fl[0] - t_cont):.0f} ms after SIGCONT (bound 0 .. 2000 ms)")
done(24, t_stop, "SIGSTOP", (3,))
for l in sim_states:
    if l.startswith("after SIGSTOP"):
        info(l.split(", target")[0])
t_ss = standstill_after(t_cont, "RESET + POWER on after SIGSTOP")
if "RESET held until the controlled stop has ended" in logs[3]:
    info("the RESET sent with the FAULT was held until the other axes' stop ramp had ended")
done(25, marks["stop_recovered"], "after SIGSTOP", (0,))

# --- 3. gantry-sim restarted ------------------------------------------------------------------
print("3. gantry-sim killed and started again while job 31 moves")
t_sk, t_sb = marks["sim_kill"], marks["simB_start"]
boots = [first_of(t_sb, 0x700 + n, [0x00]) for n in (1, 2, 3)]
t_boot = min(b[0] for b in boots if b) if any(boots) else None
fl = first_of(t_sk, REPLY, [0x86, 31])
if fl is None:
    fail("no FAULT frame for job 31")
else:
    t_f, code = fl[0], fl[2][2]
    info(f"gantry-sim down for {ms(t_sb - t_sk):.0f} ms; FAULT {FAULT.get(code, code)} (axis "
         f"{fl[2][3]}) {ms(t_f - t_sk):.0f} ms after the kill"
         + (f", {ms(t_f - t_boot):.0f} ms after the first boot-up frame" if t_boot else ""))
    if code not in (2, 3):
        fail(f"FAULT code {code} for rebooted drives (expected 3 heartbeat_lost: boot-up seen, or "
             f"2 tpdo_silence)")
    # Seen by the boot-up of the new drives, or by their silence (6 s, 3 s of TPDOs) before.
    if t_boot is not None and t_f > t_boot + 2_000_000:
        fail(f"FAULT {ms(t_f - t_boot):.0f} ms after the boot-up frames (bound 2000 ms)")
    if t_f > t_sk + 10_000_000:
        fail(f"FAULT {ms(t_f - t_sk):.0f} ms after the kill (bound 10 s)")
    st = window(t_f, marks["reset"], REPLY, [0x84])
    bad = [f for f in st if f[2][2] != 6 or f[2][5] != code]
    if not st or bad:
        fail(f"STATUS between the fault and RESET: {[f[2].hex() for f in (bad or st)[:3]]} "
             f"(expected ErrorStop, last fault {code})")
    else:
        info(f"STATUS until RESET: ErrorStop, last fault {FAULT[code]} ({len(st)} frames)")
done(31, t_sk, "gantry-sim restart", (3,))
imp = first_of(marks["reset"], REPLY, [0x86, 0x00, 10])
if imp is None:
    fail("no FAULT implausible_position after the first RESET (the new drives' positions)")
else:
    info(f"first RESET: FAULT implausible_position, axis {imp[2][3]}, "
         f"{int.from_bytes(imp[2][4:8], 'little') / 1000:.1f} mm from the last known position, "
         f"{ms(imp[0] - marks['reset']):.0f} ms after the RESET; no drive enabled")
    if window(marks["reset"], marks["implausible"], REPLY, [0x84, 0x00, 0x01]):
        fail("Standstill between the first RESET and the implausible position")
t_ss = standstill_after(marks["reset"], "RESET + POWER on after the reboot")
if t_ss:
    info(f"gantryctl reset + power on to Standstill (drives booted, configured, enabled again): "
         f"{ms(t_ss - marks['reset']):.0f} ms")
done(32, marks["recovered"], "after the reboot", (0,))

# --- 4. flood, held TX queue ------------------------------------------------------------------
print("4. bus flood and a held TX queue")


def sync_gap(t0, t1):
    s = [f[0] for f in window(t0, t1, 0x080)]
    return max((b - a for a, b in zip(s, s[1:])), default=0), len(s)


n_flood = marks.get("flood_frames", 0)
gap, n_sync = sync_gap(marks["flood_start"], marks["flood_end"])
dur = ms(marks["flood_end"] - marks["flood_start"])
info(f"flood: {n_flood} frames in {dur:.0f} ms ({n_flood / max(dur, 1):.1f} per ms) besides the "
     f"CANopen traffic; {n_sync} SYNCs, longest SYNC gap {ms(gap):.0f} ms")
if n_flood < 1000:
    fail(f"the flood put only {n_flood} frames on the bus")
# A flood and a short hold of the TX queue are what a busy bus does: the job must complete.
for job, t0, what in ((41, marks["flood_start"], "flood"), (42, marks["plug"] - 10_000_000,
                                                            "held queue")):
    d = done(job, t0, what, (0,))
    if d is not None and d[2][2] == 3:
        f = first_of(t0, REPLY, [0x86, job])
        info(f"{what}: FAULT {FAULT.get(f[2][2], f[2][2]) if f else '(no FAULT frame)'}")
# The last SYNC before the plug is older than the marker (set once tc confirmed the plug).
held, _ = sync_gap(marks["plug"] - 1_000_000, marks["unplug"] + 1_000_000)
info(f"TX queue held: longest SYNC gap on the wire {ms(held):.0f} ms (meant: 200 ms)")
if held < 150_000:
    fail(f"the plug did not hold the queue (longest SYNC gap {ms(held):.0f} ms)")
m = re.findall(r"CAN \(CANopen socket\): (\d+) frames queued, (\d+) ENOBUFS, (\d+) dropped",
               logs[3])
if not m:
    fail("gantryd 3 did not log its CAN counters at exit")
else:
    queued, enobufs, dropped = map(int, m[-1])
    info(f"gantryd's CANopen socket: {queued} frames queued in user space, {enobufs} ENOBUFS, "
         f"{dropped} dropped")
    if enobufs == 0 or queued == 0:
        fail("gantryd counted no ENOBUFS while the queue was held")
    # 256 frames of user-space queue hold about 550 ms of this cycle's traffic; a hold that
    # the script's own stall made longer overflows it, and then the drops must be counted.
    if dropped and held < 450_000:
        fail(f"{dropped} frames dropped although the queue was held only {ms(held):.0f} ms")
    elif dropped:
        info(f"the hold outlasted the user-space queue: {dropped} frames dropped, counted")
if "CAN TX (CANopen):" not in logs[3]:
    fail("gantryd 3 did not log the refused frames while it ran")

# --- every setpoint, the end ------------------------------------------------------------------
print("Every setpoint the drives followed, and the end")
for name in ("simA", "simB"):
    m = re.findall(r"(\d+) lost on receive", open(f"{out}/{name}.log").read())
    if not m:
        fail(f"{name}: gantry-sim did not report its receive losses at exit")
    elif int(m[-1]):
        # The records would then show steps gantryd never sent.
        fail(f"{name}: the simulated drives lost {m[-1]} frames on receive")
if underruns_logged:
    info("gantryd's setpoint ring ran dry (the planner fell behind): it stopped on its own ramp")
for name in ("simA", "simB"):
    for node in (1, 2, 3):
        rows = [r for r in records[name] if r["node"] == node]
        at = {id(r): i for i, r in enumerate(rows)}
        for run in followed_runs(records[name], node):
            i = at[id(run[0])]
            before = [r for r in rows[max(0, i - 5):i] if not r["followed"]]
            check_run(name, node, run, before)
    info(f"{name}: {len(records[name])} setpoints recorded, "
         f"{sum(r['followed'] for r in records[name])} followed; every step, speed change and "
         f"enable checked")
kinds = [m for _, m in notify_of(3) if m in ("READY=1", "STOPPING=1")]
if kinds != ["READY=1", "STOPPING=1"]:
    fail(f"gantryd 3 notified {kinds} (expected READY=1 then STOPPING=1)")
info(f"final SIGTERM: gantryd 3 exited after "
     f"{ms(marks['gantryd3_exit'] - marks['sigterm_end']):.0f} ms")

print("all checks passed" if not failures else f"{len(failures)} checks failed")
sys.exit(1 if failures else 0)
