#!/usr/bin/env bash
# The whole test suite, as CI runs it (.ci/run calls exactly this).
# - Installs lavapipe (Mesa's software Vulkan) when no Vulkan driver is present, and Xvfb for the
#   demo's window test when it is missing, if the machine is Debian/Ubuntu with root; the Slurm
#   test (tools/slurm_test.sh) installs Slurm, munge and MariaDB the same way.
# - Builds and runs every test once, in the release profile (the same target directory as
#   `cargo run --release`), then checks formatting and clippy.
# - With CI=true, GPU tests fail rather than skip when no adapter is found.
set -euo pipefail
cd "$(dirname "$0")/.."

have_vulkan() {
    # A driver manifest in either folder (an empty folder is no reason to reinstall), and the loader.
    { compgen -G '/usr/share/vulkan/icd.d/*.json' || compgen -G '/etc/vulkan/icd.d/*.json'; } >/dev/null &&
        { ldconfig -p 2>/dev/null | grep -q 'libvulkan\.so\.1'; }
}

if ! have_vulkan; then
    if [ -f /etc/debian_version ] && [ "$(id -u)" = 0 ]; then
        echo "test.sh: no Vulkan driver found; installing lavapipe (mesa-vulkan-drivers libvulkan1)"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
    else
        echo "test.sh: no Vulkan driver found and cannot install one here; GPU tests will skip (or fail under CI=true)" >&2
    fi
fi

# The demo's window test runs under Xvfb.
if ! command -v xvfb-run >/dev/null 2>&1; then
    if [ -f /etc/debian_version ] && [ "$(id -u)" = 0 ]; then
        echo "test.sh: installing xvfb for the demo's window test"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb xauth >/dev/null
    else
        echo "test.sh: xvfb-run not found and cannot install it here; the demo test will skip (or fail under CI=true)" >&2
    fi
fi

# A private shader cache: reproducible timings, no stale cache between runs.
MESA_SHADER_CACHE_DIR="$(mktemp -d)"
export MESA_SHADER_CACHE_DIR
trap 'rm -rf "$MESA_SHADER_CACHE_DIR"' EXIT
# Harmless window-system probing noise from Mesa otherwise.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$MESA_SHADER_CACHE_DIR}"

cargo test --release --locked
# Emulated-unit counters must not depend on how many threads llvmpipe runs: every test of the
# emulated unit's mechanisms again (buffers, queue, passes, reuse, other shapes, all off), on one
# thread. The two comparisons of every stack and IST are left out here: they exercise the
# traversal's arithmetic, not how the rounds and the cache replay are scheduled, and would take
# the run past its time.
if [ -e /usr/share/vulkan/icd.d/lvp_icd.x86_64.json ] || [ -n "${CI:-}" ]; then
    LP_NUM_THREADS=1 cargo test --release --locked --test gpu_tni -- \
        --skip wald_kernels_equal_their_twins --skip watertight_kernels_equal_their_twins
fi
# The fuzz targets' inputs are replayed by tests/fuzz_regressions.rs above. With a nightly
# toolchain each target is also fuzzed for HART_FUZZ_SECONDS (default 20) when its sanitizer build
# is already there (in the fuzz crate's target directory): building it from nothing takes about
# 11 minutes on 2 cores, which a fresh clone's run cannot afford; HART_FUZZ_SECONDS set builds it.
. tools/target_dir.sh
if rustup run nightly rustc --version >/dev/null 2>&1; then
    if compgen -G "$(target_dir fuzz/Cargo.toml)/*/release/ply" >/dev/null || [ -n "${HART_FUZZ_SECONDS:-}" ]; then
        bash tools/fuzz.sh "${HART_FUZZ_SECONDS:-20}"
    else
        echo "test.sh: fuzzing skipped (no sanitizer build of fuzz/ yet; HART_FUZZ_SECONDS=20 tools/test.sh builds and runs it)"
    fi
fi
# Sweeps and frame-range renders as Slurm job arrays on a one-node cluster (installs Slurm),
# with the binary found where cargo put it (tools/target_dir.sh), CARGO_TARGET_DIR included.
[ "$(CARGO_TARGET_DIR=/nowhere/else bash -c '. tools/target_dir.sh; hart_binary')" = /nowhere/else/release/hart ] ||
    { echo "test.sh: tools/target_dir.sh does not follow CARGO_TARGET_DIR" >&2; exit 1; }
bash tools/slurm_test.sh
# The web build and its test in headless Chromium (installs rustc-web, rust-web-src, lld,
# chromium and wasm-bindgen-cli where missing; docs/web.md).
bash tools/web_test.sh
cargo fmt --check
cargo clippy --release --locked --all-targets -- -D warnings
echo "test.sh: all tests passed"
