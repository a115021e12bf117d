#!/usr/bin/env bash
# The reduced model with the force-law coefficients fitted to the DEM
# wheel dragged at imposed depths (`washboard calibrate reduced`), even
# though that fit is refused by its residual gate (README, "The reduced
# model"): the calibration is written with the gate opened to a scratch
# file, then a velocity scan of rig-config/reduced-paper.toml (0.2 to 1.3
# Hz on the 0.48 m track: 0.60 to 3.92 m/s, 0.45 kg, 2048 cells, PASSES
# passes) runs with it for seeds 1 and 2. Writes
# docs/reduced_dragged_scan.csv (speed, seed, saturated amplitude and
# wavelength, ripples, drift) and docs/reduced_dragged_bifurcation.png.
# About 3 minutes here (2 of them the calibration).
#
#   bash scripts/reduced_dragged_scan.sh [OUT_DIR] [PASSES]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/reduced-dragged}
passes=${2:-200}
bin=${WASHBOARD_BIN:-target/release/washboard}
[ -x "$bin" ] || cargo build --release -p washboard
mkdir -p "$out" docs
cal="$(cd "$out" && pwd)/dragged.toml"
"$bin" calibrate reduced -o "$cal" --force --quiet --max-rms-residual 1
sessions=()
for seed in 1 2; do
    for hz in 0.2 0.35 0.5 0.65 0.8 0.95 1.1 1.3; do
        f="$out/scene-$hz-$seed.toml"
        sed -e "s/^rotation_hz = .*/rotation_hz = $hz/" -e "s/^cells = .*/cells = 2048/" \
            -e "s/^passes = .*/passes = $passes/" -e "s/^seed = .*/seed = $seed/" \
            rig-config/reduced-paper.toml > "$f"
        echo "calibration = \"$cal\"" >> "$f"
        "$bin" run "$f" -o "$out/v-$hz-$seed" --force --quiet > /dev/null
        sessions+=("$out/v-$hz-$seed")
    done
done
"$bin" analyze "${sessions[@]}" --json --sweep-dir "$out/sweep" > "$out/scan.json"
"$bin" plot "${sessions[@]}" --figure bifurcation -o docs/reduced_dragged_bifurcation.png
python3 - "$out/scan.json" docs/reduced_dragged_scan.csv <<'PY'
import csv, json, re, sys
rows = json.load(open(sys.argv[1]))
with open(sys.argv[2], "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["speed_m_s", "seed", "saturated_amplitude_m", "saturated_wavelength_m",
                "ripple_count", "drift_m_per_rotation"])
    for s in rows:
        seed = re.search(r"-(\d+)$", s["session"]).group(1)
        w.writerow([s.get("speed_m_s"), seed, s.get("saturated_amplitude_m"),
                    s.get("saturated_wavelength_m"), s.get("ripple_count"),
                    s.get("drift_m_per_rotation")])
PY
column -s, -t < docs/reduced_dragged_scan.csv
