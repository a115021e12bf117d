"""Critical speed of a DEM speed sweep, two ways, seed by seed.

usage: python3 scripts/dem_vc_rms.py SWEEP_DIR [--skip N] [--figure OUT.png]

SWEEP_DIR is a `washboard sweep` directory (e.g. of sweeps/dem-vc.toml)
after `washboard sweep collect SWEEP_DIR`. For every run in
SWEEP_DIR/runs/ it reads the speed and seed from the run's scene.toml and:

- the bed rms of each pass: the standard deviation of the pass's profile
  (session/profiles.parquet) about its mean, which does not depend on
  `analyze` finding a pattern;
- its growth per pass: the least-squares slope of the rms against pass
  over the passes from --skip on (default 20: the first passes are the
  settled bed's first smoothing under the wheel), with the slope's naive
  standard error (residuals taken as independent; successive passes are
  not, so it is a lower bound);
- analyze's saturated amplitude (session/analysis/summary.json: the mean
  over the last quarter of the passes, a pass without a pattern counted
  as 0) and the fraction of those passes with a pattern.

Then, for each seed alone and for all seeds together:

- v_c (rms): the speed at which the rms slope, linearly interpolated in
  speed, last crosses zero going up (above it every run's bed roughens);
- v_c (hinge): the fit `sweep collect` makes, A^2 = b + a max(0, v - v_c),
  redone here (the same least squares, grid and golden-section search,
  and Gauss-Newton one-sigma as crates/analysis/src/sweep.rs); for all
  seeds together it is checked against SWEEP_DIR/sweep.json.

With --figure (matplotlib) it draws the rms against pass for every run,
the rms slope against speed and the saturated amplitude against speed
with the pooled hinge fit and its one-sigma band, seeds distinguished.
Needs pandas and pyarrow.
"""
import json
import math
import sys
import tomllib
from pathlib import Path

import pandas as pd


def fit_fixed(pts, vc):
    n = len(pts)
    su = suu = sy = suy = 0.0
    for v, y in pts:
        u = max(0.0, v - vc)
        su += u
        suu += u * u
        sy += y
        suy += u * y
    det = n * suu - su * su
    if not abs(det) > 1e-300:
        return None
    a = (n * suy - su * sy) / det
    b = (sy - a * su) / n
    sse = sum((y - b - a * max(0.0, v - vc)) ** 2 for v, y in pts)
    return b, a, sse


def fit_critical_speed(points):
    """Port of washboard_analysis::fit_critical_speed: (v, A) points."""
    pts = [(v, a * a) for v, a in points if math.isfinite(v) and math.isfinite(a)]
    if len(pts) < 4:
        return None
    speeds = sorted(p[0] for p in pts)
    if not speeds[-1] > speeds[0]:
        return None
    lo, hi = speeds[0], speeds[-2]

    def sse_at(vc):
        f = fit_fixed(pts, vc)
        return math.inf if f is None else f[2]

    steps = 400
    best = (lo, math.inf)
    for s in range(steps + 1):
        vc = lo + (hi - lo) * s / steps
        e = sse_at(vc)
        if e < best[1]:
            best = (vc, e)
    h = (hi - lo) / steps
    a, b = max(best[0] - h, lo), min(best[0] + h, hi)
    g = 0.618033988749895
    for _ in range(60):
        c = b - g * (b - a)
        d = a + g * (b - a)
        if sse_at(c) < sse_at(d):
            b = d
        else:
            a = c
    vc = 0.5 * (a + b)
    f = fit_fixed(pts, vc)
    if f is None:
        return None
    base, slope, sse = f
    below = sum(1 for p in pts if p[0] < vc)
    above = sum(1 for p in pts if p[0] > vc)
    if below < 1 or above < 2 or not slope > 0.0:
        return None
    jtj = [[0.0] * 3 for _ in range(3)]
    for v, _ in pts:
        u = max(0.0, v - vc)
        j = [1.0, u, -slope if v > vc else 0.0]
        for r in range(3):
            for c in range(3):
                jtj[r][c] += j[r] * j[c]
    inv = invert3(jtj)
    dof = len(pts) - 3
    if inv is None or dof <= 0:
        return None
    var = sse / dof * inv[2][2]
    if not (var >= 0.0 and math.isfinite(var)):
        return None
    return {"v_c": vc, "sigma": math.sqrt(var), "a": slope, "b": base}


