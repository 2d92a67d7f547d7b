#!/usr/bin/env bash
# One prepared check for a machine with a real GPU: the adapter, trace throughput of every kernel
# on every built-in scene, Table 4, frames per second with the tree pipeline off and on, and a
# default render, all into one folder, within 8 minutes.
#
#   tools/gpu_check.sh [OUT_DIR] [HART_BINARY]
#
# OUT_DIR defaults to gpu_check/ (or $OUT when set, as on a lent device machine); HART_BINARY to
# the release build wherever cargo puts it (tools/target_dir.sh; build it first: cargo build
# --release --locked). Each step has its own
# time limit, so a slow step is cut and reported, and the others still run. Exit status: the
# number of steps that failed.
set -uo pipefail
cd "$(dirname "$0")/.."

. tools/target_dir.sh
out="${1:-${OUT:-gpu_check}}"
hart="${2:-$(hart_binary)}"
mkdir -p "$out"
if [ ! -x "$hart" ]; then
    echo "gpu_check: no hart binary at $hart (cargo build --release --locked)" >&2
    exit 1
fi
# A driver outside the default folders (NVIDIA containers keep it under /usr/local/nvidia).
nv=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ -z "${VK_DRIVER_FILES:-}" ] && [ -e "$nv" ]; then
    export VK_DRIVER_FILES="$nv"
fi
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

failed=0
# step NAME SECONDS COMMAND...: stdout to NAME.out (JSON for the --json steps), stderr to NAME.err.
step() {
    local name="$1" limit="$2"
    shift 2
    local t0=$SECONDS
    timeout "$limit" "$@" >"$out/$name.out" 2>"$out/$name.err"
    local rc=$?
    printf '%-10s rc %3d  %4d s\n' "$name" "$rc" "$((SECONDS - t0))" | tee -a "$out/summary.txt"
    [ "$rc" -eq 0 ] || failed=$((failed + 1))
}

: >"$out/summary.txt"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv >"$out/nvidia-smi.csv" 2>/dev/null || true
step info 30 "$hart" info --json
# The GPU kernels and the golden model's wave (the goal fast >= golden); golden-emulate, the
# emulated units' twin, would add CPU minutes that say nothing of the GPU.
step trace 150 "$hart" bench --trace --json --repeat 3 --kernels plain,fast,emulate,golden
step table4 120 "$hart" tables --table 4 --json
step fps 60 "$hart" bench --fps --json --frames 12 --repeat 2 --width 1920 --height 1200 --out "$out"
# The default render (cloth, 16 frames, 1920x1200, D = 2) and the same at D = 0; of the frames
# only the last is kept (the statistics hold the rest).
step render 70 "$hart" render --backend gpu --out "$out/render" --stats "$out/render_stats.json"
step render_d0 50 "$hart" render --backend gpu --depth 0 --out "$out/render_d0" --stats "$out/render_d0_stats.json"
for d in "$out/render" "$out/render_d0"; do
    ls "$d"/frame_*.png 2>/dev/null | head -n -1 | xargs -r rm -f
done
echo "gpu_check: $failed step(s) failed; results in $out/" | tee -a "$out/summary.txt"
exit "$failed"
