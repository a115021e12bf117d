"""Critical speed from long DEM runs: does the bed ever grow?

usage: python3 scripts/dem_vc_long.py OUT... [--early A B] [--late A B]
                                      [--threshold R] [--figure OUT.png]

Each OUT is a `washboard sweep` directory (OUT/runs/*/session, after
`washboard sweep collect OUT`) of the 3 m coarse table scene at one or more
speeds: sweeps/dem-vc-long.toml (1.25-1.75 m/s, 300 passes) and
sweeps/dem-wavelength.toml (2.0-3.0 m/s), for example. sweeps/dem-vc.toml's
50-pass runs showed the bed's rms growing only from 2.0 m/s, but at 2.0 m/s
the bed stayed flat for about 170 passes before it grew, so a short run
cannot tell a bed that stays flat from one whose growth has not started.

Per session it takes the 40 mm-smoothed bed rms of every pass
(scripts/dem_facts.py: grain texture mostly removed) and prints
- its median over the early passes A..B (default 0..9: the settled bed
  after its first passes, the same bed at every speed for one seed), over
  the late passes (default 150..199, which every run of both sweeps has),
  and over the session's last 50 passes;
- the growth ratios late / early and last-50 / early;
- the first pass after B at which the 9-pass running median of the
  smoothed rms exceeds R (default 1.25) times the early median: where
  the growth starts, or none; and the fraction of the passes after B at
  which it does (near the onset a rough patch can grow and decay again,
  so the bed is rough for a while and then not).

Each row also gives the wheel's mass and the paper's Froude number Fr =
(v^2/g) / sqrt(m / rho) (scripts/dem_facts.py), and the bracket is found
seed by seed and wheel by wheel, in m/s and in Fr: the paper argues that
Fr sets the onset, so a heavier wheel's bracket should sit at the same Fr
(sweeps/dem-heavy-wheel-onset.toml).

A speed "grows" when its last-50 / early ratio exceeds R. The critical
speed is bracketed between the fastest speed that does not grow and the
slowest that does, when every speed above the bracket grows and every
one below does not; otherwise the script says the speeds are not
monotonic. R is a choice, printed with the result; 1.25 was fixed from
the 2.0-3.0 m/s runs (last-50 / early 1.39-2.1) before the slower runs
had finished.

With --figure (matplotlib) it draws the smoothed rms against pass for
every session, and the two growth ratios against speed with R, each
speed marked with the fraction of its passes that are rough.
Needs pandas, numpy and pyarrow.
"""
import math
import sys
from pathlib import Path

import pandas as pd

from dem_facts import closed_sessions, describe, froude, per_pass


def sessions(outs):
    """The sessions under OUT/runs/*, one per run: the engine is
    deterministic, so two sessions of the same scene values (a run and the
    longer run of sweeps/dem-saturation.toml, say) share their first passes
    bit for bit, and only the longer is kept."""
    runs = closed_sessions(outs)
    longest = {}
    for s in runs:
        d = describe(s)
        key = tuple(v for k, v in d.items() if k != "session")
        n = len(pd.read_parquet(s / "rotations.parquet", columns=["rotation"]))
        if key not in longest or n > longest[key][0]:
            longest[key] = (n, s)
    return sorted(s for _, s in longest.values())


def facts(session, early, late, threshold):
    d = describe(session)
    rows, _, _ = per_pass(session)
    rms = rows.set_index("rotation")["smooth_rms_mm"].sort_index()
    n = len(rms)

    def median(first, last):
        w = rms[(rms.index >= first) & (rms.index <= last)]
        return float(w.median()) if len(w) == last - first + 1 else math.nan

    e = median(*early)
    running = rms.rolling(9, center=True, min_periods=9).median()
    after = running[running.index > early[1]].dropna()
    over = after[after > threshold * e]
    return {
        "speed_m_s": d["speed_m_s"],
        "wheel_g": d["wheel_g"],
        "froude": froude(session)["froude"],
        "seed": d["seed"],
        "grain_mm": d["grain_mm"],
        "passes": n,
        "early_mm": e,
        "late_mm": median(*late),
        "last50_mm": median(n - 50, n - 1),
        "late_over_early": median(*late) / e,
        "last50_over_early": median(n - 50, n - 1) / e,
        "growth_starts": int(over.index[0]) if len(over) else None,
        "rough_fraction": len(over) / len(after) if len(after) else math.nan,
    }, d, rms


def bracket(table, threshold):
    """(fastest flat speed, slowest growing speed, note) of one seed and
    wheel, the note also in the paper's Froude number."""
    t = table[table["last50_over_early"].notna()].sort_values("speed_m_s")  # long enough
    if t.empty:
        return None, None, "no run has passes past the early ones and 50 more"
    grows = list(zip(t["speed_m_s"], t["last50_over_early"] > threshold))
    flat = [v for v, g in grows if not g]
    up = [v for v, g in grows if g]
    if not up:
        return None, None, f"no speed grows (ratio > {threshold:g}) up to {t['speed_m_s'].max():g} m/s"
    if not flat:
        return None, None, f"every speed grows, from {t['speed_m_s'].min():g} m/s"
    if max(flat) > min(up):
        return None, None, (f"not monotonic: flat at {', '.join(f'{v:g}' for v in flat)} m/s, "
                            f"growing at {', '.join(f'{v:g}' for v in up)} m/s")
    fr = dict(zip(t["speed_m_s"], t["froude"]))
    return max(flat), min(up), (f"between {max(flat):g} and {min(up):g} m/s "
                                f"(Fr {fr[max(flat)]:.1f} and {fr[min(up)]:.1f})")


