#!/usr/bin/env python3
"""Charts the analysis benchmark: error against time per rotation for every
method (one panel per metric), and the failure map (error over tolerance
as noise, jitter, patch size and harmonics grow).

    cargo run --release -p washboard-analysis --example bench -- --csv docs
    python3 scripts/plot_analysis_bench.py docs

Needs matplotlib. (A stopgap until crates/plot draws the bench charts.)
"""
import csv
import math
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def number(s):
    try:
        v = float(s)
        return v if math.isfinite(v) else None
    except ValueError:
        return None


def speed_accuracy(rows, dst):
    by_metric = defaultdict(list)
    for r in rows:
        err, t = number(r["rms_error"]), number(r["time_per_rotation_us"])
        if err is not None and t is not None and r["class"] != "baseline":
            by_metric[(r["metric"], r["error_unit"])].append(
                (t, err, r["method"], r["class"], number(r["crb_ratio"]), r["case"])
            )
    baseline = [number(r["time_per_rotation_us"]) for r in rows if r["class"] == "baseline"]
    panels = sorted(by_metric)
    cols = 3
    rows_n = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.6 * cols, 3.6 * rows_n), dpi=110, squeeze=False)
    for ax, key in zip(axes.flat, panels):
        metric, unit = key
        points = by_metric[key]
        positive = [p[1] for p in points if p[1] > 0]
        # An exact method (zero error) is drawn at a floor below the rest.
        floor = min(positive) / 10 if positive else 1e-3
        for t, err, method, cls, crb, case in points:
            marker = "o" if cls == "fast" else "s"
            label = f"{method} ({cls})" + (f", {crb:.2f}x sqrtCRB" if crb else "") + ("  [exact: 0]" if err == 0 else "")
            label += f"\n  on {case}"
            ax.loglog([t], [err if err > 0 else floor], marker, markersize=8, label=label)
        if baseline and baseline[0]:
            ax.axvline(baseline[0], color="grey", linestyle=":", label="one real FFT")
        ax.axvline(200, color="red", linestyle="--", alpha=0.5, label="200 us budget")
        ax.set_title(metric, fontsize=10)
        ax.set_xlabel("time per rotation (us), N = 4096")
        ax.set_ylabel(f"RMS error ({unit})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5, loc="best")
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle("analysis methods: accuracy against speed (synthetic truth)")
    fig.tight_layout()
    fig.savefig(dst)
    print(f"wrote {dst}")


def failure_map(rows, dst):
    by_axis = defaultdict(lambda: defaultdict(list))
    for r in rows:
        v, e, tol = number(r["value"]), number(r["error"]), number(r["tolerance"])
        if v is None or tol is None or tol <= 0:
            continue
        ratio = e / tol if e is not None else float("nan")
        by_axis[r["axis"]][r["method"]].append((v, ratio))
    axes_names = sorted(by_axis)
    fig, axes = plt.subplots(1, len(axes_names), figsize=(4.8 * len(axes_names), 3.8), dpi=110, squeeze=False)
    for ax, name in zip(axes.flat, axes_names):
        for method, pts in sorted(by_axis[name].items()):
            pts.sort()
            ax.plot([p[0] for p in pts], [max(p[1], 1e-3) for p in pts], "o-", label=method, markersize=4)
        ax.axhline(1.0, color="red", linestyle="--", label="tolerance")
        ax.set_yscale("log")
        ax.set_xlabel(name.replace("_", " "))
        ax.set_ylabel("error / tolerance (0 drawn at 1e-3)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5)
    fig.suptitle("failure map: where each method's error passes its tolerance")
    fig.tight_layout()
    fig.savefig(dst)
    print(f"wrote {dst}")


def main(d):
    d = Path(d)
    speed_accuracy(list(csv.DictReader(open(d / "analysis_bench.csv"))), d / "analysis_speed_accuracy.png")
    failure_map(list(csv.DictReader(open(d / "analysis_failure_map.csv"))), d / "analysis_failure_map.png")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs")
