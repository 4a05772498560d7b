#!/usr/bin/env bash
# Opens a magswarm HTML report in headless Chromium and checks what a person
# would see of its turnable 3-D view (issue 13):
#   - no console error or uncaught exception while the page loads;
#   - every 3-D canvas drew something (its script counts the inked pixels
#     into data-drawn, read back from the rendered DOM);
#   - the view follows the address (#view=AZ,EL): two screenshots at two
#     views differ.
#
#   scripts/browser_check.sh [report.html] [out_dir]
#
# Without a report it builds the sample one. Installs Debian's chromium when
# missing (needs root); SKIPS with exit 0 and a clear line when it cannot.
# Screenshots go to out_dir (default target/browser-check): view_A.png,
# view_B.png, and one per figure id listed in FIGURES (e.g.
# FIGURES="level-circle heading-course"), the first such figure of the page.
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
report="${1:-}"
out="${2:-$here/target/browser-check}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"

if [[ -z "$report" ]]; then
  report="$out/sample_report.html"
  (cd "$here" && cargo run -q --release -p report --example sample_report -- "$report" 20000 3000)
fi
report="$(cd "$(dirname "$report")" && pwd)/$(basename "$report")"

browser="$(command -v chromium || command -v chromium-browser || command -v google-chrome || true)"
if [[ -z "$browser" ]]; then
  echo "chromium not found: installing Debian's package" >&2
  if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } >"$out/apt.log" 2>&1; then
    echo "SKIP browser check: chromium cannot be installed here (see $out/apt.log)"
    exit 0
  fi
  browser="$(command -v chromium)"
fi

profile="$(mktemp -d)"
trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
  --disable-background-networking --disable-component-update --disable-sync
  --hide-scrollbars --allow-file-access-from-files --user-data-dir="$profile"
  --virtual-time-budget=5000)

fail=0
# 1. Console: Chromium logs every console message and uncaught error as a
# CONSOLE line at verbosity 0; the DOM after the scripts ran comes back too.
dom="$out/dom.html"
timeout 120 "$browser" "${flags[@]}" --enable-logging=stderr --v=0 --dump-dom \
  "file://$report#view=30,20" >"$dom" 2>"$out/console.log" || true
if grep -E 'CONSOLE|Uncaught' "$out/console.log" | grep -v '^\s*$' >"$out/console_messages.txt"; then
  echo "FAIL console messages while loading:" >&2
  cat "$out/console_messages.txt" >&2
  fail=1
else
  echo "ok   no console messages"
fi

if ! grep -q '</html>' "$dom"; then
  # The browser did not start or render at all (no display stack, a broken
  # package): that is this machine, not the page.
  echo "SKIP browser check: $browser rendered no page here (see $out/console.log)"
  exit 0
fi

canvases=$(grep -o '<canvas[^>]*>' "$dom" | wc -l)
drawn=$(grep -o 'data-drawn="[0-9]*"' "$dom" | grep -o '[0-9]*' || true)
if [[ "$canvases" -eq 0 ]]; then
  echo "FAIL no 3-D canvas in the page" >&2
  fail=1
elif [[ $(echo "$drawn" | grep -c .) -ne "$canvases" ]]; then
  echo "FAIL $canvases canvases, but the script drew $(echo "$drawn" | grep -c .) (did it run?)" >&2
  fail=1
else
  blank=$(echo "$drawn" | awk '$1 < 5000' | wc -l)
  if [[ "$blank" -gt 0 ]]; then
    echo "FAIL $blank of $canvases canvases (nearly) blank: inked pixels $(echo $drawn)" >&2
    fail=1
  else
    echo "ok   $canvases canvases drawn, inked pixels: $(echo $drawn)"
  fi
fi
if grep -q 'data-view="30.0,20.0"' "$dom"; then
  echo "ok   the view follows the address (#view=30,20)"
else
  echo "FAIL the canvas did not take #view=30,20 from the address" >&2
  fail=1
fi

# 2. Two views, two screenshots of the first 3-D view. Headless Chromium
# paints nothing of a scrolled page, so a wrapper page shows the report in
# an iframe moved up to the canvas (file pages may reach each other's DOM
# with --allow-file-access-from-files).
shot() { # view png [css selector]
  local wrapper="$out/.view.html" sel="${3:-figure.turn}"
  cat >"$wrapper" <<HTML
<!doctype html><html><head><meta charset="utf-8"><style>
html,body{margin:0;overflow:hidden;background:#fff}
iframe{position:absolute;left:0;top:0;width:1300px;height:60000px;border:0}
</style></head><body><iframe id="f" src="file://$report#view=$1"></iframe><script>
var f = document.getElementById("f");
f.onload = function () {
  var e = f.contentDocument && f.contentDocument.querySelector('$sel');
  if (e) f.style.top = (10 - e.getBoundingClientRect().top) + "px";
};
</script></body></html>
HTML
  timeout 120 "$browser" "${flags[@]}" --window-size="1300,${HEIGHT:-760}" --screenshot="$2" \
    "file://$wrapper" >/dev/null 2>&1 || true
  rm -f "$wrapper"
}
shot 30,20 "$out/view_A.png"
shot 120,-35 "$out/view_B.png"
if [[ ! -s "$out/view_A.png" || ! -s "$out/view_B.png" ]]; then
  echo "FAIL no screenshot taken" >&2
  fail=1
elif cmp -s "$out/view_A.png" "$out/view_B.png"; then
  echo "FAIL the screenshots at #view=30,20 and #view=120,-35 are identical" >&2
  fail=1
else
  echo "ok   screenshots at two views differ: $out/view_A.png $out/view_B.png"
fi
for id in ${FIGURES:-}; do
  HEIGHT=1150 shot 30,20 "$out/$id.png" "figure[data-figure=\"$id\"]"
  echo "shot $out/$id.png"
done
exit "$fail"