def main(argv):
    early, late, threshold, figure, outs = (0, 9), (150, 199), 1.25, None, []
    it = iter(argv)
    for a in it:
        if a == "--early":
            early = (int(next(it)), int(next(it)))
        elif a == "--late":
            late = (int(next(it)), int(next(it)))
        elif a == "--threshold":
            threshold = float(next(it))
        elif a == "--figure":
            figure = next(it)
        elif a.startswith("-"):
            sys.exit(__doc__)
        else:
            outs.append(Path(a))
    if not outs:
        sys.exit(__doc__)
    results = [facts(s, early, late, threshold) for s in sessions(outs)]
    table = pd.DataFrame([r for r, _, _ in results]).sort_values(["seed", "wheel_g", "speed_m_s"])
    table["growth_starts"] = table["growth_starts"].astype("Int64")  # <NA>: never
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(table.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    print(f"smoothed rms medians: early passes {early[0]}-{early[1]}, late {late[0]}-{late[1]}, "
          f"last 50; growth starts: 9-pass running median > {threshold:g} x early")
    print("Fr = (v^2/g) / sqrt(m / rho), the paper's Froude number (scripts/dem_facts.py)")
    for (seed, wheel), t in table.groupby(["seed", "wheel_g"]):
        _, _, note = bracket(t, threshold)
        print(f"seed {seed}, {wheel:g} g wheel: v_c (last-50 / early > {threshold:g}) {note}")
    if figure:
        draw(figure, table, results, early, threshold)


def draw(figure, table, results, early, threshold):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    speeds = sorted(table["speed_m_s"].unique())
    # A qualitative palette: neighbouring speeds get unlike colours (a
    # sequential map made 1.5 and 1.75 m/s look alike); seeds by line style.
    colour = {v: f"C{i % 10}" for i, v in enumerate(speeds)}
    # Line style: seed and wheel.
    kinds = sorted({(r["seed"], r["wheel_g"]) for r, _, _ in results})
    style = {k: ["-", "--", ":", "-."][i % 4] for i, k in enumerate(kinds)}
    fig, (ax_t, ax_g) = plt.subplots(2, 1, figsize=(8, 9))
    for r, d, rms in sorted(results, key=lambda x: (x[0]["speed_m_s"], x[0]["seed"])):
        ax_t.plot(rms.index, rms.rolling(9, center=True, min_periods=1).median(), lw=1.2,
                  color=colour[r["speed_m_s"]], ls=style[(r["seed"], r["wheel_g"])],
                  label=f"{r['speed_m_s']:g} m/s, seed {r['seed']}, {r['wheel_g']:g} g")
        if r["growth_starts"] is not None:
            ax_t.plot(r["growth_starts"], threshold * r["early_mm"], "v", color=colour[r["speed_m_s"]])
    ax_t.axvspan(early[0], early[1], color="0.9", zorder=0, label="early passes")
    ax_t.set_xlabel("pass")
    ax_t.set_ylabel("bed rms, 40 mm smoothed (mm), 9-pass running median")
    ax_t.set_title(f"bed rms against pass (triangles: growth starts, > {threshold:g} x early)",
                   fontsize=10)
    ax_t.legend(fontsize=8, ncol=2)
    for col, mark, label in (("late_over_early", "o", "late / early"),
                             ("last50_over_early", "s", "last 50 passes / early")):
        ax_g.plot(table["speed_m_s"], table[col], mark, mfc="none" if mark == "o" else None,
                  label=label)
    for _, r in table.iterrows():
        ax_g.annotate(f"seed {r['seed']}, {r['wheel_g']:g} g: rough {100 * r['rough_fraction']:.0f} %",
                      (r["speed_m_s"], r["last50_over_early"]),
                      textcoords="offset points", xytext=(6, -3), fontsize=8)
    ax_g.axhline(threshold, color="C3", lw=1, label=f"threshold {threshold:g}")
    ax_g.axhline(1.0, color="k", lw=0.8)
    ax_g.set_yscale("log")
    ticks = [0.8, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0]
    ax_g.set_yticks(ticks, [f"{t:g}" for t in ticks])
    ax_g.minorticks_off()
    ax_g.set_xlabel("wheel speed (m/s)")
    ax_g.set_ylabel("growth of the smoothed rms (ratio)")
    ax_g.set_title("growth against speed", fontsize=10)
    ax_g.legend(fontsize=8)
    for ax in (ax_t, ax_g):
        ax.grid(alpha=0.3)
    g = table.iloc[0]
    wheels = " and ".join(f"{w:g} g" for w in sorted(table["wheel_g"].unique()))
    fig.suptitle(f"DEM, 3 m box, {g['grain_mm']:g} mm grains, {wheels} wheel: does the bed grow?")
    fig.tight_layout()
    fig.savefig(figure, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1:])
