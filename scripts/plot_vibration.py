#!/usr/bin/python3
"""Bar chart of the residual vibration per task and method (docs/vibration.md).

Usage:
  build/tests/bench/vibration_bench OUT_DIR
  /usr/bin/python3 scripts/plot_vibration.py OUT_DIR [DOCS_DIR]

Reads OUT_DIR/residual.csv and writes DOCS_DIR/vibration_residual.png (DOCS_DIR defaults to docs/
next to this script): one panel per mode frequency, the largest residual over the axes per task
and method, on a log scale (a residual below 0.01 um is drawn at 0.01 um).
"""

import csv
import os
import sys
from collections import OrderedDict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    out_dir = sys.argv[1]
    docs = sys.argv[2] if len(sys.argv) > 2 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "docs")
    rows = list(csv.DictReader(open(os.path.join(out_dir, "residual.csv"))))
    if not rows:
        print("plot_vibration: residual.csv is empty", file=sys.stderr)
        return 1
    modes = list(OrderedDict.fromkeys(float(r["mode_hz"]) for r in rows))
    tasks = list(OrderedDict.fromkeys(r["task"] for r in rows))
    methods = list(OrderedDict.fromkeys(r["method"] for r in rows))
    fig, axes = plt.subplots(len(modes), 1, figsize=(11, 3.6 * len(modes)), squeeze=False)
    width = 0.8 / len(methods)
    for panel, f in zip(axes[:, 0], modes):
        for k, m in enumerate(methods):
            xs, ys = [], []
            for i, t in enumerate(tasks):
                for r in rows:
                    if r["task"] == t and r["method"] == m and float(r["mode_hz"]) == f:
                        xs.append(i + (k - (len(methods) - 1) / 2) * width)
                        ys.append(max(0.01, max(float(r[c]) for c in ("rx_um", "ry_um", "rz_um"))))
            panel.bar(xs, ys, width, label=m)
        panel.set_yscale("log")
        panel.set_xticks(range(len(tasks)))
        panel.set_xticklabels(tasks)
        panel.set_ylabel("residual, worst axis [um]")
        panel.set_title(f"mode {f:g} Hz, damping {rows[0]['damping']}")
        panel.grid(axis="y", which="both", alpha=0.3)
    axes[0, 0].legend(ncol=3, fontsize=8)
    fig.tight_layout()
    path = os.path.join(docs, "vibration_residual.png")
    fig.savefig(path, dpi=90)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
