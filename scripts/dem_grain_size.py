"""Grain size against the seed-to-seed spread, in the DEM.

usage: python3 scripts/dem_grain_size.py OUT [--figure OUT.png]

OUT holds a `washboard sweep` of sweeps/dem-grain-size.toml (level 3,
16 mm grains, several seeds: OUT/runs/*/session) after `washboard sweep
collect OUT`, and one or more level-2 sessions (8 mm grains) at
OUT/level2-seed*/ after `washboard analyze`. For every session it prints
the medians of the per-pass facts of scripts/dem_facts.py over the two
halves of the shortest level-2 run (all sessions over the same passes;
0-49 and 50-99 without a level-2 session) and the lagged drift (3
passes) over those passes; then, for
each metric and window, the level-3 seeds' mean and standard deviation
and how far each level-2 session lies from that mean in those standard
deviations. A level-2 value within about two of them is what "grain size
changes nothing beyond the statistics" predicts; with four seeds the
standard deviation is itself uncertain by about 40 %.

With --figure (matplotlib) it draws, against pass, the smoothed bed rms,
analyze's amplitude, wavelength, count and drift (running medians over 9
passes), the level-3 seeds thin and the level-2 sessions thick.
"""
import math
import sys
from pathlib import Path

import pandas as pd

from dem_facts import describe, lagged_drift_mm_per_pass, per_pass, window_summary

METRICS = ("pattern", "count", "wavelength_mm", "spectral_wavelength_mm", "amplitude_mm",
           "smooth_rms_mm", "rms_mm", "drift_mm_per_pass", "lagged_drift_mm_per_pass", "airborne")
# Short: a lag whose shift passes half a wavelength aliases (8 mm grains
# drift 15-25 mm a pass on wavelengths of about 300 mm).
LAG = 3


def gather(out):
    sessions = [(3, r / "session") for r in sorted((out / "runs").glob("*")) if (r / "session").is_dir()]
    sessions += [(2, s) for s in sorted(out.glob("level2-seed*")) if s.is_dir()]
    if not sessions:
        sys.exit(f"no sessions under {out}/runs/*/session or {out}/level2-seed*")
    loaded = [(level, describe(s), *per_pass(s)) for level, s in sessions]
    fine = [len(f) for level, _, f, _, _ in loaded if level == 2]
    n = min(fine) if fine else 100
    windows = ((0, n // 2 - 1), (n // 2, n - 1))
    rows, series = [], []
    for level, d, facts, smoothed, x in loaded:
        drift = lagged_drift_mm_per_pass(smoothed[:n], x, LAG)
        for first, last in windows:
            if facts["rotation"].max() < last:
                continue
            rows.append({"level": level, "seed": d["seed"], "grain_mm": d["grain_mm"],
                         "speed_m_s": d["speed_m_s"], **window_summary(facts, first, last),
                         "lagged_drift_mm_per_pass": drift})
        series.append((level, d, facts))
    return pd.DataFrame(rows), series, n


def compare(table):
    lines = []
    for passes, w in table.groupby("passes", sort=False):
        ref = w[w["level"] == 3]
        for _, row in w[w["level"] == 2].iterrows():
            for m in METRICS:
                mean, sd = ref[m].mean(), ref[m].std()
                z = (row[m] - mean) / sd if sd > 0 else math.nan
                lines.append({"passes": passes, "metric": m, "level3_mean": mean, "level3_sd": sd,
                              "level3_seeds": len(ref), "level2": row[m], "level2_seed": row["seed"],
                              "z": z})
    return pd.DataFrame(lines)


def draw(figure, series, n):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (("smooth_rms_mm", 1, "bed rms, 40 mm running mean (mm)"),
              ("amplitude_m", 1000, "amplitude, analyze (mm)"),
              ("wavelength_m", 1000, "wavelength, analyze (mm)"),
              ("ripple_count", 1, "ripple count, analyze"),
              ("drift_m_per_rotation", 1000, "drift, analyze (mm/pass)"))
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 13), sharex=True)
    for level, d, f in series:
        for ax, (col, scale, label) in zip(axes, panels):
            y = (scale * f[col]).rolling(9, center=True, min_periods=3).median()
            if level == 3:
                ax.plot(f["rotation"], y, lw=0.9, alpha=0.8,
                        label=f"16 mm grains (level 3), seed {d['seed']}")
            else:
                ax.plot(f["rotation"], y, "k-", lw=2.2,
                        label=f"8 mm grains (level 2), seed {d['seed']}")
            ax.set_ylabel(label)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.axvspan(n - 0.5, max(len(f) for _, _, f in series) - 0.5, color="0.92", zorder=0)
    axes[0].legend(fontsize=7, ncol=3, loc="lower right")
    axes[-1].set_xlabel("pass")
    fig.suptitle("DEM, 3 m box, 5 g wheel at 2 m/s: 8 mm against 16 mm grains\n"
                 "running medians over 9 passes; analyze's metrics on patterned passes;\n"
                 f"compared over passes 0-{n - 1} (unshaded)", fontsize=11)
    fig.tight_layout()
    fig.savefig(figure, dpi=110)


def main(argv):
    figure, args = None, []
    it = iter(argv)
    for a in it:
        if a == "--figure":
            figure = next(it)
        else:
            args.append(a)
    if len(args) != 1:
        sys.exit(__doc__)
    table, series, n = gather(Path(args[0]))
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(table.drop(columns=["speed_m_s"]).to_string(index=False, float_format=lambda v: f"{v:.3g}"))
        print()
        c = compare(table)
        if len(c):
            print("level 2 against the level-3 seeds (z: level 2 minus the seeds' mean, in their sd)")
            print(c.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
        else:
            print("no level-2 session to compare")
    if figure:
        draw(figure, series, n)


if __name__ == "__main__":
    main(sys.argv[1:])
