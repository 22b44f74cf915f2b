#!/usr/bin/env python3
"""Planning time where gantryd's user meets it: the planning_ms of gantryd's own log line
("job N: planned, ... X ms") for the first job after start and for the same job again, on the
in-process bus (examples/demo.toml, its workspace widened to hold the task), one fresh daemon per
run. Prints markdown (docs/planning.md).

    python3 scripts/daemon_first_job.py --runs 10 [--jobs 3] [--budget N] [--windowed off] [--fifo 50]
                                        [--before OTHER_GANTRYD]

The job is the 8-point pick-and-place of docs/tasks/pick_and_place.csv (5455, kAuto) within the
demo's machine limits (the paper's Table 2: 225 mm/s, 2400 mm/s^2, 2400 mm/s^3 on every axis),
sent through the control socket with `gantryctl submit --no-start` (planned, never run), as job
1, 2, ... of one daemon. With --before, every run starts the other gantryd first, then this
tree's, so that both see the same load.
"""
import argparse
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time

PLANNED = re.compile(r"job (\d+): planned, ([0-9.]+) s, \d+ virtual via points, (\d+) evaluations, "
                     r"([0-9.]+) ms")


def config_text(demo, socket, budget, windowed):
    """The demo configuration with a workspace that holds the task and a control socket."""
    out = []
    for line in open(demo):
        key = line.split("=")[0].strip()
        if key == "max_mm":
            line = "max_mm = 700.0\n"
        elif key == "eds":  # relative to the demo's folder, not to the copy's
            name = line.split("=", 1)[1].strip().strip('"')
            line = f'eds = "{os.path.join(os.path.dirname(os.path.abspath(demo)), name)}"\n'
        out.append(line)
    text = "".join(out)
    if "[planning]" in text:
        sys.exit("the demo configuration has a [planning] section: extend this script")
    text += "\n[planning]\n"
    if budget is not None:
        text += f"windowed_budget = {budget}\n"
    if windowed:
        text += f'windowed = "{windowed}"\n'
    if "[access]" in text:
        sys.exit("the demo configuration has an [access] section: extend this script")
    return text + f'\n[access]\ncontrol_socket = "{socket}"\n'


def job_text(task):
    """The task moved to start where the simulated drives boot (the origin): a bus job starts
    from the commanded position, and a job that starts elsewhere gets that as one more via
    point. The plan is the task's (planning does not depend on where the path lies)."""
    rows = [[float(x) for x in line.split(",")] for line in open(task)
            if line.strip() and line[0].isdigit()]
    points = ", ".join("[" + ", ".join(f"{x - o:g}" for x, o in zip(r, rows[0])) + "]"
                       for r in rows)
    return f'method = "5455"\npoints = [{points}]\n'


def one_run(gantryd, gantryctl, demo, job, jobs, budget, windowed, fifo, tmp):
    sock = os.path.join(tmp, "control")
    cfg = os.path.join(tmp, "gantryd.toml")
    with open(cfg, "w") as f:
        f.write(config_text(demo, sock, budget, windowed))
    log_path = os.path.join(tmp, "gantryd.log")
    if os.path.exists(sock):
        os.unlink(sock)
    with open(log_path, "w") as log:
        prefix = ["chrt", "-f", str(fifo)] if fifo else []
        d = subprocess.Popen([*prefix, gantryd, "--config", cfg, "--power-on"], stdout=log,
                             stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 20
        while not os.path.exists(sock) or "enabled" not in open(log_path).read():
            if d.poll() is not None or time.monotonic() > deadline:
                sys.exit(f"gantryd did not come up:\n{open(log_path).read()[-2000:]}")
            time.sleep(0.05)
        time.sleep(0.3)  # past the start-up's own work
        for k in range(1, jobs + 1):
            subprocess.run([gantryctl, "submit", job, "--socket", sock, "--no-start",
                            "--job-id", str(k), "--quiet", "--timeout", "20"], check=True,
                           stdout=subprocess.DEVNULL)
            # A queued job is planned once the one before it has gone: drop the planned one.
            subprocess.run([gantryctl, "abort", "--socket", sock], check=True,
                           stdout=subprocess.DEVNULL)
    finally:
        d.send_signal(signal.SIGTERM)
        try:
            d.wait(timeout=10)
        except subprocess.TimeoutExpired:
            d.kill()
            d.wait()
    found = {}
    for m in PLANNED.finditer(open(log_path).read()):
        found[int(m.group(1))] = (float(m.group(4)), int(m.group(3)), float(m.group(2)))
    if len(found) != jobs:
        sys.exit(f"expected {jobs} planning lines, found {sorted(found)}:\n"
                 f"{open(log_path).read()[-2000:]}")
    return [found[k] for k in range(1, jobs + 1)]


def main():
    ap = argparse.ArgumentParser()
    here = os.path.dirname(os.path.abspath(__file__))
    build = os.path.join(here, "..", "build", "daemon")
    ap.add_argument("--gantryd", default=os.path.join(build, "gantryd"))
    ap.add_argument("--gantryctl", default=os.path.join(build, "gantryctl", "gantryctl"))
    ap.add_argument("--before", default="", help="another gantryd, run alternately with this one")
    ap.add_argument("--runs", type=int, default=10, help="fresh daemons of each binary")
    ap.add_argument("--jobs", type=int, default=3, help="the same job this many times per daemon")
    ap.add_argument("--budget", type=int, default=None, help="[planning] windowed_budget")
    ap.add_argument("--windowed", default="", help="[planning] windowed (auto, off)")
    ap.add_argument("--fifo", type=int, default=0,
                    help="start gantryd under chrt -f P (its planner thread then at SCHED_FIFO P)")
    a = ap.parse_args()
    demo = os.path.join(here, "..", "examples", "demo.toml")
    task = os.path.join(here, "..", "docs", "tasks", "pick_and_place.csv")
    binaries = ([a.before] if a.before else []) + [a.gantryd]
    labels = ["before", "now"] if a.before else ["this tree"]
    load = os.getloadavg()
    ms = [[[] for _ in range(a.jobs)] for _ in binaries]
    plans = [None for _ in binaries]
    with tempfile.TemporaryDirectory() as tmp:
        job = os.path.join(tmp, "pick.toml")
        with open(job, "w") as f:
            f.write(job_text(task))
        for _ in range(a.runs):
            for b, binary in enumerate(binaries):
                r = one_run(binary, a.gantryctl, demo, job, a.jobs, a.budget, a.windowed, a.fifo,
                            tmp)
                for k, (t, evaluations, total) in enumerate(r):
                    ms[b][k].append(t)
                plans[b] = f"{r[0][1]} evaluations, {r[0][2]:.4f} s"
    after = os.getloadavg()
    print(f"load average before {load[0]:.2f}, after {after[0]:.2f}"
          f"{f'; [planning] windowed_budget = {a.budget}' if a.budget is not None else ''}"
          f"{f'; [planning] windowed = {a.windowed}' if a.windowed else ''}"
          f"{f'; gantryd under chrt -f {a.fifo}' if a.fifo else ''}")
    print()
    print("| gantryd | job after start | daemons | planning_ms median | min | max | plan |")
    print("|---|---|---|---|---|---|---|")
    for b, label in enumerate(labels):
        for k in range(a.jobs):
            xs = ms[b][k]
            print(f"| {label} | {k + 1} | {len(xs)} | {statistics.median(xs):.2f} | "
                  f"{min(xs):.2f} | {max(xs):.2f} | {plans[b]} |")


if __name__ == "__main__":
    main()
