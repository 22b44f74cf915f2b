#!/usr/bin/env python3
"""Plots a gantryd run, planned versus executed per axis.

The CSV is either the job trace of `gantryctl trace --out run.csv` (docs/trace.md: per cycle the
commanded p, v, a, j, the target and the drive's actual position; lines starting with '#' say
what the trace holds) or the older record of `gantryd --record DIR` (DIR/run.csv). For a trace
the plot shows, per axis, commanded against actual position, and the following error; for a
record, position and jerk, the executed jerk being the third finite difference of the targets
the drives received over a 25-cycle stencil (the quantisation to counts smoothed).

    /usr/bin/python3 scripts/plot_run.py out/run.csv out/run.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(src):
    with open(src) as f:
        comments = [l[1:].strip() for l in f if l.startswith("#")]
        f.seek(0)
        rows = list(csv.DictReader(l for l in f if not l.startswith("#")))
    return comments, rows


def number(text):
    return float(text) if text != "" else float("nan")


def position_panel(ax, t, name, planned, planned_label, actual, actual_label):
    """The left panel of an axis: planned (commanded) against actual position."""
    ax.plot(t, planned, label=planned_label, lw=2)
    ax.plot(t, actual, label=actual_label, lw=1)
    ax.set_ylabel(f"{name} position [mm]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)


def plot_trace(comments, rows, fig_title):
    t = [float(r["t"]) for r in rows]
    axes = [k[: -len("_following_error")] for k in rows[0] if k.endswith("_following_error")]
    fig, grid = plt.subplots(len(axes), 2, figsize=(12, 3.2 * len(axes)), sharex=True, squeeze=False)
    for i, a in enumerate(axes):
        commanded = [float(r[a + "_p"]) for r in rows]
        actual = [number(r[a + "_actual"]) for r in rows]
        error = [number(r[a + "_following_error"]) for r in rows]
        position_panel(grid[i][0], t, a, commanded, "commanded (planned)", actual,
                       "actual (drive, next SYNC)")
        ax = grid[i][1]
        ax.plot(t, error, lw=0.8, color="tab:red")
        ax.set_ylabel(f"{a} following error [mm]")
        ax.grid(alpha=0.3)
    grid[-1][0].set_xlabel("t [s]")
    grid[-1][1].set_xlabel("t [s]")
    fig.suptitle(fig_title + ("\n" + "; ".join(comments) if comments else ""), fontsize=10)
    return fig


def plot_record(rows, fig_title):
    t = [float(r["t"]) for r in rows]
    axes = [k[: -len("_planned")] for k in rows[0] if k.endswith("_planned")]
    fig, grid = plt.subplots(len(axes), 2, figsize=(12, 3.2 * len(axes)), sharex=True, squeeze=False)
    for i, a in enumerate(axes):
        planned = [float(r[a + "_planned"]) for r in rows]
        target = [float(r[a + "_target"]) for r in rows]
        actual = [float(r[a + "_actual"]) for r in rows]
        jerk = [float(r[a + "_planned_jerk"]) for r in rows]
        position_panel(grid[i][0], t, a, planned, "planned", actual, "executed (drive actual)")
        # Third difference over a stencil of H cycles: one count of quantisation then costs
        # (count / (H dt)^3) of jerk instead of (count / dt^3).
        H = 25
        fd_t, fd_j = [], []
        for k in range(len(t) - 3 * H):
            h = t[k + H] - t[k]
            if h <= 0 or abs((t[k + 3 * H] - t[k]) - 3 * h) > 1e-9:
                continue  # the last, shorter sample
            d3 = target[k + 3 * H] - 3 * target[k + 2 * H] + 3 * target[k + H] - target[k]
            fd_t.append(t[k] + 1.5 * h)
            fd_j.append(d3 / h**3)
        ax = grid[i][1]
        ax.plot(fd_t, fd_j, label=f"executed (3rd difference of targets, {H} cycles)", lw=0.6, alpha=0.7)
        ax.plot(t, jerk, label="planned", lw=2)
        ax.set_ylabel(f"{a} jerk [mm/s^3]")
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    grid[-1][0].set_xlabel("t [s]")
    grid[-1][1].set_xlabel("t [s]")
    fig.suptitle(fig_title)
    return fig


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "out/run.csv"
    dst = sys.argv[2] if len(sys.argv) > 2 else src.rsplit(".", 1)[0] + ".png"
    comments, rows = read(src)
    if not rows:
        sys.exit(f"plot_run.py: {src}: no rows to plot" + (f" ({comments[0]})" if comments else ""))
    if any(k.endswith("_following_error") for k in rows[0]):
        fig = plot_trace(comments, rows, "commanded vs actual position, following error")
    else:
        fig = plot_record(rows, "gantryd: planned vs executed")
    fig.tight_layout()
    fig.savefig(dst, dpi=110)
    print(f"wrote {dst}")


if __name__ == "__main__":
    main()
