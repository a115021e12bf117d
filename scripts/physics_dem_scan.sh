#!/usr/bin/env bash
# A DEM velocity scan (wavelength against v^2/g, flat below a
# critical speed): rig-config/dem-table-coarse.toml (3 m box, 16 mm grains,
# active zone, the 5 g wheel) for PASSES passes (default 100) at each of
# SPEEDS (default 3.0 2.5 2.0 1.5 m/s), profiles taken behind the wheel,
# then `washboard analyze` over all of them (the sweep table: saturated
# amplitude, wavelength, lambda/(v^2/g)). A finished session is kept and a
# killed one resumed, so the script can be stopped and run again. About
# 10 to 25 minutes a speed on a quiet core (slower speeds have more steps
# a pass).
#
# WHEEL_DENSITY_RATIO, when set, is written into the scene's [dem] table
# as `wheel_density_ratio` (default 0.2: the light 5 g wheel; 0.5 is a
# wheel 2.5 times heavier) and into the names of the sessions and the
# sweep directory (vSPEED-rhoRATIO), so sessions of another wheel are
# never taken for these ones or resumed as them.
#
#   bash scripts/physics_dem_scan.sh [OUT_DIR] [PASSES] [SPEEDS...]
#   WHEEL_DENSITY_RATIO=0.5 bash scripts/physics_dem_scan.sh [OUT_DIR] 100 2.5
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/physics-dem-scan}
passes=${2:-100}
shift $(($# > 2 ? 2 : $#))
speeds=("$@")
[ ${#speeds[@]} -gt 0 ] || speeds=(3.0 2.5 2.0 1.5)
bin=${WASHBOARD_BIN:-target/release/washboard}
[ -x "$bin" ] || cargo build --release -p washboard
rho=${WHEEL_DENSITY_RATIO:-}
[ -z "$rho" ] || [[ $rho =~ ^[0-9]*\.?[0-9]+$ ]] || { echo "WHEEL_DENSITY_RATIO=$rho is not a positive number" >&2; exit 1; }
suffix=${rho:+-rho$rho}
mkdir -p "$out"
sessions=()
for v in "${speeds[@]}"; do
    scene="$out/v$v$suffix.toml"
    sed -e "s/^wheel_speed_m_s = .*/wheel_speed_m_s = $v/" -e "s/^passes = .*/passes = $passes/" \
        rig-config/dem-table-coarse.toml > "$scene"
    if [ -n "$rho" ]; then
        grep -q '^wheel_density_ratio' "$scene" && { echo "the base scene sets wheel_density_ratio already" >&2; exit 1; }
        sed -i "s/^\[dem\]\$/[dem]\nwheel_density_ratio = $rho/" "$scene"
        grep -q "^wheel_density_ratio = $rho\$" "$scene" || { echo "no [dem] table in $scene" >&2; exit 1; }
    fi
    s="$out/v$v$suffix"
    if [ -f "$s/checkpoint.bin" ] && ! "$bin" inspect "$s" 2>/dev/null | grep -q "(complete)"; then
        "$bin" run "$scene" -o "$s" --resume --quiet
    elif [ ! -f "$s/session.toml" ]; then
        "$bin" run "$scene" -o "$s" --quiet
    fi
    sessions+=("$s")
done
"$bin" analyze "${sessions[@]}" --sweep-dir "$out/sweep$suffix"
