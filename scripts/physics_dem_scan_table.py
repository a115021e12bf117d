"""Per-session facts of DEM scan sessions, after `washboard analyze`.

usage: python3 physics_dem_scan_table.py [--figure OUT.png] SESSION...

For each session (analysed: SESSION/analysis/ exists) it prints the
wheel's density ratio and speed (from session.toml's scene), the
saturated wavelength and amplitude `analyze` wrote into summary.json
(the mean over the last 25 % of passes) with the standard deviation
of the per-pass values over the patterned passes among the last 25
(their spread, not an error of the mean), the fraction of passes in
which `analyze` found a pattern (all passes and the last 25), and how
the wheel flies, from wheel.parquet's `in_contact` column: the fraction
of samples out of contact, the fraction of passes with at least one
airborne sample, and the mean number of take-offs (contact to airborne)
a pass, and the mean flight length along the track those give (track
length x airborne fraction / take-offs). Last, the rms of the bed
profile about its mean, averaged over the first 5 and the last 25
passes: a roughness that does not depend on `analyze` finding a
pattern, and whether it grew.

With --figure (needs matplotlib) it also draws, against pass, one line
a session: the bed rms, and the amplitude and the wavelength `analyze`
found (passes without a pattern left out).
"""
import json
import sys

import pandas as pd

from dem_facts import scene_value



def facts(session):
    summary = json.load(open(f"{session}/analysis/summary.json"))
    metrics = pd.read_parquet(f"{session}/analysis/metrics.parquet")
    wheel = pd.read_parquet(f"{session}/wheel.parquet", columns=["rotation", "in_contact"])
    airborne = ~wheel["in_contact"].astype(bool)
    per_pass = wheel.assign(airborne=airborne).groupby("rotation")["airborne"]
    takeoffs = (
        wheel.assign(a=airborne.astype(int))
        .groupby("rotation")["a"]
        .apply(lambda a: int((a.diff() == 1).sum()))
    )
    profiles = pd.read_parquet(f"{session}/profiles.parquet")
    rms = profiles.groupby("rotation")["height_m"].std().sort_index()
    track_m = scene_value(session, "periodic_length_m", float("nan"))
    last = metrics.sort_values("rotation").tail(25)
    last_p = last[last["pattern"]]
    return {
        "session": session.rstrip("/").split("/")[-1],
        "rho": scene_value(session, "wheel_density_ratio", 0.2),
        "v": summary.get("speed_m_s") or scene_value(session, "wheel_speed_m_s", float("nan")),
        "mass_g": 1000 * summary.get("wheel_mass_kg", float("nan")),
        "passes": len(metrics),
        "lambda_sat_mm": 1000 * (summary.get("saturated_wavelength_m") or float("nan")),
        "amp_sat_mm": 1000 * (summary.get("saturated_amplitude_m") or float("nan")),
        "lambda_sd_mm": 1000 * last_p["wavelength_m"].std(),
        "amp_sd_mm": 1000 * last_p["amplitude_m"].std(),
        "pattern_all": metrics["pattern"].mean(),
        "pattern_last25": last["pattern"].mean(),
        "airborne_samples": airborne.mean(),
        "passes_airborne": per_pass.any().mean(),
        "takeoffs_per_pass": takeoffs.mean(),
        "flight_mm": 1000 * track_m * airborne.mean() / takeoffs.mean(),
        "rms_first5_mm": 1000 * rms.head(5).mean(),
        "rms_last25_mm": 1000 * rms.tail(25).mean(),
    }, metrics, rms


def main(argv):
    figure = None
    if len(argv) >= 2 and argv[0] == "--figure":
        figure, argv = argv[1], argv[2:]
    if not argv:
        sys.exit(__doc__)
    rows, series = [], []
    for s in argv:
        row, metrics, rms = facts(s)
        rows.append(row)
        series.append((row, metrics, rms))
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(table.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    if figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax_r, ax_a, ax_l) = plt.subplots(3, 1, figsize=(8, 9.5), sharex=True)
        for row, m, rms in series:
            m = m.sort_values("rotation")
            p = m[m["pattern"]]
            label = f"{row['session']}: {row['v']:g} m/s, wheel {row['mass_g']:.1f} g (density ratio {row['rho']:g})"
            ax_r.plot(rms.index, 1000 * rms.values, "-", lw=1, label=label)
            ax_a.plot(p["rotation"], 1000 * p["amplitude_m"], ".-", ms=3, lw=0.8, label=label)
            ax_l.plot(p["rotation"], 1000 * p["wavelength_m"], ".-", ms=3, lw=0.8, label=label)
        ax_r.set_ylabel("bed rms (mm)")
        ax_a.set_ylabel("amplitude, analyze (mm)")
        ax_l.set_ylabel("wavelength, analyze (mm)")
        ax_l.set_xlabel("pass")
        # Room above the lines so that the legend hides none of them.
        low, high = ax_r.get_ylim()
        ax_r.set_ylim(low, high + 0.6 * (high - low))
        ax_r.legend(fontsize=7, ncol=2, loc="upper left")
        ax_r.set_title("DEM, 16 mm grains, 3 m box: bed rms each pass; analyze's\n"
                       "amplitude and wavelength on passes where it finds a pattern")
        for ax in (ax_r, ax_a, ax_l):
            ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(figure, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1:])
