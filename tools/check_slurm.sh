#!/usr/bin/env bash
# The README's Slurm array job, run for real: a one-node cluster (tools/slurm/cluster.sh), the README's
# script extracted unchanged and submitted as a 4-task array for a shipped study, one task cancelled
# mid-way (scancel on its array index) and submitted again (its --resume continues the slice), then
# `uwbsim merge` and a byte-for-byte comparison of runs.csv and summary.csv with a plain one-machine run.
# Prints the wall time of the array study (submission to merged outputs) against the plain run.
#
# Usage: tools/check_slurm.sh        UWBSIM: the binary (default target/release/uwbsim)
#                                    UWBSIM_SLURM_STUDY: the study (default warehouse_density, 72 runs: 3 chunks a slice)
# Exits 0 when the check passes, or when the cluster cannot start here (it says why: "skipped: ...");
# 1 when the check fails.
set -euo pipefail
cd "$(dirname "$0")/.."

UWBSIM=${UWBSIM:-target/release/uwbsim}
STUDY=${UWBSIM_SLURM_STUDY:-worlds/studies/warehouse_density.toml}
SHARDS=4
KILLED=2
fail() { printf 'check_slurm: FAIL: %s\n' "$*" >&2; exit 1; }
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

[[ -x $UWBSIM ]] || fail "$UWBSIM is missing (cargo build --release -p uwb-sim --bin uwbsim)"
if ! started=$(bash tools/slurm/cluster.sh start 2>&1); then
    printf 'check_slurm: skipped: %s\n' "$(tail -n 1 <<<"$started")"
    exit 0
fi
printf 'check_slurm: %s\n' "$started"
trap 'bash tools/slurm/cluster.sh stop >/dev/null 2>&1 || true' EXIT

work=$(mktemp -d "${TMPDIR:-/tmp}/uwbsim-slurm-check.XXXXXX")
# The README's script, verbatim: the sh block after the slurm-array-job marker.
awk '/<!-- slurm-array-job -->/ { m = 1; next }
     m && /^```sh$/ { b = 1; next }
     b && /^```$/ { exit }
     b { print }' README.md >"$work/study_array.sh"
grep -q '^#SBATCH --array' "$work/study_array.sh" || fail "no Slurm script after the marker in README.md"
mkdir "$work/bin"
ln -s "$(realpath "$UWBSIM")" "$work/bin/uwbsim"
export PATH="$work/bin:$PATH"
submit() {
    sbatch --parsable --array="$1" --cpus-per-task=1 --chdir="$PWD" --output="$work/task-%a.log" \
        --export="ALL,STUDY=$STUDY,SHARDS=$SHARDS,OUT=$work/shards" "$work/study_array.sh"
}
wait_for() {
    for _ in $(seq 1 1200); do
        [[ -z $(squeue -h -j "$1" 2>/dev/null) ]] && return 0
        sleep 0.2
    done
    fail "job $1 still queued after 240 s"
}

t0=$(now)
job=$(submit "1-$SHARDS")
# Cancel one task as soon as its slice has a run on disk.
runs="$work/shards/$KILLED/runs.jsonl"
for _ in $(seq 1 2400); do
    [[ -s $runs ]] && break
    sleep 0.05
done
[[ -s $runs ]] || fail "task $KILLED wrote no run in 120 s (log: $work/task-$KILLED.log)"
scancel "${job}_$KILLED"
wait_for "$job"
if merge_error=$(uwbsim merge "$work"/shards/* --out "$work/merged" 2>&1); then
    fail "task $KILLED finished before it was cancelled, or merge took a short slice"
fi
grep -q "shard $KILLED/$SHARDS) holds" <<<"$merge_error" ||
    fail "merge did not name the stopped slice: $merge_error"
printf 'check_slurm: task %s cancelled with %s of its runs on disk; merge refused: %s\n' \
    "$KILLED" "$(grep -c . "$runs")" "$merge_error"
again=$(submit "$KILLED")
wait_for "$again"
uwbsim merge "$work"/shards/* --out "$work/merged" >"$work/merge.log" 2>&1
t1=$(now)
uwbsim study "$STUDY" --jobs "$(nproc)" --out "$work/plain" >"$work/plain.log" 2>&1
t2=$(now)
for f in runs.csv summary.csv; do
    cmp "$work/merged/$f" "$work/plain/$f" || fail "$f of the merged array study differs from the plain run"
done
printf 'check_slurm: %s: %s tasks (one cancelled and resubmitted), merged: runs.csv and summary.csv byte-identical to the plain run; wall %s s for the array study against %s s plain (%s jobs)\n' \
    "$STUDY" "$SHARDS" "$(secs "$t0" "$t1")" "$(secs "$t1" "$t2")" "$(nproc)"
rm -rf "$work"
