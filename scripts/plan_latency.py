#!/usr/bin/env python3
"""Planning time where the user meets it: `gantryctl plan`'s own planning_ms (its summary JSON),
one cold process per plan, and that process's whole wall time (fork to exit), for random
rest-to-rest point-to-point moves (random per-axis, asymmetric limits in job files) and for the
8-point pick-and-place task. Prints markdown (docs/planning.md).

    python3 scripts/plan_latency.py --moves 200 --repeats 30 [--fifo 50] [--before OTHER_GANTRYCTL]

With --before, every plan is run by both binaries in turn (the other one first, then this
tree's), so that both columns see the same load: side by side in one run.

The planner's own work for a point-to-point move is about 15 us; the rest of a cold process's
figure is first-touch cost (page faults, cold caches), so the figure depends on the machine more
than on the code: run it on the machine the numbers are for, and give the load. On a shared
machine the tail is other processes preempting gantryctl; --fifo P runs every gantryctl under
`chrt -f P` (SCHED_FIFO, needs the privilege) to measure the planner without them.
"""
import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time


def plan(gantryctl, args, summary, fifo):
    """The summary of one cold `gantryctl plan`, with the whole process's wall time (fork to
    exit, what the user waits for) added as wall_ms."""
    prefix = ["chrt", "-f", str(fifo)] if fifo else []
    t0 = time.perf_counter()
    subprocess.run([*prefix, gantryctl, "plan", *args, "--summary", summary, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    wall_ms = (time.perf_counter() - t0) * 1e3
    with open(summary) as f:
        s = json.load(f)
    s["wall_ms"] = wall_ms
    return s


def logu(rng, lo, hi):
    return lo * (hi / lo) ** rng.random()


def move_job(rng, path):
    """A random move in a 600 x 400 x 200 mm workspace, limits drawn per axis and direction."""
    a = [rng.uniform(0, 600), rng.uniform(0, 400), rng.uniform(0, 200)]
    b = [rng.uniform(0, 600), rng.uniform(0, 400), rng.uniform(0, 200)]
    lines = ['method = "5455"', f"points = [[{a[0]:.3f}, {a[1]:.3f}, {a[2]:.3f}], "
             f"[{b[0]:.3f}, {b[1]:.3f}, {b[2]:.3f}]]"]
    for axis in "xyz":
        lines.append(f"[limits.{axis}]")
        for key, lo, hi in (("velocity", 50, 1000), ("acceleration", 500, 20000),
                            ("jerk", 2000, 200000)):
            lines.append(f"{key} = [{-logu(rng, lo, hi):.3f}, {logu(rng, lo, hi):.3f}]")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def stats_row(name, xs, wall, extra=""):
    xs = sorted(xs)
    p99 = xs[min(len(xs) - 1, int(round(0.99 * (len(xs) - 1))))]
    return (f"| {name} | {len(xs)} | {statistics.median(xs):.3f} | {p99:.3f} | {xs[-1]:.3f} | "
            f"{xs[0]:.3f} | {statistics.median(wall):.2f} |{extra}")


PICK_JOBS = (
    ("pick-and-place (8 points), 5455, Table 2 limits, --windowed auto (default)",
     ["--points", "{task}", "--method", "5455", "--limits", "225,2400,2400"]),
    ("pick-and-place (8 points), 5455, Table 2 limits, --windowed off",
     ["--points", "{task}", "--method", "5455", "--limits", "225,2400,2400", "--windowed", "off"]),
    ("examples/pick-and-place.toml (default)", ["--job", "{example}"]),
    ("pick-and-place (8 points), 5455, Table 2 limits, --windowed-budget 20",
     ["--points", "{task}", "--method", "5455", "--limits", "225,2400,2400",
      "--windowed-budget", "20"]),
)


def supports(gantryctl, args):
    """Whether `gantryctl plan` knows every option in args (a binary from before an option was
    added gets n/a in its row instead of a refusal)."""
    text = subprocess.run([gantryctl, "plan", "--help"], capture_output=True, text=True).stdout
    return all(x in text for x in args if x.startswith("--"))


def main():
    ap = argparse.ArgumentParser()
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--gantryctl", default=os.path.join(here, "..", "build", "daemon", "gantryctl",
                                                        "gantryctl"))
    ap.add_argument("--before", default="", help="another gantryctl, run alternately with this one")
    ap.add_argument("--moves", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=30, help="runs of each pick-and-place job")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--fifo", type=int, default=0, help="SCHED_FIFO priority for gantryctl (0: off)")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    task = os.path.join(here, "..", "docs", "tasks", "pick_and_place.csv")
    example = os.path.join(here, "..", "examples", "pick-and-place.toml")
    binaries = ([a.before] if a.before else []) + [a.gantryctl]
    load = os.getloadavg()
    rows = []  # (name, [planning_ms per binary], [evaluations / total per binary])
    with tempfile.TemporaryDirectory() as tmp:
        summary = os.path.join(tmp, "s.json")
        job = os.path.join(tmp, "job.toml")
        p2p = [[] for _ in binaries]
        p2p_wall = [[] for _ in binaries]
        ratios = []
        for _ in range(a.moves):
            move_job(rng, job)
            for b, binary in enumerate(binaries):
                s = plan(binary, ["--job", job], summary, a.fifo)
                if s.get("planner") != "point_to_point":
                    sys.exit(f"expected the point-to-point planner, got {s.get('planner')}")
                p2p[b].append(s["planning_ms"])
                p2p_wall[b].append(s["wall_ms"])
                if b == len(binaries) - 1:
                    ratios.append(s["optimum_ratio"])
        rows.append(("random point-to-point moves, 5455, per-axis asymmetric limits", p2p,
                     p2p_wall, None))
        for name, args in PICK_JOBS:
            args = [x.format(task=task, example=example) for x in args]
            ms = [[] for _ in binaries]
            wall = [[] for _ in binaries]
            plans = [None for _ in binaries]
            known = [supports(binary, args) for binary in binaries]
            for _ in range(a.repeats):
                for b, binary in enumerate(binaries):
                    if not known[b]:
                        plans[b] = "n/a: this gantryctl has no such option"
                        continue
                    s = plan(binary, args, summary, a.fifo)
                    ms[b].append(s["planning_ms"])
                    wall[b].append(s["wall_ms"])
                    plans[b] = f"{s['evaluations']} evaluations, {s['total_time']:.6f} s, {s['mode']}"
            rows.append((name, ms, wall, plans))
    after = os.getloadavg()
    print(f"load average before {load[0]:.2f}, after {after[0]:.2f}"
          f"{f'; gantryctl at SCHED_FIFO {a.fifo}' if a.fifo else ''}")
    print()
    print("| job | gantryctl | cold processes | planning_ms median | p99 | max | min | "
          "whole process wall median [ms] | plan |")
    print("|---|---|---|---|---|---|---|---|---|")
    labels = ["before", "now"] if a.before else ["this tree"]
    for name, ms, wall, plans in rows:
        for b, label in enumerate(labels):
            extra = f" {plans[b]} |" if plans else " |"
            if not ms[b]:
                print(f"| {name} | {label} | 0 | | | | | |{extra}")
                continue
            print(stats_row(f"{name} | {label}", ms[b], wall[b], extra))
    print()
    print(f"point-to-point ratio to the jerk-limited optimum: median {statistics.median(ratios):.4f}, "
          f"worst {max(ratios):.4f}")


if __name__ == "__main__":
    main()