def invert3(m):
    det = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
           - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
           + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    if not (abs(det) > 1e-300 and math.isfinite(det)):
        return None
    r = [[0.0] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(3):
            a0, a1 = (j + 1) % 3, (j + 2) % 3
            b0, b1 = (i + 1) % 3, (i + 2) % 3
            r[i][j] = (m[a0][b0] * m[a1][b1] - m[a0][b1] * m[a1][b0]) / det
    return r


def ols(x, y):
    """Slope of y on x and its naive standard error."""
    n = len(x)
    if n < 3:
        return math.nan, math.nan
    mx, my = sum(x) / n, sum(y) / n
    sxx = sum((a - mx) ** 2 for a in x)
    slope = sum((a - mx) * (b - my) for a, b in zip(x, y)) / sxx
    resid = [b - my - slope * (a - mx) for a, b in zip(x, y)]
    se = math.sqrt(sum(r * r for r in resid) / (n - 2) / sxx)
    return slope, se


def rising_crossing(points):
    """Speed where y(v), interpolated linearly, last goes from <= 0 to > 0.

    Returns (v, note): v is None when every y is > 0 (below the range) or
    the last y is <= 0 (no roughening at the top of the range)."""
    pts = sorted(points)
    if not pts:
        return None, "no runs"
    if pts[-1][1] <= 0:
        return None, f"no rise: rms slope <= 0 at {pts[-1][0]:g} m/s"
    if all(y > 0 for _, y in pts):
        return None, f"below the range: rms slope > 0 from {pts[0][0]:g} m/s"
    for (v0, y0), (v1, y1) in zip(pts[-2::-1], pts[:0:-1]):
        if y0 <= 0 < y1:
            return v0 + (v1 - v0) * (0 - y0) / (y1 - y0), f"between {v0:g} and {v1:g} m/s"
    return None, "no crossing"


def run_facts(run, skip):
    scene = tomllib.loads((run / "scene.toml").read_text())["dem"]
    s = run / "session"
    profiles = pd.read_parquet(s / "profiles.parquet", columns=["rotation", "height_m"])
    rms = profiles.groupby("rotation")["height_m"].std().sort_index()
    status = "?"
    meta = s / "session.toml"
    if meta.exists():
        m = tomllib.loads(meta.read_text())
        status = m.get("status") or m.get("session", {}).get("status", "?")
    tail = rms[rms.index >= skip]
    slope, se = ols(list(tail.index.astype(float)), list(1000 * tail.values))
    quarter = max(1, math.ceil(len(rms) * 0.25))
    row = {
        "run": run.name,
        "v": float(scene["wheel_speed_m_s"]),
        "seed": int(scene.get("seed", 0)),
        "status": status,
        "passes": len(rms),
        "rms_first5_mm": 1000 * rms.head(5).mean(),
        "rms_skip_mm": 1000 * rms[rms.index >= skip].head(5).mean(),
        "rms_lastq_mm": 1000 * rms.tail(quarter).mean(),
        "rms_slope_um_per_pass": 1000 * slope,
        "rms_slope_se_um": 1000 * se,
        "amp_sat_mm": math.nan,
        "pattern_lastq": math.nan,
    }
    summary = s / "analysis" / "summary.json"
    if summary.exists():
        j = json.loads(summary.read_text())
        a = j.get("saturated_amplitude_m")
        row["amp_sat_mm"] = math.nan if a is None else 1000 * a
        metrics = pd.read_parquet(s / "analysis" / "metrics.parquet").sort_values("rotation")
        row["pattern_lastq"] = metrics.tail(quarter)["pattern"].mean()
    return row, rms


def main(argv):
    figure, skip, args = None, 20, []
    it = iter(argv)
    for a in it:
        if a == "--figure":
            figure = next(it)
        elif a == "--skip":
            skip = int(next(it))
        else:
            args.append(a)
    if len(args) != 1:
        sys.exit(__doc__)
    sweep = Path(args[0])
    rows, series = [], []
    for run in sorted((sweep / "runs").iterdir()):
        if not (run / "session" / "profiles.parquet").exists():
            continue
        row, rms = run_facts(run, skip)
        rows.append(row)
        series.append((row, rms))
    if not rows:
        sys.exit(f"no run with profiles under {sweep}/runs")
    table = pd.DataFrame(rows).sort_values(["v", "seed"])
    with pd.option_context("display.width", 220, "display.max_columns", 20):
        print(table.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    print(f"rms slope: least squares over passes >= {skip}; se naive (a lower bound)")

    seeds = sorted(table["seed"].unique())
    groups = [(f"seed {s}", table[table["seed"] == s]) for s in seeds] + [("all seeds", table)]
    results = {}
    for label, t in groups:
        per_speed = t.groupby("v")["rms_slope_um_per_pass"].mean()
        v_rms, note = rising_crossing(list(per_speed.items()))
        fit = fit_critical_speed(list(zip(t["v"], t["amp_sat_mm"] / 1000)))
        results[label] = {"v_c_rms": v_rms, "rms_note": note, "hinge": fit}
        hinge = (f"{fit['v_c']:.3f} +- {fit['sigma']:.3f} m/s" if fit else "not determined")
        rms_s = f"{v_rms:.3f} m/s ({note})" if v_rms is not None else f"not determined ({note})"
        print(f"{label}: v_c (hinge on saturated amplitude) {hinge}; v_c (rms slope = 0) {rms_s}")
    sj = sweep / "sweep.json"
    if sj.exists():
        for g in json.loads(sj.read_text()).get("groups", []):
            print(f"sweep.json (sweep collect): v_c = {g.get('critical_speed_m_s')} "
                  f"+- {g.get('critical_speed_uncertainty_m_s')} m/s over {g.get('points')} runs")

    if figure:
        draw(figure, table, series, results, skip)


def draw(figure, table, series, results, skip):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    speeds = sorted(table["v"].unique())
    cmap = plt.get_cmap("viridis")
    colour = {v: cmap(i / max(1, len(speeds) - 1)) for i, v in enumerate(speeds)}
    seeds = sorted(table["seed"].unique())
    styles = ["-", "--", ":", "-."]
    markers = ["o", "s", "^", "D"]
    style = {s: styles[i % 4] for i, s in enumerate(seeds)}
    marker = {s: markers[i % 4] for i, s in enumerate(seeds)}
    offset = {s: 0.012 * (i - (len(seeds) - 1) / 2) for i, s in enumerate(seeds)}

    fig, (ax_t, ax_s, ax_a) = plt.subplots(3, 1, figsize=(8, 11))
    for row, rms in sorted(series, key=lambda x: (x[0]["v"], x[0]["seed"])):
        ax_t.plot(rms.index, 1000 * rms.values, style[row["seed"]], lw=1,
                  color=colour[row["v"]], label=f"{row['v']:g} m/s, seed {row['seed']}")
    ax_t.axvspan(ax_t.get_xlim()[0], skip, color="0.9", zorder=0)
    ax_t.set_xlabel("pass")
    ax_t.set_ylabel("bed rms (mm)")
    ax_t.set_title(f"bed rms each pass (passes before {skip}, shaded, left out of the slope)")
    ax_t.legend(fontsize=7, ncol=3)

    for s in seeds:
        t = table[table["seed"] == s]
        ax_s.errorbar(t["v"] + offset[s], t["rms_slope_um_per_pass"], yerr=t["rms_slope_se_um"],
                      fmt=marker[s], capsize=3, label=f"seed {s}")
        ax_a.plot(t["v"] + offset[s], t["amp_sat_mm"], marker[s], label=f"seed {s}")
        v = results[f"seed {s}"]["v_c_rms"]
        if v is not None:
            ax_s.axvline(v, ls=style[s], color="0.4", lw=0.8)
    ax_s.axhline(0, color="k", lw=0.8)
    v = results["all seeds"]["v_c_rms"]
    ax_s.set_title("bed rms growth per pass against speed"
                   + (f"; zero crossings (seed means: {v:.2f} m/s)" if v is not None else ""))
    ax_s.set_xlabel("wheel speed (m/s)")
    ax_s.set_ylabel(f"rms slope, passes >= {skip} (um/pass)")
    ax_s.legend(fontsize=8)

    fit = results["all seeds"]["hinge"]
    if fit:
        lo, hi = min(speeds), max(speeds)
        xs = [lo + (hi - lo) * i / 200 for i in range(201)]
        ax_a.plot(xs, [1000 * math.sqrt(max(0.0, fit["b"] + fit["a"] * max(0.0, x - fit["v_c"])))
                       for x in xs], "k-", lw=1, label="hinge fit, all seeds")
        ax_a.axvspan(fit["v_c"] - fit["sigma"], fit["v_c"] + fit["sigma"], color="C3", alpha=0.15)
        ax_a.axvline(fit["v_c"], color="C3", lw=1,
                     label=f"v_c = {fit['v_c']:.2f} +- {fit['sigma']:.2f} m/s")
        title = "saturated amplitude (analyze, last quarter of the passes; no pattern = 0)"
    else:
        title = "saturated amplitude (analyze, last quarter; no pattern = 0): v_c not determined"
    ax_a.set_title(title, fontsize=10)
    ax_a.set_xlabel("wheel speed (m/s)")
    ax_a.set_ylabel("saturated amplitude (mm)")
    ax_a.legend(fontsize=8)
    for ax in (ax_t, ax_s, ax_a):
        ax.grid(alpha=0.3)
    fig.suptitle("DEM, 3 m box, 16 mm grains, 5 g wheel: speed scan, seeds distinguished")
    fig.tight_layout()
    fig.savefig(figure, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1:])
