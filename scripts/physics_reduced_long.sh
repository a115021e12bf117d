#!/usr/bin/env bash
# The reduced model run long enough to saturate (coarsening,
# wavelength against v^2/g, the heavier wheel): PASSES passes (default
# 1500) of rig-config/reduced-paper.toml on 2048 cells, seed 1, with
#   - the default force law: 3.0, 3.5, 4.0 and 5.0 m/s at 0.45 kg, and
#     0.25 and 0.9 kg at 4.0 m/s;
#   - the refused DEM fit's coefficients (`washboard calibrate reduced
#     --max-rms-residual 1`, as in scripts/reduced_dragged_scan.sh, whose
#     onset is near the paper's 1.5 m/s): 1.5, 2.0, 2.5, 3.0 and 3.9 m/s
#     at 0.45 kg.
# Each set is analysed with `washboard analyze --json --sweep-dir`; writes
# docs/physics_reduced_long.csv (one row per session: law, speed, mass,
# Froude number, saturated amplitude and wavelength, lambda/(v^2/g), the
# median ripple count over passes 50-150 and over the last 150 passes,
# drift) and the space-time diagrams and ripple counts of one run per law.
# About an hour here (deep ripples make the model slow: 20 minutes for the
# 0.9 kg wheel alone on a loaded machine).
#
#   bash scripts/physics_reduced_long.sh [OUT_DIR] [PASSES]
#
# SKIP_EXISTING=1 keeps sessions already in OUT_DIR (e.g. after an
# interrupted run; a session cut short by a kill must be removed first).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/physics-reduced-long}
passes=${2:-1500}
bin=${WASHBOARD_BIN:-target/release/washboard}
[ -x "$bin" ] || cargo build --release -p washboard
mkdir -p "$out" docs
cal="$(cd "$out" && pwd)/dragged.toml"
[ -f "$cal" ] || "$bin" calibrate reduced -o "$cal" --force --quiet --max-rms-residual 1

run() { # name speed_m_s mass_kg [calibration]
    local hz f="$out/$1.toml" t0=$SECONDS
    if [ "${SKIP_EXISTING:-0}" = 1 ] && [ -f "$out/$1/rotations.parquet" ]; then return; fi
    hz=$(python3 -c "import math; print(round($2 / (2 * math.pi * 0.48), 5))")
    sed -e "s/^rotation_hz = .*/rotation_hz = $hz/" -e "s/^mass_kg = .*/mass_kg = $3/" \
        -e "s/^cells = .*/cells = 2048/" -e "s/^passes = .*/passes = $passes/" \
        rig-config/reduced-paper.toml > "$f"
    [ -z "${4:-}" ] || echo "calibration = \"$4\"" >> "$f"
    "$bin" run "$f" -o "$out/$1" --force --quiet > /dev/null
    echo "  $1: $2 m/s, $3 kg in $((SECONDS - t0)) s" >&2
}

default=() dragged=()
for v in 3.0 3.5 4.0 5.0; do run "default-v$v-m0.45" "$v" 0.45; default+=("$out/default-v$v-m0.45"); done
for m in 0.25 0.9; do run "default-v4.0-m$m" 4.0 "$m"; default+=("$out/default-v4.0-m$m"); done
for v in 1.5 2.0 2.5 3.0 3.9; do run "dragged-v$v-m0.45" "$v" 0.45 "$cal"; dragged+=("$out/dragged-v$v-m0.45"); done

for law in default dragged; do
    declare -n set=$law
    "$bin" analyze "${set[@]}" --json --sweep-dir "$out/$law-sweep" > "$out/$law.json"
done
python3 - "$out" "$passes" docs/physics_reduced_long.csv <<'PY'
import csv, json, os, sys
import polars as pl
out, passes, dest = sys.argv[1], int(sys.argv[2]), sys.argv[3]
cols = ["law", "speed_m_s", "wheel_mass_kg", "froude", "saturated_amplitude_m",
        "saturated_wavelength_m", "scaled_wavelength", "ripples_passes_50_150",
        "ripples_last_150", "drift_m_per_rotation"]
with open(dest, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(cols)
    for law in ["default", "dragged"]:
        sessions = json.load(open(f"{out}/{law}.json"))
        sweep = {r["session"]: r for r in json.load(open(f"{out}/{law}-sweep/sweep.json"))["rows"]}
        for s in sessions:
            r = sweep.get(s["session"], {})
            m = pl.read_parquet(os.path.join(out, os.path.basename(s["session"]), "analysis", "metrics.parquet"))
            def median_count(lo, hi):
                c = m.filter(pl.col("rotation").is_between(lo, hi) & pl.col("pattern"))["ripple_count"]
                return c.median() if len(c) else 0
            w.writerow([law, s.get("speed_m_s"), s.get("wheel_mass_kg"), r.get("froude"),
                        r.get("saturated_amplitude_m"), r.get("saturated_wavelength_m"),
                        r.get("scaled_wavelength"), median_count(50, 150),
                        median_count(passes - 150, passes), s.get("drift_m_per_rotation")])
PY
"$bin" plot "$out/default-v3.5-m0.45" --figure fig3 -o docs/physics_reduced_long_default_fig3.png
"$bin" plot "$out/default-v3.5-m0.45" --figure fig4a -o docs/physics_reduced_long_default_fig4a.png
"$bin" plot "$out/dragged-v1.5-m0.45" --figure fig3 -o docs/physics_reduced_long_dragged_fig3.png
"$bin" plot "$out/dragged-v1.5-m0.45" --figure fig4a -o docs/physics_reduced_long_dragged_fig4a.png
column -s, -t < docs/physics_reduced_long.csv
