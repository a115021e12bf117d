#!/usr/bin/env bash
# The physics of the reduced model:
# a velocity scan and a wheel-mass scan of rig-config/reduced-paper.toml
# (on 2048 cells and PASSES passes, to keep the script to minutes), each
# analysed by `washboard analyze --json --sweep-dir` and written to
# docs/physics_reduced_velocity.csv and docs/physics_reduced_mass.csv,
# with the bifurcation and Froude-collapse figures by `washboard plot`
# and the space-time diagram (fig3) and ripple count (fig4a) of one run.
#
#   bash scripts/physics_reduced.sh [OUT_DIR] [PASSES]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/physics-reduced}
passes=${2:-200}
bin=${WASHBOARD_BIN:-target/release/washboard}
[ -x "$bin" ] || cargo build --release -p washboard
mkdir -p "$out" docs

scene() { # rotation_hz mass_kg -> scene file
    local f="$out/scene-$1-$2.toml"
    sed -e "s/^rotation_hz = .*/rotation_hz = $1/" -e "s/^mass_kg = .*/mass_kg = $2/" \
        -e "s/^cells = .*/cells = 2048/" -e "s/^passes = .*/passes = $passes/" \
        rig-config/reduced-paper.toml > "$f"
    echo "$f"
}

run_scan() { # name, then "hz:mass" pairs
    local name=$1; shift
    local sessions=()
    for p in "$@"; do
        local hz=${p%%:*} m=${p##*:}
        local s="$out/$name-$hz-$m"
        local t0=$SECONDS
        "$bin" run "$(scene "$hz" "$m")" -o "$s" --force --quiet >&2
        echo "  $name: $hz Hz, $m kg in $((SECONDS - t0)) s" >&2
        sessions+=("$s")
    done
    "$bin" analyze "${sessions[@]}" --json --sweep-dir "$out/$name-sweep" > "$out/$name.json" 2> "$out/$name-analyze.txt"
    cat "$out/$name-analyze.txt" >&2
    python3 - "$out/$name.json" "$out/$name-sweep/sweep.json" "docs/physics_reduced_$name.csv" <<'PY'
import csv, json, sys
sessions = json.load(open(sys.argv[1]))
sweep = {r["session"]: r for r in json.load(open(sys.argv[2]))["rows"]}
cols = ["speed_m_s", "wheel_mass_kg", "froude", "rotations", "onset_rotation",
        "first_ripple_count", "max_ripple_count", "last_ripple_count",
        "saturated_amplitude_m", "saturated_wavelength_m", "scaled_wavelength",
        "drift_m_per_rotation", "merges", "splits"]
with open(sys.argv[3], "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(cols)
    for s in sessions:
        r = sweep.get(s["session"], {})
        onset = s.get("onset") or {}
        ev = s.get("events") or []
        counts = [e["count_after"] for e in ev if e.get("count_after") is not None]
        row = {
            "speed_m_s": s.get("speed_m_s"), "wheel_mass_kg": s.get("wheel_mass_kg"),
            "froude": r.get("froude"), "rotations": s.get("rotations"),
            "onset_rotation": onset.get("rotation"),
            "first_ripple_count": counts[0] if counts else None,
            "max_ripple_count": max(counts) if counts else None,
            "last_ripple_count": s.get("ripple_count"),
            "saturated_amplitude_m": s.get("saturated_amplitude_m"),
            "saturated_wavelength_m": s.get("saturated_wavelength_m"),
            "scaled_wavelength": r.get("scaled_wavelength"),
            "drift_m_per_rotation": s.get("drift_m_per_rotation"),
            "merges": sum(e["kind"] == "merge" for e in ev),
            "splits": sum(e["kind"] == "split" for e in ev),
        }
        w.writerow(["" if row[c] is None else row[c] for c in cols])
PY
    echo "${sessions[@]}"
}

echo "velocity scan (0.45 kg)" >&2
vel=$(run_scan velocity 0.35:0.45 0.5:0.45 0.65:0.45 0.8:0.45 0.95:0.45 1.1:0.45)
echo "mass scan (0.9 Hz = 2.71 m/s)" >&2
mass=$(run_scan mass 0.9:0.25 0.9:0.45 0.9:0.9)
# shellcheck disable=SC2086
"$bin" plot $vel --figure bifurcation -o docs/physics_reduced_bifurcation.png
# shellcheck disable=SC2086
"$bin" plot $vel --figure collapse -o docs/physics_reduced_collapse.png
"$bin" plot "$out/velocity-0.95-0.45" --figure fig3 -o docs/physics_reduced_spacetime.png
"$bin" plot "$out/velocity-0.95-0.45" --figure fig4a -o docs/physics_reduced_coarsening.png || echo "fig4a: no pattern detected" >&2
column -s, -t < docs/physics_reduced_velocity.csv
column -s, -t < docs/physics_reduced_mass.csv
