#!/usr/bin/env python3
"""Runs gantryd's RT loop benchmark and cyclictest side by side, at the same SCHED_FIFO priority and
period, at the same time, and prints one markdown table (docs/benchmarks.md).

    python3 scripts/bench_rt.py --seconds 60 --periods 1000,250 --priority 80
"""
import argparse
import json
import os
import subprocess
import sys


def percentile_from_histogram(hist, total, q):
    acc = 0
    for us, n in enumerate(hist):
        acc += n
        if acc >= q * total:
            return us
    return len(hist) - 1


def run_pair(bench, period_us, seconds, priority):
    cyc = subprocess.Popen(
        ["cyclictest", "-m", "-q", "-p", str(priority), "-i", str(period_us), "-D", f"{seconds}s",
         "-h", "10000", "-t", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ours = subprocess.run(
        [bench, "--period-us", str(period_us), "--seconds", str(seconds), "--priority", str(priority)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, check=True)
    cout, cerr = cyc.communicate()
    if cyc.returncode != 0:
        sys.exit(f"cyclictest failed: {cerr}")
    loop = json.loads(ours.stdout.strip().splitlines()[-1])
    hist, overflows, cmin, cavg, cmax = [], 0, None, None, None
    for line in cout.splitlines():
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
    cyclic = {
        "min": cmin, "avg": cavg, "max": cmax,
        "p99": percentile_from_histogram(hist, total, 0.99),
        "p999": percentile_from_histogram(hist, total, 0.999),
        "cycles": total,
    }
    return loop, cyclic, ours.stderr.strip()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", default=os.path.join(os.path.dirname(__file__), "..", "build",
                                                    "tests", "bench", "rt_loop_bench"))
    ap.add_argument("--seconds", type=int, default=60)
    ap.add_argument("--periods", default="1000,250")
    ap.add_argument("--priority", type=int, default=80)
    a = ap.parse_args()
    print("| period | who | cycles | min [us] | avg [us] | p99 [us] | p99.9 [us] | max [us] | overruns | compute avg / p99 / max [us] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    ratios = []
    for p in [int(x) for x in a.periods.split(",")]:
        loop, cyc, warn = run_pair(a.bench, p, a.seconds, a.priority)
        l = loop["latency_us"]
        c = loop["compute_us"]
        rate = f"{1e6 / p:.0f} Hz"
        print(f"| {rate} | gantryd loop{'' if loop['realtime'] else ' (NOT FIFO)'} | {loop['cycles']} | "
              f"{l['min']:.0f} | {l['avg']:.0f} | {l['p99']:.0f} | {l['p999']:.0f} | {l['max']:.0f} | "
              f"{loop['overruns']} | {c['avg']:.1f} / {c['p99']:.0f} / {c['max']:.0f} |")
        print(f"| {rate} | cyclictest | {cyc['cycles']} | {cyc['min']} | {cyc['avg']} | {cyc['p99']} | "
              f"{cyc['p999']} | {cyc['max']} | - | - |")
        ratios.append((rate, l["p99"] / max(cyc["p99"], 1)))
        if warn:
            print(f"<!-- {warn} -->")
    print()
    for rate, r in ratios:
        print(f"- {rate}: loop p99 / cyclictest p99 = {r:.2f} (goal <= 1.1)")


if __name__ == "__main__":
    main()
