#!/usr/bin/env bash
# Builds the page (tools/web_build.sh) and serves it on 127.0.0.1:PORT (default 8080). Open
# http://127.0.0.1:PORT/ in a browser with WebGPU (Chromium: --enable-unsafe-webgpu on Linux).
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/target_dir.sh
out=$(target_dir)/web
bash tools/web_build.sh "$out"
port=${1:-8080}
echo "web_serve.sh: http://127.0.0.1:$port/"
exec python3 -m http.server "$port" --bind 127.0.0.1 --directory "$out"
