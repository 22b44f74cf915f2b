#!/usr/bin/python3
"""Plots of the paper comparison (docs/planning.md) from the CSVs of tests/bench/paper_comparison.

Usage:
  build-plan/tests/bench/paper_comparison OUT_DIR
  /usr/bin/python3 scripts/plot_comparison.py OUT_DIR [DOCS_DIR]

Writes into DOCS_DIR (default: docs/ next to this script):
  comparison_<task>_<axis>.png  position, velocity, acceleration and jerk of one axis for all four
                                methods (the paper's Figures 2-5 show the same for its tasks)
  comparison_time.png           total time per task and method (the paper's Figure 6)
  comparison_jerk_integral.png  integral of the squared jerk per task and method (Figure 7)
"""

import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

METHODS = ["434", "445", "545", "5455"]
TASKS = ["pick_and_place", "triangle", "square", "circle"]
# The axis shown per task: the one that moves most.
AXIS = {"pick_and_place": "z", "triangle": "x", "square": "x", "circle": "x"}
QUANTITIES = [("p", "position [mm]"), ("v", "velocity [mm/s]"),
              ("a", "acceleration [mm/s$^2$]"), ("j", "jerk [mm/s$^3$]")]
LIMITS = {"v": 225.0, "a": 2400.0, "j": 2400.0}


def read_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0].keys()}


def profile_figure(data_dir, docs_dir, task):
    axis = AXIS[task]
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for m in METHODS:
        path = os.path.join(data_dir, f"{task}_{m}.csv")
        if not os.path.exists(path):
            continue
        c = read_columns(path)
        for ax, (q, label) in zip(axes, QUANTITIES):
            ax.plot(c["t"], c[q + axis], label=m, linewidth=1.2)
            ax.set_ylabel(label)
    for ax, (q, _) in zip(axes, QUANTITIES):
        if q in LIMITS:
            for s in (1, -1):
                ax.axhline(s * LIMITS[q], color="grey", linestyle=":", linewidth=0.8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(title="method", ncol=4, loc="best")
    axes[0].set_title(f"{task.replace('_', ' ')}: axis {axis}, Table 2 limits")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    out = os.path.join(docs_dir, f"comparison_{task}_{axis}.png")
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def bar_figure(summary, docs_dir, column, ylabel, name, log=False):
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.2
    for i, m in enumerate(METHODS):
        values = [summary.get((t, m), {}).get(column, 0.0) for t in TASKS]
        xs = [k + (i - 1.5) * width for k in range(len(TASKS))]
        ax.bar(xs, values, width, label=m)
    ax.set_xticks(range(len(TASKS)))
    ax.set_xticklabels([t.replace("_", " ") for t in TASKS])
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.legend(title="method", ncol=4)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    out = os.path.join(docs_dir, name)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    data_dir = sys.argv[1]
    docs_dir = sys.argv[2] if len(sys.argv) > 2 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "docs")
    summary = {}
    with open(os.path.join(data_dir, "summary.csv"), newline="") as f:
        for r in csv.DictReader(f):
            summary[(r["task"], r["method"])] = {k: float(v) for k, v in r.items()
                                                 if k not in ("task", "method")}
    written = [profile_figure(data_dir, docs_dir, t) for t in TASKS]
    written.append(bar_figure(summary, docs_dir, "total_s", "total time [s]",
                              "comparison_time.png"))
    written.append(bar_figure(summary, docs_dir, "jerk_integral",
                              "integral of j$^2$ dt, all axes [mm$^2$/s$^5$]",
                              "comparison_jerk_integral.png", log=True))
    for w in written:
        print(os.path.normpath(w))
    return 0


if __name__ == "__main__":
    sys.exit(main())
