#!/usr/bin/env bash
# Screenshot of a `glpipe compare --report` page in headless Chromium (Debian's chromium package).
#   scripts/report_screenshot.sh out/report/index.html docs/report.png [WIDTHxHEIGHT]
set -euo pipefail
page=$(realpath "$1")
out=$2
size=${3:-1400x900}
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
  --disable-component-update --disable-sync --hide-scrollbars --user-data-dir="$profile" \
  --window-size="${size/x/,}" --screenshot="$(realpath -m "$out")" "file://$page" 2>/dev/null
echo "wrote $out"
