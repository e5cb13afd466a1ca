#!/usr/bin/env bash
# Screenshots of three pages of the built site (bash run.sh docs first) with headless Chromium, offline:
#   bash docs/screenshot.sh [OUTDIR]      (default docs/_build/screenshots)
# writes index.png, api-simulate.png (the API page of nonholo_ctrl.simulate.simulate) and
# gallery-posture.png (the gallery page of examples/posture_stabilization.py). Needs chromium
# (Debian: apt-get install chromium).
set -euo pipefail
cd "$(dirname "$0")"
html="$PWD/_build/html"
out="${1:-_build/screenshots}"
mkdir -p "$out"
browser="$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)"
if [ -z "$browser" ]; then
    echo "no chromium found: apt-get install chromium" >&2
    exit 2
fi
profile="$(mktemp -d)"
trap 'rm -rf "$profile"' EXIT
shot() {  # shot PAGE PNG HEIGHT
    [ -f "$html/$1" ] || { echo "missing $html/$1: build the site first (bash run.sh docs)" >&2; exit 2; }
    timeout 120 "$browser" --headless --no-sandbox --disable-gpu --disable-dev-shm-usage --hide-scrollbars \
        --no-first-run --user-data-dir="$profile" --window-size="1280,$3" --virtual-time-budget=5000 \
        --screenshot="$out/$2" "file://$html/$1" 2>/dev/null
    echo "$out/$2"
}
shot index.html index.png 1400
shot api/nonholo_ctrl.simulate.simulate.html api-simulate.png 2200
shot gallery/posture_stabilization.html gallery-posture.png 1800
