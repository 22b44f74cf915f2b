#!/usr/bin/env python3
"""Compares gantryd's RT loop with cyclictest, at the same SCHED_FIFO priority and period, in
several pairs of runs that alternate (loop then cyclictest, then cyclictest then loop, ...), one
program at a time, and prints markdown (docs/benchmarks.md): every run, and per period the median
of the pairs' p99 ratios (loop / cyclictest) with their spread.

One run decides nothing on a shared VM (two 60 s runs side by side gave ratios of 2.40 and 0.35):
the load drifts from minute to minute, so each pair's two runs are back to back, the order flips
from pair to pair, and the median over the pairs is the figure.

    python3 scripts/bench_rt.py --pairs 5 --seconds 12 --periods 1000,250 --priority 80
"""
import argparse
import json
import os
import statistics
import subprocess
import sys


def percentile_from_histogram(hist, total, q):
    acc = 0
    for us, n in enumerate(hist):
        acc += n
        if acc >= q * total:
            return us
    return len(hist) - 1


def run_loop(bench, period_us, seconds, priority):
    ours = subprocess.run(
        [bench, "--period-us", str(period_us), "--seconds", str(seconds), "--priority", str(priority)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, check=True)
    loop = json.loads(ours.stdout.strip().splitlines()[-1])
    return loop, ours.stderr.strip()


def run_cyclictest(period_us, seconds, priority):
    cyc = subprocess.run(
        ["cyclictest", "-m", "-q", "-p", str(priority), "-i", str(period_us), "-D", f"{seconds}s",
         "-h", "10000", "-t", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if cyc.returncode != 0:
        sys.exit(f"cyclictest failed: {cyc.stderr}")
    hist, overflows, cmin, cavg, cmax = [], 0, None, None, None
    for line in cyc.stdout.splitlines():
        if line.startswith("#"):
            if "Min Latencies" in line:
                cmin = int(line.split(":")[1])
            elif "Avg Latencies" in line:
                cavg = int(line.split(":")[1])
            elif "Max Latencies" in line:
                cmax = int(line.split(":")[1])
            elif "Histogram Overflows" in line:
                overflows = int(line.split(":")[1])
            continue
        parts = line.split()
        if len(parts) == 2 and parts[0].isdigit():
            hist.append(int(parts[1]))
    total = sum(hist) + overflows
    return {
        "min": cmin, "avg": cavg, "max": cmax,
        "p99": percentile_from_histogram(hist, total, 0.99),
        "p999": percentile_from_histogram(hist, total, 0.999),
        "cycles": total,
    }


def quartiles(xs):
    xs = sorted(xs)
    if len(xs) < 2:
        return xs[0], xs[0]
    q = statistics.quantiles(xs, n=4, method="inclusive")
    return q[0], q[2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", default=os.path.join(os.path.dirname(__file__), "..", "build",
                                                    "tests", "bench", "rt_loop_bench"))
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--seconds", type=int, default=12, help="length of every single run")
    ap.add_argument("--periods", default="1000,250")
    ap.add_argument("--priority", type=int, default=80)
    a = ap.parse_args()
    if a.pairs < 1 or a.seconds < 1:
        sys.exit("--pairs and --seconds must be at least 1")
    periods = [int(x) for x in a.periods.split(",")]
    total_s = a.pairs * 2 * a.seconds * len(periods)
    load_before = os.getloadavg()
    print(f"{a.pairs} pairs of {a.seconds} s runs per period, {total_s} s in all; "
          f"load average before: {load_before[0]:.2f} / {load_before[1]:.2f} / {load_before[2]:.2f}")
    print()
    print("| period | pair | who | cycles | min [us] | avg [us] | p99 [us] | p99.9 [us] | max [us] | "
          "overruns | compute avg / p99 / max [us] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    summary = []
    for p in periods:
        rate = f"{1e6 / p:.0f} Hz"
        ratios = []
        for i in range(a.pairs):
            loop_first = i % 2 == 0
            order = ["loop", "cyclictest"] if loop_first else ["cyclictest", "loop"]
            loop = cyc = None
            warn = ""
            for who in order:
                if who == "loop":
                    loop, warn = run_loop(a.bench, p, a.seconds, a.priority)
                else:
                    cyc = run_cyclictest(p, a.seconds, a.priority)
            for who in order:
                if who == "loop":
                    l, c = loop["latency_us"], loop["compute_us"]
                    print(f"| {rate} | {i + 1} | gantryd loop{'' if loop['realtime'] else ' (NOT FIFO)'} | "
                          f"{loop['cycles']} | {l['min']:.0f} | {l['avg']:.0f} | {l['p99']:.0f} | "
                          f"{l['p999']:.0f} | {l['max']:.0f} | {loop['overruns']} | "
                          f"{c['avg']:.1f} / {c['p99']:.0f} / {c['max']:.0f} |")
                else:
                    print(f"| {rate} | {i + 1} | cyclictest | {cyc['cycles']} | {cyc['min']} | "
                          f"{cyc['avg']} | {cyc['p99']} | {cyc['p999']} | {cyc['max']} | - | - |")
            if warn:
                print(f"<!-- {warn} -->")
            ratios.append(loop["latency_us"]["p99"] / max(cyc["p99"], 1))
            sys.stdout.flush()
        summary.append((rate, ratios))
    load_after = os.getloadavg()
    print()
    print(f"load average after: {load_after[0]:.2f} / {load_after[1]:.2f} / {load_after[2]:.2f}")
    print()
    print("| period | pairs | p99 ratio loop / cyclictest: median | quartiles | min - max | per pair |")
    print("|---|---|---|---|---|---|")
    for rate, ratios in summary:
        q1, q3 = quartiles(ratios)
        print(f"| {rate} | {len(ratios)} | **{statistics.median(ratios):.2f}** | {q1:.2f} - {q3:.2f} | "
              f"{min(ratios):.2f} - {max(ratios):.2f} | {', '.join(f'{r:.2f}' for r in ratios)} |")
    print()
    print("(goal: median <= 1.1)")


if __name__ == "__main__":
    main()
