#!/usr/bin/env bash
# Builds the web page (web/) into OUT (default: the target directory's web/): the library and
# web/src compiled to wasm32-unknown-unknown with wgpu's WebGPU backend, wasm-bindgen's glue,
# and web/www's page.
#
# Two routes to the wasm32 standard library:
# - rustup with the target (`rustup target add wasm32-unknown-unknown`): the ordinary build.
# - Debian's rustc-web, rust-web-src and lld (where rustup cannot fetch the target): that
#   compiler builds the standard library from its source (-Zbuild-std, allowed on a stable
#   compiler by RUSTC_BOOTSTRAP=1) and lld's wasm-ld links. As root on Debian this script
#   installs the three packages when they are missing.
# wasm-bindgen-cli is installed from the crate registry into the target directory at the exact
# version of the wasm-bindgen crate in Cargo.lock (the two must match).
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/target_dir.sh
target=$(target_dir)
out=${1:-$target/web}

if rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
    echo "web_build.sh: rustup's wasm32-unknown-unknown"
    build=(cargo build --release --locked -p hart-web --target wasm32-unknown-unknown)
else
    if ! { [ -x /usr/bin/rustc ] && [ -d /usr/lib/rustlib/src/rust/library ] && command -v wasm-ld >/dev/null; }; then
        if [ -f /etc/debian_version ] && [ "$(id -u)" = 0 ]; then
            echo "web_build.sh: installing rustc-web, rust-web-src and lld"
            apt-get update -qq
            DEBIAN_FRONTEND=noninteractive apt-get install -y -qq rustc-web rust-web-src lld >/dev/null
        else
            echo "web_build.sh: no wasm32 standard library: \`rustup target add wasm32-unknown-unknown\`, or on Debian" \
                "\`apt-get install rustc-web rust-web-src lld\`" >&2
            exit 1
        fi
    fi
    echo "web_build.sh: Debian's rustc-web ($(/usr/bin/rustc --version)), the standard library from its source"
    export RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_LINKER=wasm-ld
    build=(cargo build --release --locked -p hart-web --target wasm32-unknown-unknown -Zbuild-std=std,panic_abort)
fi
"${build[@]}"

version=$(sed -n '/^name = "wasm-bindgen"$/{n;s/^version = "\(.*\)"$/\1/p;}' Cargo.lock)
bindgen=$target/tools/bin/wasm-bindgen
if ! { [ -x "$bindgen" ] && "$bindgen" --version | grep -q " $version\$"; }; then
    echo "web_build.sh: installing wasm-bindgen-cli $version"
    # Not --locked: its lock file names versions this registry may not have.
    env -u RUSTC -u RUSTC_BOOTSTRAP cargo install -q wasm-bindgen-cli --version "$version" --root "$target/tools"
fi
rm -rf "$out"
mkdir -p "$out"
"$bindgen" --target web --out-dir "$out/pkg" "$target/wasm32-unknown-unknown/release/hart_web.wasm"
cp web/www/* "$out/"
echo "web_build.sh: the page is in $out ($(du -sh "$out" | cut -f1))"
