#!/usr/bin/env python3
"""Charts the DEM time-step study: accuracy (restitution error, energy
drift) and speed against dt/t_c, with the measured stability limit.

    cargo run --release -p washboard-dem --example dem_timestep -- --out dem_timestep.csv
    python3 scripts/plot_dem_timestep.py dem_timestep.csv docs/dem_timestep.png

Needs matplotlib. (A stopgap until crates/plot draws the bench charts.)
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src: str, dst: str) -> None:
    rows = list(csv.DictReader(open(src)))
    r = [float(x["dt_over_tc"]) for x in rows]
    ok = [x["gas_stable"] == "1" and x["bed_stable"] == "1" for x in rows]
    limit = max((ri for ri, good in zip(r, ok) if good), default=None)

    def series(name):
        return [float(x[name]) if float(x[name]) == float(x[name]) else None for x in rows]

    fig, ax = plt.subplots(figsize=(8, 5), dpi=120)
    for name, label, style in [
        ("restitution_rel_error_m1", "restitution error, equal masses", "o-"),
        ("restitution_rel_error_m5", "restitution error, mass ratio 5", "s-"),
        ("gas_energy_rel_drift", "energy drift, elastic gas", "^-"),
    ]:
        ys = series(name)
        pts = [(a, b) for a, b, good in zip(r, ys, ok) if b is not None and b > 0 and good]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], style, label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time step dt / t_c")
    ax.set_ylabel("relative error")
    ax.grid(True, which="both", alpha=0.3)
    if limit is not None:
        ax.axvline(limit, color="red", linestyle="--", label=f"stability limit (measured) {limit:.2f} t_c")
        ax.axvspan(limit, max(r) * 1.2, color="red", alpha=0.08, label="blows up (runs refused above 0.3 t_c)")
    ax.axvline(0.02, color="grey", linestyle=":", label="default dt = t_c / 50")
    speed = ax.twinx()
    sp = [(a, b) for a, b, good in zip(r, series("sim_s_per_wall_s"), ok) if good]
    speed.plot([p[0] for p in sp], [p[1] for p in sp], "k.--", alpha=0.6, label="simulated s per wall s (400-disk bed)")
    speed.set_yscale("log")
    speed.set_ylabel("speed: simulated seconds per wall second")
    lines = ax.get_legend_handles_labels()
    lines2 = speed.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper left", fontsize=8)
    ax.set_title("DEM time step: accuracy and speed against dt / t_c")
    fig.tight_layout()
    fig.savefig(dst)
    print(f"wrote {dst}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "dem_timestep.csv", sys.argv[2] if len(sys.argv) > 2 else "docs/dem_timestep.png")
