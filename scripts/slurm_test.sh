#!/usr/bin/env bash
# `washboard sweep --emit slurm` against a real Slurm: installs Debian's
# slurm-wlm and munge if missing, starts munged, slurmctld and slurmd on
# localhost (one node, no cgroups), submits the emitted job array, waits
# for it, collects the sweep and checks the table (one row per task, all
# complete), then stops the daemons. Needs root (a container is fine).
#
#   scripts/slurm_test.sh            # uses $CARGO_TARGET_DIR/debug/washboard, building it if needed
#   WASHBOARD=path/to/washboard scripts/slurm_test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
start=$(date +%s)

if [ -z "${WASHBOARD:-}" ]; then
    export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/washboard-target}"
    cargo build -q -p washboard
    WASHBOARD="$CARGO_TARGET_DIR/debug/washboard"
fi
WASHBOARD=$(realpath "$WASHBOARD")

work=$(mktemp -d /tmp/washboard-slurm.XXXXXX)
# shellcheck source=scripts/slurm_cluster.sh
source "$repo/scripts/slurm_cluster.sh"
trap 'slurm_down; rm -rf "$work"' EXIT
slurm_up "$work/cluster"
echo "== slurm up after $(($(date +%s) - start)) s"

# A small array: a DEM bed settling, one task per seed and restitution.
cat >"$work/scene.toml" <<'EOF'
kind = "dem"
name = "settling bed for the Slurm test"
[dem]
periodic_length_m = 0.16
bed_thickness_diameters = 3.0
duration_s = 0.01
seed = 1
EOF
cat >"$work/spec.toml" <<'EOF'
scene = "scene.toml"
seeds = [1, 2]
[grid]
dem.restitution = [0.5, 0.9]
[slurm]
job_name = "washboard-test"
time = "00:05:00"
cpus_per_task = 1
EOF
tasks=4

"$WASHBOARD" sweep "$work/spec.toml" --emit slurm "$work/sweep"
grep -q "^#SBATCH --array=0-$((tasks - 1))$" "$work/sweep/sweep.sbatch"
job=$(sbatch --parsable "$work/sweep/sweep.sbatch")
echo "== submitted job array $job ($tasks tasks)"

timeout_s=300
waited=0
while [ -n "$(squeue -h -j "$job" 2>/dev/null)" ]; do
    if [ "$waited" -ge "$timeout_s" ]; then
        echo "FAIL: job $job still queued or running after $timeout_s s" >&2
        squeue -j "$job" >&2 || true
        exit 1
    fi
    sleep 2
    waited=$((waited + 2))
done

# No accounting database here: the job-completion log has each task's state.
states=$(grep "ArrayJobId=$job " "$work/cluster/log/jobcomp.txt" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c)
echo "== task states:"
echo "$states"
completed=$(grep "ArrayJobId=$job " "$work/cluster/log/jobcomp.txt" | grep -c 'JobState=COMPLETED' || true)
if [ "$completed" -ne "$tasks" ]; then
    echo "FAIL: $completed of $tasks tasks completed; Slurm output in $work/sweep/slurm:" >&2
    tail -n 5 "$work"/sweep/slurm/* >&2 || true
    exit 1
fi

"$WASHBOARD" sweep collect "$work/sweep"
rows=$(tail -n +2 "$work/sweep/sweep.csv" | wc -l)
complete=$(tail -n +2 "$work/sweep/sweep.csv" | cut -d, -f2 | grep -c '^complete$' || true)
if [ "$rows" -ne "$tasks" ] || [ "$complete" -ne "$tasks" ]; then
    echo "FAIL: the collected table has $rows rows, $complete complete; expected $tasks" >&2
    cat "$work/sweep/sweep.csv" >&2
    exit 1
fi
echo "== ok: $tasks Slurm tasks, $rows rows collected, all complete, in $(($(date +%s) - start)) s"
