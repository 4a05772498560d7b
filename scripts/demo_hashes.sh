#!/usr/bin/env bash
# Issue 10 is a pure refactor: every file `magswarm demo` writes keeps its bytes.
# Runs the demo into a temporary folder and compares each file's sha256 with
# scripts/demo.sha256. `--record` rewrites that list (only when an output is
# meant to change, and say why in the commit).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p magswarm
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
./target/release/magswarm demo --out "$out/demo" >/dev/null
(cd "$out/demo" && find . -type f | LC_ALL=C sort | xargs sha256sum) > "$out/now.sha256"
if [[ "${1:-}" == "--record" ]]; then
    cp "$out/now.sha256" scripts/demo.sha256
    echo "recorded $(wc -l < scripts/demo.sha256) files"
    exit 0
fi
if diff -u scripts/demo.sha256 "$out/now.sha256"; then
    echo "demo outputs: $(wc -l < scripts/demo.sha256) files byte-identical"
else
    echo "demo outputs changed (above)" >&2
    exit 1
fi
