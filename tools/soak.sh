#!/usr/bin/env bash
# A soak run (not part of the test suite): thousands of frames of a small scene on each backend
# and minutes of the demo window under Xvfb, each logging per frame the process's resident
# memory and the backend's device buffers (`--memory-log`). Reports, per run, the mean of the
# first hundred frames' samples against the mean of the last hundred (the growth), and fails if
# any grows by more than 5%.
#
#   tools/soak.sh [FRAMES] [DEMO_SECONDS] [OUT_DIR]     # defaults: 3000 frames, 600 s, soak/
#
# Uses the release build (cargo build --release --locked) wherever cargo puts it, or $HART.
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/target_dir.sh
frames=${1:-3000}
demo_s=${2:-600}
out=${3:-soak}
hart=${HART:-$(hart_binary)}
[ -x "$hart" ] || { echo "soak.sh: no hart binary at $hart (cargo build --release --locked)" >&2; exit 2; }
mkdir -p "$out"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

# The cloth (92K triangles, moving every frame: each frame refits the tree, and the builder
# thread rebuilds it) at a small size, two reflection bounces, the counters on.
scene=(--scene cloth --width 96 --height 60 --depth 2 --kernel fast)

for backend in cpu gpu; do
    echo "soak.sh: $frames frames on the $backend backend"
    rm -rf "$out/$backend"
    "$hart" render "${scene[@]}" --backend "$backend" --frames "$frames" --out "$out/$backend" \
        --memory-log "$out/$backend.csv" >"$out/$backend.log" 2>&1
done

if [ "$demo_s" -gt 0 ]; then
    if command -v xvfb-run >/dev/null 2>&1; then
        echo "soak.sh: the demo window for $demo_s s under Xvfb"
        xvfb-run -a "$hart" demo --scene cloth --width 320 --height 200 \
            --memory-log "$out/demo.csv" >"$out/demo.log" 2>&1 &
        wrapper=$!
        # SIGINT to the demo itself (xvfb-run, signalled, would take the X server away first).
        pid=""
        for _ in $(seq 100); do
            for c in $(cat "/proc/$wrapper/task/$wrapper/children" 2>/dev/null); do
                [ "$(cat "/proc/$c/comm" 2>/dev/null)" = hart ] && pid=$c
            done
            [ -n "$pid" ] && break
            sleep 0.1
        done
        [ -n "$pid" ] || { echo "soak.sh: the demo did not start:" >&2; tail "$out/demo.log" >&2; exit 1; }
        sleep "$demo_s"
        kill -INT "$pid"
        set +e
        wait "$wrapper"
        rc=$?
        set -e
        # The demo stops on the SIGINT and exits with 130.
        [ "$rc" -eq 130 ] || { echo "soak.sh: the demo exited with $rc:" >&2; tail "$out/demo.log" >&2; exit 1; }
    else
        echo "soak.sh: no xvfb-run: the demo is not soaked" >&2
    fi
fi

python3 - "$out" <<'PY'
import csv, os, sys
out = sys.argv[1]
rows, worst = [], 0.0
for run in ("cpu", "gpu", "demo"):
    p = os.path.join(out, run + ".csv")
    if not os.path.exists(p):
        continue
    r = list(csv.DictReader(open(p)))
    if len(r) < 200:
        sys.exit(f"soak.sh: {p}: {len(r)} frames, fewer than 200")
    for col in ("resident_bytes", "device_bytes"):
        v = [int(x[col]) for x in r]
        first, last = sum(v[:100]) / 100, sum(v[-100:]) / 100
        growth = (last - first) / first * 100 if first else 0.0
        worst = max(worst, growth)
        rows.append((run, len(r), col, first / 2**20, last / 2**20, max(v) / 2**20, growth))
lines = [f"{'run':<5} {'frames':>7} {'sample':<15} {'first 100 MiB':>13} {'last 100 MiB':>13} {'peak MiB':>9} {'growth':>7}"]
lines += [f"{a:<5} {n:>7} {c:<15} {f:>13.1f} {l:>13.1f} {m:>9.1f} {g:>6.2f}%" for a, n, c, f, l, m, g in rows]
text = "\n".join(lines)
print(text)
open(os.path.join(out, "soak.txt"), "w").write(text + "\n")
if worst > 5.0:
    sys.exit(f"soak.sh: memory grew by {worst:.2f}% (limit 5%)")
print("soak.sh: no sample grew by more than 5%")
PY
