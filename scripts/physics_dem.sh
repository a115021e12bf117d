#!/usr/bin/env bash
# The physics of the DEM washboard:
# rig-config/dem-table-coarse.toml (3 m table-sized box, coarse grains and
# the active zone: level 3 of the hierarchy) at 2 m/s for FAST_PASSES
# passes and at 1 m/s for SLOW_PASSES passes, each analysed by
# `washboard analyze`, with the space-time diagram (fig3), the last pass
# (fig2) and the ripple count (fig4a) written to docs/physics_dem_*.png and
# the medians of the per-pass metrics over windows of 100 passes to
# docs/physics_dem_windows.csv.
#
# Drift is also measured a second way, as a cross-check of the analysis
# crate's per-pass estimate (which the pass-to-pass grain noise of a
# 16 mm-grain bed swamps): the shift that best correlates the bed of pass
# k with that of pass k+50, with the 0.3 m either side of the wheel's
# start and end (its landing crater, fixed in x) left out.
#
# A finished session in OUT_DIR is kept and a killed one resumed, so the
# script can be stopped and run again. Cost: about 36 min for 500 passes at 2 m/s and 30 min for 150 passes at
# 1 m/s (a pass is twice as long) on a quiet core; both run at once.
#
#   bash scripts/physics_dem.sh [OUT_DIR] [FAST_PASSES] [SLOW_PASSES]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/physics-dem}
fast_passes=${2:-500}
slow_passes=${3:-150}
bin=${WASHBOARD_BIN:-target/release/washboard}
[ -x "$bin" ] || cargo build --release -p washboard
mkdir -p "$out" docs

scene() { # speed_m_s passes -> scene file
    local f="$out/scene-$1.toml"
    sed -e "s/^wheel_speed_m_s = .*/wheel_speed_m_s = $1/" -e "s/^passes = .*/passes = $2/" \
        rig-config/dem-table-coarse.toml > "$f"
    echo "$f"
}

run() { # session speed_m_s passes: a finished session is kept, a killed one resumed
    if [ -f "$out/$1/profiles.parquet" ]; then
        echo "$out/$1: finished session kept" >&2
    elif [ -f "$out/$1/checkpoint.bin" ]; then
        "$bin" run "$(scene "$2" "$3")" -o "$out/$1" --resume --quiet
    else
        "$bin" run "$(scene "$2" "$3")" -o "$out/$1" --force --quiet
    fi
}
run v2 2.0 "$fast_passes" & fast=$!
run v1 1.0 "$slow_passes" & slow=$!
wait "$fast"
wait "$slow"

for v in v2 v1; do
    "$bin" analyze "$out/$v"
    "$bin" plot "$out/$v" --figure fig3 -o "docs/physics_dem_${v}_fig3.png"
    "$bin" plot "$out/$v" --figure fig2 -o "docs/physics_dem_${v}_fig2.png"
    "$bin" plot "$out/$v" --figure fig4a -o "docs/physics_dem_${v}_fig4a.png" || true
done

python3 - "$out" docs/physics_dem_windows.csv <<'PY'
import sys
import numpy as np
import pandas as pd

out, csv = sys.argv[1], sys.argv[2]
rows = []
for v, speed in (("v2", 2.0), ("v1", 1.0)):
    m = pd.read_parquet(f"{out}/{v}/analysis/metrics.parquet")
    p = pd.read_parquet(f"{out}/{v}/profiles.parquet").sort_values(["rotation", "x_m"])
    n_rot = p.rotation.nunique()
    h = p.height_m.to_numpy().reshape(n_rot, -1)
    x = p.x_m.to_numpy()[: h.shape[1]]
    n, dx = len(x), x[1] - x[0]
    length = n * dx
    # Smooth over 40 mm (2.5 coarse grains) so the correlation sees ripples, not grains.
    k = int(round(0.04 / dx))
    kernel = np.r_[np.ones(k) / k, np.zeros(n - k)]
    s = np.real(np.fft.ifft(np.fft.fft(h - h.mean(1, keepdims=True), axis=1) * np.fft.fft(kernel), axis=1))
    keep = (x > 0.3) & (x < length - 0.3)
    lag = 50
    for w0 in range(0, n_rot, 100):
        win = m[(m.rotation >= w0) & (m.rotation < w0 + 100)]
        shifts = []
        for a in range(w0, min(w0 + 100, n_rot - lag), 10):
            best = None
            for sh in range(-int(0.1 / dx), int(0.3 / dx)):
                xs = (np.arange(n) + sh) % n
                ok = keep & keep[xs]
                c = np.corrcoef(s[a][ok], s[a + lag][xs][ok])[0, 1]
                if best is None or c > best[0]:
                    best = (c, sh)
            shifts.append(best[1] * dx / lag)
        rows.append({
            "speed_m_s": speed,
            "passes": f"{w0}-{w0 + len(win) - 1}",
            "pattern_fraction": win.pattern.mean(),
            "ripple_count_median": win.ripple_count.median(),
            "wavelength_mm_median": 1e3 * win.wavelength_m.median(),
            "amplitude_mm_median": 1e3 * win.amplitude_m.median(),
            "smoothed_rms_mm": 1e3 * s[w0:w0 + 100][:, keep].std(axis=1).mean(),
            "drift_mm_per_pass_median": 1e3 * win.drift_m_per_rotation.median(),
            "lagged_drift_mm_per_pass": 1e3 * float(np.median(shifts)) if shifts else float("nan"),
            "airborne_fraction": win.airborne_fraction.mean(),
        })
t = pd.DataFrame(rows)
t.to_csv(csv, index=False, float_format="%.3g")
print(t.to_string(index=False, float_format=lambda f: f"{f:.3g}"))
PY
