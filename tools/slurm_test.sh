#!/usr/bin/env bash
# hart on a real one-node Slurm cluster (DESIGN §10): a 4-task job array of a small sweep and a
# 2-task frame-range render, each with its merge as a dependent job; then tasks cancelled with
# scancel — one still pending, one in the middle of its sweep points, one in the middle of its
# frames — the merge naming the gap each time, and `hart sweep submit --retry-failed` running
# only the cancelled task again. Checks that the merged deterministic columns equal a
# single-process run of the same sweep and that the merged render equals an unsplit one pixel
# for pixel, each time. tools/test.sh runs it; by hand: tools/slurm_test.sh (HART=path/to/hart
# to test another build; by default the release build wherever cargo puts it).
#
# Installs Debian's slurm-wlm, slurmdbd, munge and mariadb-server when missing (root on Debian),
# starts the daemons in a private folder (tools/slurm/cluster.sh) and stops them by process id at
# the end, also on failure. Under CI=true a machine where that cannot be done fails the test.
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/target_dir.sh
HART=$(realpath "${HART:-$(hart_binary)}")

need=()
for c in sbatch slurmctld slurmd slurmdbd munged mariadbd; do command -v "$c" >/dev/null 2>&1 || need+=("$c"); done
if [ ${#need[@]} -gt 0 ]; then
    if [ -f /etc/debian_version ] && [ "$(id -u)" = 0 ]; then
        echo "slurm_test.sh: installing slurm-wlm, slurmdbd, munge, mariadb-server (missing: ${need[*]})"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm slurmdbd munge mariadb-server >/dev/null
    elif [ -n "${CI:-}" ]; then
        echo "slurm_test.sh: FAILED: ${need[*]} missing and cannot be installed here" >&2
        exit 1
    else
        echo "slurm_test.sh: skipped: ${need[*]} missing (root on Debian installs them)"
        exit 0
    fi
fi

state=$(mktemp -d /tmp/hart-slurm.XXXXXX)
cleanup() {
    local rc=$?
    tools/slurm/cluster.sh stop "$state" || true
    if [ $rc -ne 0 ]; then
        echo "slurm_test.sh: FAILED; the daemons' logs:" >&2
        tail -n 15 "$state"/slurm*.log >&2 || true
    fi
    rm -rf "$state"
    exit $rc
}
trap cleanup EXIT
eval "$(tools/slurm/cluster.sh start "$state")"
echo "slurm_test.sh: cluster up ($(sinfo -h -o '%n %c CPUs %T'))"
work="$state/work"
mkdir -p "$work"

fail() { echo "slurm_test.sh: FAILED: $*" >&2; exit 1; }

# Waits until COMMAND (a test) holds, for at most 300 s.
wait_until() {
    for _ in $(seq 600); do
        eval "$1" && return 0
        sleep 0.5
    done
    squeue
    fail "still not true after 300 s: $1"
}

# Result files of a sweep folder.
results() { find "$1/results" -name '*.json' ! -name '*.stats.json' 2>/dev/null | wc -l; }

# Job ids of a submission, from its slurm/jobs.json.
job_ids() { python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); print(j["array_job"], j["merge_job"])' "$1/slurm/jobs.json"; }

# Waits until none of the jobs is pending or running.
wait_jobs() {
    for _ in $(seq 600); do
        [ -z "$(squeue -h -j "$1" -o %i 2>/dev/null)" ] && return 0
        sleep 0.5
    done
    squeue
    fail "jobs $1 still queued after 300 s"
}

# sacct's final state of each job and array task, as "JOBID STATE" lines.
states() {
    # The accounting database is written asynchronously: wait until no job reads as running.
    for _ in $(seq 40); do
        sacct -n -X -P -j "$1" -o JobID,State | grep -qE 'RUNNING|PENDING' || break
        sleep 0.5
    done
    sacct -n -X -P -j "$1" -o JobID,JobName,State,ExitCode | tr '|' ' '
}

expect_states() { # JOBS WANT: every line's state must be WANT
    local s
    s=$(states "$1")
    echo "$s" | sed 's/^/  sacct: /'
    [ -n "$s" ] || fail "sacct knows nothing of jobs $1"
    if echo "$s" | awk -v want="$2" '$3 != want { bad = 1 } END { exit !bad }'; then fail "jobs $1: not all $2"; fi
}

# merged.csv without the host and seconds columns.
deterministic() {
    python3 - "$1" <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
keep = [i for i, h in enumerate(rows[0]) if h not in ("host", "seconds")]
for r in rows:
    print(",".join(r[i] for i in keep))
PY
}

# gap DIR WANT: `hart sweep merge DIR` exits with 1, its report saying WANT.
gap() {
    local rc
    set +e
    "$HART" sweep merge "$1" >"$work/gap.txt" 2>&1
    rc=$?
    set -e
    [ $rc -eq 1 ] || fail "merge of $1 with a gap exited $rc, not 1"
    grep -q "$2" "$work/gap.txt" || fail "merge did not name the gap: $(cat "$work/gap.txt")"
    grep -E '^missing: points' "$work/gap.txt" | sed 's/^/  merge: /'
}

# cancel_running ARRAY MERGE TASK: scancel running task TASK, wait for both jobs, require it
# CANCELLED.
cancel_running() {
    scancel "$1_$3"
    echo "  scancel $1_$3 (running)"
    wait_jobs "$1,$2"
    states "$1,$2" | sed 's/^/  sacct: /'
    states "$1" | grep -q "^$1_$3 .*CANCELLED" || fail "task $1_$3 was not cancelled"
}

cat >"$work/sweep.toml" <<'TOML'
name = "slurm-test"
measure = "hardware"
[settings]
scene = "cloth"
width = 64
height = 40
depth = 1
[axes]
"hw.caches.trv_l1.size_bytes" = [4096, 16384]
kt_ki = ["1:1", "5:1"]
stack = [4, 8]
TOML

echo "== a 4-task job array of an 8-point sweep, its merge after it"
"$HART" sweep plan "$work/sweep.toml" --out "$work/sweep" >/dev/null
"$HART" sweep submit "$work/sweep" --slurm --array-size 4
read -r array merge < <(job_ids "$work/sweep")
wait_jobs "$array,$merge"
expect_states "$array,$merge" COMPLETED
"$HART" sweep plan "$work/sweep.toml" --out "$work/single" >/dev/null
"$HART" sweep run "$work/single" --jobs 2 >/dev/null 2>&1
"$HART" sweep merge "$work/single" >/dev/null
deterministic "$work/sweep/merged.csv" >"$work/a.csv"
deterministic "$work/single/merged.csv" >"$work/b.csv"
cmp -s "$work/a.csv" "$work/b.csv" || { diff "$work/a.csv" "$work/b.csv" | head; fail "the array's merge differs from one process"; }
echo "  equal: the array's merged.csv and a single process's, $(($(wc -l <"$work/a.csv") - 1)) rows, host and seconds columns aside"

echo "== a 2-task frame-range render, its merge after it"
cat >"$work/render.toml" <<'TOML'
name = "slurm-render"
measure = "render"
chunk = 3
[settings]
scene = "cloth"
frames = "0..6"
width = 64
height = 40
rebuild = "sync"
backend = "cpu"
TOML
"$HART" sweep plan "$work/render.toml" --out "$work/render" >/dev/null
"$HART" sweep submit "$work/render" --slurm --array-size 2
read -r array merge < <(job_ids "$work/render")
wait_jobs "$array,$merge"
expect_states "$array,$merge" COMPLETED
"$HART" render --scene cloth --frames 6 --width 64 --height 40 --rebuild sync --backend cpu \
    --out "$work/whole" --stats "$work/whole/stats.json" >/dev/null 2>&1
# equal_to_whole DIR: a merged frame-range render's PNGs and counters equal the unsplit render's.
equal_to_whole() {
    for f in "$work"/whole/frame_*.png; do
        cmp -s "$f" "$1/frames/$(basename "$f")" || fail "$1: $(basename "$f") differs from the unsplit render"
    done
    python3 - "$work/whole/stats.json" "$1/stats.json" <<'PY' || fail "$1: the merged statistics differ from the unsplit render's"
import json, sys
keys = ["frame", "rays", "trv_steps_per_ray", "ist_steps_per_ray", "bvh_age_frames", "rebuilt", "bvh_nodes"]
a, b = (json.load(open(p))["frames"] for p in sys.argv[1:])
assert [[f[k] for k in keys] for f in a] == [[f[k] for k in keys] for f in b]
PY
    echo "  equal: the 6 frames' PNGs, byte for byte, and their counters"
}
equal_to_whole "$work/render"

echo "== a pending task cancelled with scancel, the merge naming the gap, the task retried"
"$HART" sweep plan "$work/sweep.toml" --out "$work/cancel" >/dev/null
# One task at a time, so that the last is still pending when it is cancelled.
"$HART" sweep submit "$work/cancel" --slurm --array-size 4 --max-running 1
read -r array merge < <(job_ids "$work/cancel")
scancel "${array}_3"
echo "  scancel ${array}_3 (pending)"
wait_jobs "$array,$merge"
states "$array,$merge" | sed 's/^/  sacct: /'
# A task cancelled while pending never starts: sacct lists tasks 0-2 only.
if states "$array" | grep -q "^${array}_3 .*COMPLETED"; then fail "task ${array}_3 ran although cancelled"; fi
[ "$(states "$array" | grep -c ' COMPLETED ')" = 3 ] || fail "tasks 0-2 of $array did not all complete"
states "$merge" | grep -q ' FAILED 1:0' || fail "the merge job $merge did not fail on the gap"
gap "$work/cancel" '6 of 8 points done, 2 missing'
grep -q 'missing' "$work"/cancel/slurm/hart-slurm-test-merge-*.out || fail "the merge job's log does not name the gap"
# retry DIR TASK: `submit --retry-failed` runs task TASK alone again, and the merge after it.
retry() {
    "$HART" sweep submit "$1" --slurm --retry-failed | sed 's/^/  /'
    read -r array merge < <(job_ids "$1")
    wait_jobs "$array,$merge"
    expect_states "$array,$merge" COMPLETED
    # Each task that ran wrote its log, named after the array job and the task.
    local ran
    ran=$(cd "$1/slurm" && ls -- *-"${array}"_*.out | sed 's/.*_\([0-9]*\)\.out$/\1/' | tr '\n' ' ')
    [ "$ran" = "$2 " ] || fail "--retry-failed ran tasks ${ran:-none}, not $2 alone"
}
# equal_to_single DIR: DIR's merged.csv equals the single process's, host and seconds aside.
equal_to_single() {
    deterministic "$1/merged.csv" >"$work/c.csv"
    cmp -s "$work/c.csv" "$work/b.csv" || fail "$1: the retried sweep's merge differs from one process"
    echo "  equal: after the retry, merged.csv equals a single process's"
}
retry "$work/cancel" 3
grep -q '2 points, 0 done before, 2 to run' "$work"/cancel/slurm/hart-slurm-test-*_3.out ||
    fail "the retried task did not run its two points"
equal_to_single "$work/cancel"

echo "== a task cancelled in the middle of its points, the merge naming the gap, the task retried"
"$HART" sweep plan "$work/sweep.toml" --out "$work/midrun" >/dev/null
# Task 3 (points 3 and 7) finishes point 3, then point 7 runs until it is cancelled.
HART_STALL_AT_POINT=7 "$HART" sweep submit "$work/midrun" --slurm --array-size 4 >/dev/null
read -r array merge < <(job_ids "$work/midrun")
wait_until '[ "$(results "$work/midrun")" = 7 ] && squeue -h -j "${array}_3" -o %T | grep -q RUNNING'
cancel_running "$array" "$merge" 3
grep -q 'stopped by SIGTERM: 1 point of shard 3/4 finished in this run is kept' \
    "$work"/midrun/slurm/hart-slurm-test-*_3.out || fail "the cancelled task did not say what it kept"
gap "$work/midrun" '7 of 8 points done, 1 missing'
retry "$work/midrun" 3
grep -q '2 points, 1 done before, 1 to run' "$work"/midrun/slurm/hart-slurm-test-*_3.out ||
    fail "the retried task did not run only its missing point"
equal_to_single "$work/midrun"

echo "== a frame-range task cancelled in the middle of its frames, the merge naming the gap, the task retried"
"$HART" sweep plan "$work/render.toml" --out "$work/render_mid" >/dev/null
# Task 1 (frames 3-5) renders frame 3, then frame 4 runs until it is cancelled.
HART_STALL_AT_FRAME=4 "$HART" sweep submit "$work/render_mid" --slurm --array-size 2 >/dev/null
read -r array merge < <(job_ids "$work/render_mid")
wait_until '[ "$(results "$work/render_mid")" = 1 ] && [ -e "$work/render_mid/frames/frame_0003.png" ]'
cancel_running "$array" "$merge" 1
grep -q 'stopped by SIGTERM: frame 3 is whole' "$work"/render_mid/results/*.log ||
    fail "the cancelled render did not say what it kept: $(cat "$work"/render_mid/results/*.log)"
gap "$work/render_mid" '1 of 2 points done, 1 missing'
retry "$work/render_mid" 1
grep -q 'resuming at frame 4' "$work"/render_mid/results/*.log || fail "the retried render did not resume at frame 4"
equal_to_whole "$work/render_mid"
echo "slurm_test.sh: all Slurm checks passed"
