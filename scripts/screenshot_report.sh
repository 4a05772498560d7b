#!/usr/bin/env bash
# Screenshots of a magswarm HTML report in headless Chromium, to look at what
# a person will see. The page is cut into tiles (the report is long): each
# tile is a small wrapper page that shows the report in an iframe shifted up.
#
#   scripts/screenshot_report.sh [report.html] [out_dir] [tile_height_px]
#
# Without a report it builds the sample one (cargo run -p report --example
# sample_report). Installs Debian's `chromium` when it is missing (needs root).
# Tiles stop at the first (nearly) empty one or after MAX_TILES (default 30);
# START_PX (default 0) starts the first tile that far down the page, e.g.
#   START_PX=3080 MAX_TILES=1 scripts/screenshot_report.sh r.html docs 1800
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
report="${1:-}"
out="${2:-$here/target/report-shots}"
tile_h="${3:-1600}"
width="${WIDTH:-1400}"
max_tiles="${MAX_TILES:-30}"
start_px="${START_PX:-0}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"

if [[ -z "$report" ]]; then
  report="$out/sample_report.html"
  (cd "$here" && cargo run -q -p report --example sample_report -- "$report")
fi
report="$(cd "$(dirname "$report")" && pwd)/$(basename "$report")"

browser="$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)"
if [[ -z "$browser" ]]; then
  echo "chromium not found: installing the Debian package" >&2
  apt-get update && apt-get install -y chromium
  browser="$(command -v chromium)"
fi

profile="$(mktemp -d)"
trap 'rm -rf "$profile"' EXIT

shot() { # wrapper.html png height
  "$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --hide-scrollbars --allow-file-access-from-files --user-data-dir="$profile" \
    --screenshot="$2" --window-size="$width,$3" "file://$1" >/dev/null 2>&1
}

for ((k = 0; k < max_tiles; k++)); do
  top=$((start_px + k * tile_h))
  wrapper="$out/.tile_$k.html"
  cat >"$wrapper" <<HTML
<!doctype html><html><head><meta charset="utf-8"><style>
html,body{margin:0;overflow:hidden;background:#fff}
iframe{position:absolute;left:0;top:-${top}px;width:${width}px;height:$((top + tile_h))px;border:0}
</style></head><body><iframe src="file://$report"></iframe></body></html>
HTML
  png="$out/report_$(printf %02d "$k").png"
  shot "$wrapper" "$png" "$tile_h"
  rm -f "$wrapper"
  # An empty (past the end) tile compresses to a few kilobytes.
  if [[ $(stat -c %s "$png") -lt 12000 ]]; then
    rm -f "$png"
    break
  fi
  echo "$png"
done
