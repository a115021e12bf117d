"""Drift and ripple metrics of the four corners of sweeps/dem-active-zone-drift.toml.

usage: python3 scripts/dem_active_zone_drift.py OUT [--lag N]

OUT is a `washboard sweep` of sweeps/dem-active-zone-drift.toml after
`washboard sweep collect OUT`: the hierarchy scene with and without the
active zone, with 8 and 16 mm grains. For each session it prints, over
the second half of its passes, analyze's median count, wavelength,
amplitude and drift (patterned passes), the 40 mm-smoothed bed rms, and
the lagged drift of scripts/dem_facts.py over N passes (default 3: a lag
whose shift passes half a wavelength aliases) on all passes; then the
effect of each switch on each metric: the active zone at either grain
size, the grain size with and without the active zone. Needs pandas,
numpy, pyarrow.
"""
import sys
from pathlib import Path

import pandas as pd

from dem_facts import describe, lagged_drift_mm_per_pass, per_pass, window_summary


def main(argv):
    lag, args = 3, []
    it = iter(argv)
    for a in it:
        if a == "--lag":
            lag = int(next(it))
        else:
            args.append(a)
    if len(args) != 1:
        sys.exit(__doc__)
    rows = []
    for run in sorted(Path(args[0]).glob("runs/*/session")):
        if not (run / "profiles.parquet").exists():
            continue
        d = describe(run)
        facts, smoothed, x = per_pass(run)
        n = len(facts)
        rows.append({"active_zone": d["active_zone"], "grain_mm": d["grain_mm"], "passes": n,
                     **window_summary(facts, n // 2, n - 1),
                     "lagged_drift_mm_per_pass": lagged_drift_mm_per_pass(smoothed, x, lag)})
    if not rows:
        sys.exit(f"no finished session under {args[0]}/runs")
    t = pd.DataFrame(rows).sort_values(["grain_mm", "active_zone"])
    cols = ["grain_mm", "active_zone", "passes", "pattern", "count", "wavelength_mm", "amplitude_mm",
            "smooth_rms_mm", "drift_mm_per_pass", "lagged_drift_mm_per_pass", "airborne"]
    with pd.option_context("display.width", 220, "display.max_columns", 20):
        print(f"metrics over the second half of the passes; lagged drift over {lag} passes, all passes")
        print(t[cols].to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    metrics = ["count", "wavelength_mm", "amplitude_mm", "smooth_rms_mm", "drift_mm_per_pass",
               "lagged_drift_mm_per_pass"]
    key = {(r["grain_mm"], r["active_zone"]): r for _, r in t.iterrows()}
    effects = []
    for g in sorted({k[0] for k in key}):
        if (g, False) in key and (g, True) in key:
            effects.append((f"active zone, {g:g} mm grains", key[(g, True)], key[(g, False)]))
    for az in (False, True):
        gs = sorted(g for g, a in key if a == az)
        if len(gs) == 2:
            effects.append((f"grains {gs[0]:g} -> {gs[1]:g} mm, active zone {'on' if az else 'off'}",
                            key[(gs[1], az)], key[(gs[0], az)]))
    if effects:
        print("\neffect of one switch (with minus without, or coarse minus fine)")
        print(pd.DataFrame([{"switch": name, **{m: a[m] - b[m] for m in metrics}} for name, a, b in effects])
              .to_string(index=False, float_format=lambda v: f"{v:+.3g}"))


if __name__ == "__main__":
    main(sys.argv[1:])
