# Sourced by the scripts in tools/: where cargo puts a workspace's builds, so that they find
# the binary wherever that is (CARGO_TARGET_DIR, a cargo config's build.target-dir, or target/).

# target_dir [MANIFEST]: the target directory of MANIFEST's workspace (default ./Cargo.toml).
target_dir() {
    local manifest=${1:-Cargo.toml} dir
    dir=$(cargo metadata --format-version 1 --no-deps --manifest-path "$manifest" 2>/dev/null |
        sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')
    if [ -z "$dir" ]; then
        # No cargo here (a binary carried to another machine): the variable, or the default.
        dir=${CARGO_TARGET_DIR:-$(dirname "$manifest")/target}
    fi
    echo "$dir"
}

# hart_binary: the release build of hart (`cargo build --release`).
hart_binary() {
    echo "$(target_dir)/release/hart"
}
