#!/usr/bin/env bash
# A DEM velocity scan (issue 6: wavelength against v^2/g, flat below a
# critical speed): rig-config/dem-table-coarse.toml (3 m box, 16 mm grains,
# active zone, the 5 g wheel) for PASSES passes (default 100) at each of
# SPEEDS (default 3.0 2.5 2.0 1.5 m/s), profiles taken behind the wheel,
# then `washboard analyze` over all of them (the sweep table: saturated
# amplitude, wavelength, lambda/(v^2/g)). A finished session is kept and a
# killed one resumed, so the script can be stopped and run again. About
# 10 to 25 minutes a speed on a quiet core (slower speeds have more steps
# a pass).
#
#   bash scripts/physics_dem_scan.sh [OUT_DIR] [PASSES] [SPEEDS...]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/physics-dem-scan}
passes=${2:-100}
shift $(($# > 2 ? 2 : $#))
speeds=("$@")
[ ${#speeds[@]} -gt 0 ] || speeds=(3.0 2.5 2.0 1.5)
bin=${WASHBOARD_BIN:-target/release/washboard}
[ -x "$bin" ] || cargo build --release -p washboard
mkdir -p "$out"
sessions=()
for v in "${speeds[@]}"; do
    scene="$out/v$v.toml"
    sed -e "s/^wheel_speed_m_s = .*/wheel_speed_m_s = $v/" -e "s/^passes = .*/passes = $passes/" \
        rig-config/dem-table-coarse.toml > "$scene"
    s="$out/v$v"
    if [ -f "$s/checkpoint.bin" ] && ! "$bin" inspect "$s" 2>/dev/null | grep -q "(complete)"; then
        "$bin" run "$scene" -o "$s" --resume --quiet
    elif [ ! -f "$s/session.toml" ]; then
        "$bin" run "$scene" -o "$s" --quiet
    fi
    sessions+=("$s")
done
"$bin" analyze "${sessions[@]}" --sweep-dir "$out/sweep"
