#!/usr/bin/env bash
# The browser test: builds the page, serves it on loopback, renders frames of built-in scenes
# with `fast` and `emulate` in Debian's headless Chromium (SwiftShader's WebGPU adapter, no GPU
# needed) through web/test/run.mjs, then compares what the page read back with the golden model
# computed natively (tests/web_page.rs). Installs chromium (as root on Debian) and the driver
# (playwright-core, from the npm registry, pointed at that chromium) when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/target_dir.sh
out=$(target_dir)/web
bash tools/web_build.sh "$out"

chrome=$(command -v chromium || command -v chromium-headless-shell || true)
if [ -z "$chrome" ]; then
    if [ -f /etc/debian_version ] && [ "$(id -u)" = 0 ]; then
        echo "web_test.sh: installing chromium"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
        chrome=$(command -v chromium)
    else
        echo "web_test.sh: no chromium and cannot install it here" >&2
        exit 1
    fi
fi
(cd web/test && npm ci --no-audit --no-fund --silent)

port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
python3 -m http.server "$port" --bind 127.0.0.1 --directory "$out" >/dev/null 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 50); do
    python3 -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$port/index.html')" 2>/dev/null && break
    sleep 0.1
done
# The dropped-file cases fetch these from the page's server.
mkdir -p "$out/tests/data"
cp -r tests/data/gltf tests/data/ply "$out/tests/data/"
results=$out/results.json
rm -f "$results"
node web/test/run.mjs "http://127.0.0.1:$port" "$results" "$chrome"
HART_WEB_RESULTS=$results cargo test --release --locked --test web_page -- --ignored --nocapture
