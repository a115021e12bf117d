"""Wavelength and the wheel's flights against v^2/g, in the DEM.

usage: python3 scripts/dem_wavelength.py OUT... [--window N] [--figure OUT.png]

Each OUT is a `washboard sweep` of sweeps/dem-wavelength.toml (one session
a speed, OUT/runs/*/session) after `washboard sweep collect OUT`; several
may be given (the speeds of the sweep split over several runs of it). For every
session and every window of N passes (default 50) it prints the medians
of scripts/dem_facts.py's per-pass facts (analyze's wavelength and
amplitude on patterned passes, the spectral wavelength and rms of the
40 mm-smoothed bed) and of the wheel's flights (median, and the
length-weighted mean sum l^2 / sum l), each also over the kinematic
length v^2/g. The paper says the saturated wavelength scales with v^2/g
because the saturated wheel flies ballistically from crest to crest, so
both the ripples and the flights are set against it here.

With --figure (matplotlib) it draws, against pass, the wavelengths over
v^2/g (analyze's and the spectral one, running medians over 9 passes)
and the smoothed bed rms, and, against v^2/g, the last window's
wavelengths and flights, over the last window that every session has,
with the line of proportionality through the origin fitted to each.
"""
import sys
from pathlib import Path

import pandas as pd

from dem_facts import closed_sessions, describe, flight_summary, flights, per_pass, window_summary

G = 9.81


def gather(outs, window):
    rows, series = [], []
    runs = closed_sessions(outs)
    for s in runs:
        d = describe(s)
        facts, _, _ = per_pass(s)
        fl = flights(s)
        kin_mm = 1000 * d["speed_m_s"] ** 2 / G
        n = int(facts["rotation"].max()) + 1
        for first in range(0, n - window + 1, window):
            last = first + window - 1
            w = {**window_summary(facts, first, last), **flight_summary(fl, first, last)}
            rows.append({"speed_m_s": d["speed_m_s"], "seed": d["seed"], "first": first,
                         "v2_over_g_mm": kin_mm, **w,
                         "lambda_over_L": w["wavelength_mm"] / kin_mm,
                         "spectral_over_L": w["spectral_wavelength_mm"] / kin_mm,
                         "flight_weighted_over_L": w["flight_weighted_mm"] / kin_mm})
        series.append((d, facts, kin_mm))
    return pd.DataFrame(rows), series


def proportional_fit(x, y):
    """Slope of y = a x through the origin, and its rms relative residual."""
    a = (x * y).sum() / (x * x).sum()
    return a, float((((y - a * x) / (a * x)) ** 2).mean() ** 0.5)


def draw(figure, table, series):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_l, ax_r, ax_k) = plt.subplots(3, 1, figsize=(8, 11))
    for d, f, kin in sorted(series, key=lambda t: t[0]["speed_m_s"]):
        label = f"{d['speed_m_s']:g} m/s (v^2/g = {kin:.0f} mm)"
        roll = lambda c, s: (s * f[c]).rolling(9, center=True, min_periods=3).median()
        line, = ax_l.plot(f["rotation"], roll("wavelength_m", 1000) / kin, lw=1.2, label=f"{label}: analyze")
        ax_l.plot(f["rotation"], roll("spectral_wavelength_mm", 1) / kin, ":", lw=1.2,
                  color=line.get_color(), label=f"{label}: spectral")
        ax_r.plot(f["rotation"], roll("smooth_rms_mm", 1), lw=1.2, color=line.get_color(), label=label)
    ax_l.set_ylabel("wavelength / (v^2/g)")
    ax_l.set_xlabel("pass")
    ax_l.legend(fontsize=7)
    ax_r.set_ylabel("bed rms, 40 mm running mean (mm)")
    ax_r.set_xlabel("pass")
    ax_r.legend(fontsize=7)
    # The last window every session has, so that all speeds are compared
    # after the same number of passes.
    common = table.groupby("speed_m_s")["first"].max().min()
    last = table[table["first"] == common]
    x = last["v2_over_g_mm"]
    for col, mark, name in (("wavelength_mm", "o", "wavelength, analyze"),
                            ("spectral_wavelength_mm", "s", "wavelength, spectral"),
                            ("flight_weighted_mm", "^", "wheel flight, length-weighted mean")):
        y = last[col]
        ok = y.notna()
        if ok.sum() >= 2:
            a, rel = proportional_fit(x[ok], y[ok])
            pts, = ax_k.plot(x[ok], y[ok], mark, label=f"{name}: {a:.2f} v^2/g (rms {100 * rel:.0f} %)")
            xs = pd.Series([0, x.max() * 1.1])
            ax_k.plot(xs, a * xs, "--", lw=0.8, color=pts.get_color())
    ax_k.set_xlabel("v^2/g (mm)")
    ax_k.set_ylabel(f"length (mm), passes {last['passes'].iloc[0]}")
    ax_k.set_xlim(left=0)
    ax_k.set_ylim(bottom=0)
    ax_k.legend(fontsize=8)
    for ax in (ax_l, ax_r, ax_k):
        ax.grid(alpha=0.3)
    fig.suptitle("DEM, 3 m box, 16 mm grains, 5 g wheel: wavelength and flights against v^2/g")
    fig.tight_layout()
    fig.savefig(figure, dpi=110)


def main(argv):
    figure, window, args = None, 50, []
    it = iter(argv)
    for a in it:
        if a == "--figure":
            figure = next(it)
        elif a == "--window":
            window = int(next(it))
        else:
            args.append(a)
    if not args:
        sys.exit(__doc__)
    table, series = gather([Path(a) for a in args], window)
    cols = ["speed_m_s", "passes", "pattern", "count", "wavelength_mm", "spectral_wavelength_mm",
            "amplitude_mm", "smooth_rms_mm", "airborne", "takeoffs_per_pass", "flight_mean_mm", "flight_median_mm",
            "flight_weighted_mm", "v2_over_g_mm", "lambda_over_L", "spectral_over_L", "flight_weighted_over_L"]
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    if figure:
        draw(figure, table, series)


if __name__ == "__main__":
    main(sys.argv[1:])
