#!/usr/bin/env bash
# Writes `washboard report` pages from the fixture sessions (one session,
# and two side by side) and loads each in headless Chromium: no console
# errors, no failed loads, every image resolved (check_report_browser.py).
# Installs Debian's chromium when it is missing (about 2 minutes here);
# the check itself takes a few seconds.
#
#   bash scripts/check_report_browser.sh [OUT_DIR]
#
# WASHBOARD names the binary to use (default: cargo run, debug build).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v chromium >/dev/null 2>&1; then
    echo "== installing chromium (Debian package)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi

out="${1:-$(mktemp -d)}"
mkdir -p "$out"
if [[ -n "${WASHBOARD:-}" ]]; then
    wb=("$WASHBOARD")
else
    wb=(cargo run -q -p washboard --)
fi

"${wb[@]}" report fixtures/sessions/ripples-import -o "$out/one"
"${wb[@]}" report fixtures/sessions/emulated-wheel fixtures/sessions/dem-wheel -o "$out/two"

# ripples-import: fig2, fig3, fig4a, fig4b. The pair (an emulated lab run
# beside a DEM run with the wheel): 5 + 4 figures (the six-pass DEM bed has
# no pattern, so no fig4a or fig4b) and the bifurcation across sessions
# (no collapse: neither grew a washboard with a saturated wavelength).
python3 scripts/check_report_browser.py "$out/one/index.html" "$out/one/screenshot.png" 4
python3 scripts/check_report_browser.py "$out/two/index.html" "$out/two/screenshot.png" 10
echo "screenshots: $out/one/screenshot.png $out/two/screenshot.png"
