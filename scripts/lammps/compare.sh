#!/usr/bin/env bash
# Runs the same 2D scene (one grain table, ~25,000 settled disks with small
# random velocities) in LAMMPS (Debian's `lammps`, gran/hooke/history, one
# thread) and in washboard-dem (one thread), and prints particle-steps per
# second for both, their ratio, and the agreement of kinetic energy, centre
# of mass height and bed height after the same steps.
#
#   scripts/lammps/compare.sh [WORKDIR] [--copies 12] [--steps 4000]
#
# The parameter conversion is documented in
# crates/dem/examples/dem_lammps.rs.
set -euo pipefail
cd "$(dirname "$0")/../.."
work="${1:-${TMPDIR:-/tmp}/washboard-lammps}"
shift || true
if ! command -v lmp >/dev/null 2>&1; then
    echo "installing Debian's lammps..." >&2
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps >/dev/null
fi
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/washboard-dem-target}"
cargo build --release -q -p washboard-dem --example dem_lammps
bin="$CARGO_TARGET_DIR/release/examples/dem_lammps"
mkdir -p "$work"
"$bin" export "$work" "$@"
echo "running LAMMPS ($(lmp -h | sed -n 2p | xargs))..." >&2
(cd "$work" && OMP_NUM_THREADS=1 lmp -in in.bed -log log.lammps -screen none)
echo "running washboard-dem..." >&2
"$bin" run "$work" --threads 1
"$bin" compare "$work"
