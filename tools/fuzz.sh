#!/usr/bin/env bash
# Coverage-guided fuzzing of hart's readers (cargo-fuzz, libFuzzer, AddressSanitizer), each
# target for a bounded time, seeded from the real files the tests use:
#
#   tools/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     # default 60 s, every target
#
# Targets: ply obj gltf scene_toml sequence_toml hardware_toml (fuzz/fuzz_targets/, bodies in
# src/fuzzing.rs). New coverage is kept in fuzz/corpus/TARGET (minimized at the end); an input that
# crashes or hangs a reader is copied to tests/data/fuzz/TARGET/, which tests/fuzz_regressions.rs
# replays on stable Rust in every test run. (The grown corpus stays local: it is tens of MB.) Ends with a table of executions and coverage per
# target, and exit code 1 if anything was found.
#
# cargo-fuzz passes nightly-only flags (-Zsanitizer) to rustc: with a nightly toolchain it is
# used; otherwise the stable one runs them with RUSTC_BOOTSTRAP=1.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
shift || true
all=(ply obj gltf scene_toml sequence_toml hardware_toml)
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")

if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "fuzz.sh: installing cargo-fuzz"
    cargo install cargo-fuzz --locked
fi
toolchain=()
if rustup run nightly rustc --version >/dev/null 2>&1; then
    toolchain=(+nightly)
    echo "fuzz.sh: on $(rustup run nightly rustc --version)"
else
    export RUSTC_BOOTSTRAP=1
    echo "fuzz.sh: no nightly toolchain; $(rustc --version) with RUSTC_BOOTSTRAP=1"
fi

seeds() { # TARGET: the folders it is seeded from
    case $1 in
    ply) echo tests/data/ply fuzz/seeds/ply ;;
    obj) echo fuzz/seeds/obj ;;
    gltf) echo tests/data/gltf ;;
    scene_toml) echo scenes ;;
    sequence_toml) echo fuzz/seeds/sequence_toml ;;
    hardware_toml) echo hw ;;
    *) echo "fuzz.sh: unknown target $1 (${all[*]})" >&2; exit 2 ;;
    esac
}

cd fuzz
cargo "${toolchain[@]}" fuzz build -O
cd ..
summary=()
found=0
for t in "${targets[@]}"; do
    read -r -a dirs <<<"$(seeds "$t")"
    mkdir -p "fuzz/corpus/$t" "fuzz/artifacts/$t"
    # Findings of earlier runs are in tests/data/fuzz already (renamed after what they show).
    find "fuzz/artifacts/$t" -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'leak-*' \) -delete
    # Seed files (not the licences and READMEs beside them) in a scratch folder libFuzzer reads.
    work=$(mktemp -d)
    for d in "${dirs[@]}"; do
        find "$d" -maxdepth 1 -type f ! -name '*.md' ! -name 'LICENSE*' -exec cp {} "$work/" \;
    done
    log="fuzz/artifacts/$t/run.log"
    echo "== $t: $secs s, seeds from ${dirs[*]}"
    set +e
    (cd fuzz && cargo "${toolchain[@]}" fuzz run -O "$t" "corpus/$t" "$work" -- \
        -max_total_time="$secs" -timeout=20 -rss_limit_mb=4096 -max_len=1048576 \
        -print_final_stats=1 -artifact_prefix="artifacts/$t/") >"$log" 2>&1
    rc=$?
    set -e
    rm -rf "$work"
    # (`|| true`: a log without the line leaves the field empty rather than ending the script.)
    runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1 || true)
    speed=$(grep -oE 'stat::average_exec_per_sec: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1 || true)
    cov=$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -1 || true)
    crashes=$(find "fuzz/artifacts/$t" -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'leak-*' \) | wc -l)
    if [ "$crashes" -gt 0 ] || [ $rc -ne 0 ]; then
        found=1
        mkdir -p "tests/data/fuzz/$t"
        find "fuzz/artifacts/$t" -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'leak-*' \) \
            -exec cp {} "tests/data/fuzz/$t/" \;
        echo "   found something (exit $rc): inputs copied to tests/data/fuzz/$t/; the log: $log"
        grep -E 'panicked|ERROR|SUMMARY' "$log" | sed -n '1,5s/^/   /p' || true
    fi
    # Keep only the inputs that add coverage.
    (cd fuzz && cargo "${toolchain[@]}" fuzz cmin -O "$t" "corpus/$t" >/dev/null 2>&1) || true
    summary+=("$(printf '%-14s %12s %10s %-22s %8s %8s' "$t" "${runs:-?}" "${speed:-?}" "${cov:-?}" "$(find "fuzz/corpus/$t" -type f | wc -l)" "$crashes")")
done
printf '\n%-14s %12s %10s %-22s %8s %8s\n' target executions "exec/s" coverage corpus found
printf '%s\n' "${summary[@]}"
exit $found
