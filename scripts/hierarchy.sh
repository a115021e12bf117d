#!/usr/bin/env bash
# The model-hierarchy measurement: runs one scene at every level of the
# hierarchy with the same seed, analyses each session and writes
# docs/hierarchy.csv (wall time per pass; errors in ripple count,
# wavelength, amplitude and drift against the level above) and its chart
# docs/hierarchy.png. Needs python3 with pandas and pyarrow (as .ci/run
# installs).
#
#   bash scripts/hierarchy.sh [SCENE] [PASSES] [OUT_DIR]
#
# Defaults: rig-config/dem-hierarchy.toml, the scene's passes, a temporary
# directory. Levels: 1 full DEM; 2 active zone; 3 active zone + coarse
# grains (coarse_factor = 2); 4 the reduced model on the same track,
# speed and wheel (rig-config/reduced-hierarchy.toml, default force law).
# Takes about 5 minutes with the default scene on this 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
scene=${1:-rig-config/dem-hierarchy.toml}
passes=${2:-}
out=${3:-$(mktemp -d -t washboard-hierarchy-XXXX)}
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/washboard-target}"
cargo build --release --quiet
bin="$CARGO_TARGET_DIR/release/washboard"
mkdir -p "$out"
pass_args=()
if [ -n "$passes" ]; then pass_args=(--passes "$passes"); fi

run_level() { # level extra-toml
    local level=$1 extra=$2
    local s="$out/level$level.toml"
    cp "$scene" "$s"
    printf '%b' "$extra" >> "$s"
    echo "== level $level" >&2
    "$bin" run "$s" -o "$out/level$level" --force --quiet "${pass_args[@]}" > "$out/level$level.run.txt"
    cat "$out/level$level.run.txt" >&2
    "$bin" analyze "$out/level$level" --json > "$out/level$level.json"
}
run_level 1 ""
run_level 2 "active_zone = true\n"
run_level 3 "active_zone = true\ncoarse_factor = 2.0\n"
levels="1 2 3"
# Level 4: the reduced model on the same geometry, speed and wheel
# (rig-config/reduced-hierarchy.toml); its run prints no wall time, so the
# script times it.
t0=$(date +%s.%N)
if "$bin" run rig-config/reduced-hierarchy.toml -o "$out/level4" --force --quiet "${pass_args[@]}" > "$out/level4.run.txt" 2> "$out/level4.err.txt"; then
    t1=$(date +%s.%N)
    n=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['rotations'])" <("$bin" inspect "$out/level4" --json))
    python3 -c "import sys; print(f'{(float(sys.argv[2]) - float(sys.argv[1])) / int(sys.argv[3]):.6g} s wall per pass (timed by the script, process start included)')" "$t0" "$t1" "$n" >> "$out/level4.run.txt"
    "$bin" analyze "$out/level4" --json > "$out/level4.json"
    levels="1 2 3 4"
else
    echo "== level 4 (reduced model) not run: $(tail -1 "$out/level4.err.txt")" >&2
fi
python3 scripts/hierarchy_table.py "$out" $levels > docs/hierarchy.csv
cat docs/hierarchy.csv
"$bin" plot --bench model-hierarchy docs/hierarchy.csv -o docs/hierarchy.png
echo "sessions in $out" >&2
