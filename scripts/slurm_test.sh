#!/usr/bin/env bash
# `washboard sweep --emit slurm` against a real Slurm: installs Debian's
# slurm-wlm and munge if missing, starts munged, slurmctld and slurmd on
# localhost (one node, no cgroups), submits the emitted job array, waits
# for it, collects the sweep and checks the table (one row per task, all
# complete), the fitted v_c and the figures, then stops the daemons. Needs root (a container is fine).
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

# Two small arrays, submitted together:
# - reduced-model runs (three speeds, 20 passes each), one task each;
# - a speed scan of the emulated rig, whose ripples grow above
#   critical_speed_m_s = 1.5 m/s, so collect fits v_c from sessions made
#   by Slurm tasks (the uncalibrated reduced model shows no onset yet).
cat >"$work/reduced.toml" <<EOF
scene = "$repo/rig-config/reduced-paper.toml"
[grid]
table.rotation_hz = [0.3, 0.5, 0.7]
[run]
passes = 20
[slurm]
job_name = "washboard-reduced"
time = "00:05:00"
EOF
sed 's/^critical_speed_m_s = 1.5$/critical_speed_m_s = 1.5\nspeedup = 25.0/' \
    "$repo/rig-config/emulated.toml" >"$work/rig.toml"
grep -q '^speedup = 25.0$' "$work/rig.toml"
cat >"$work/spec.toml" <<'EOF'
scene = "rig.toml"
[grid]
table.rotation_hz = [0.3, 0.4, 0.65, 0.7, 0.75, 0.8]
[run]
rotations = 60
[slurm]
job_name = "washboard-vc"
time = "00:05:00"
cpus_per_task = 1
EOF

# submit SPEC DIR TASKS: emit, check the array range, sbatch; prints the job id.
submit() {
    "$WASHBOARD" sweep "$1" --emit slurm "$2" >/dev/null
    grep -q "^#SBATCH --array=0-$(($3 - 1))$" "$2/sweep.sbatch"
    sbatch --parsable "$2/sweep.sbatch"
}

# check JOB DIR TASKS: every task COMPLETED, collected table of TASKS
# complete rows.
check() {
    local job=$1 dir=$2 tasks=$3 completed rows complete
    # No accounting database here: the job-completion log has each task's state.
    echo "== job $job task states:"
    grep "ArrayJobId=$job " "$work/cluster/log/jobcomp.txt" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c
    completed=$(grep "ArrayJobId=$job " "$work/cluster/log/jobcomp.txt" | grep -c 'JobState=COMPLETED' || true)
    if [ "$completed" -ne "$tasks" ]; then
        echo "FAIL: $completed of $tasks tasks completed; Slurm output in $dir/slurm:" >&2
        tail -n 5 "$dir"/slurm/* >&2 || true
        exit 1
    fi
    "$WASHBOARD" sweep collect "$dir"
    rows=$(tail -n +2 "$dir/sweep.csv" | wc -l)
    complete=$(tail -n +2 "$dir/sweep.csv" | cut -d, -f2 | grep -c '^complete$' || true)
    if [ "$rows" -ne "$tasks" ] || [ "$complete" -ne "$tasks" ]; then
        echo "FAIL: the collected table has $rows rows, $complete complete; expected $tasks" >&2
        cat "$dir/sweep.csv" >&2
        exit 1
    fi
}

reduced_job=$(submit "$work/reduced.toml" "$work/reduced" 3)
vc_job=$(submit "$work/spec.toml" "$work/sweep" 6)
echo "== submitted job arrays $reduced_job (3 reduced-model tasks) and $vc_job (6 emulated-rig tasks)"

timeout_s=300
waited=0
while [ -n "$(squeue -h -j "$reduced_job,$vc_job" 2>/dev/null)" ]; do
    if [ "$waited" -ge "$timeout_s" ]; then
        echo "FAIL: jobs still queued or running after $timeout_s s" >&2
        squeue >&2 || true
        exit 1
    fi
    sleep 2
    waited=$((waited + 2))
done

check "$reduced_job" "$work/reduced" 3
grep -q '^kind = "reduced"' "$work/reduced/runs/rotation_hz=0.5/session/session.toml"
check "$vc_job" "$work/sweep" 6
tasks=9
rows=9

# The emulated bed: flat in the two slow runs, rippled in the fastest, as
# in tests/cli.rs. Its v_c is not asserted beyond lying within the scan
# (its caricature bed flickers under the continuum pattern test, and the
# fit's spread over repeated scans is not measured), and the bifurcation
# figure is drawn only when there is a fit.
a_sat=$(python3 - "$work/sweep/sweep.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print(" ".join(r["saturated_amplitude_m"] or "0" for r in rows))
PY
)
set -- $a_sat
if [ "$#" -ne 6 ] || ! awk -v a="$1" -v b="$2" -v f="$6" 'BEGIN { exit !(a == 0 && b == 0 && f > 0.002) }'; then
    echo "FAIL: saturated amplitudes '$a_sat' are not flat below and rippled at the top" >&2
    cat "$work/sweep/sweep.csv" >&2
    exit 1
fi
vc=$(grep -o '"critical_speed_m_s": [0-9.]*' "$work/sweep/sweep.json" | head -1 | grep -o '[0-9.]*$' || true)
figures="collapse.png"
if [ -n "$vc" ]; then
    if ! awk -v v="$vc" 'BEGIN { exit !(v > 0.905 && v <= 2.413) }'; then
        echo "FAIL: v_c '$vc' m/s is outside the scan" >&2
        cat "$work/sweep/sweep.json" >&2
        exit 1
    fi
    figures="$figures bifurcation.png"
fi
for f in $figures; do
    [ -s "$work/sweep/$f" ] || { echo "FAIL: $f not drawn" >&2; exit 1; }
done
echo "== ok: $tasks Slurm tasks, $rows rows collected, all complete, v_c = ${vc:-none} m/s, in $(($(date +%s) - start)) s"
