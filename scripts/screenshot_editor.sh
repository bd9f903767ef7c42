#!/usr/bin/env bash
# Re-makes the book's figure of the editors' highlighting,
# book/src/figures/editor-highlighting.png: two shipped shows tokenized by
# the TextMate grammar (editors/textmate/show.tmLanguage.json) with a real
# TextMate engine (vscode-textmate on vscode-oniguruma, VS Code's own, run
# by node in editors/textmate/render/), coloured after VS Code's Dark+ theme,
# drawn by headless Chromium. VS Code itself cannot run on a machine without
# a display; this is the highlighting it would show.
#
#   scripts/screenshot_editor.sh [OUT.png]
#
# First checks every regex of the grammar on Oniguruma and that no shipped
# show has a token the grammar calls invalid (render.js --check); fails
# (exit 1) when either check fails or the screenshot is missing. Needs node
# and npm (the two packages are installed into editors/textmate/render/
# node_modules on the first run) and Chromium (installed with
# scripts/install-test-deps.sh when missing). Not run by CI; the grammar's
# Rust test (tests/textmate.rs) is.
set -euo pipefail

cd "$(dirname "$0")/.."
out=${1:-book/src/figures/editor-highlighting.png}
render=editors/textmate/render

command -v node >/dev/null 2>&1 || { echo "no node on the PATH" >&2; exit 1; }
if [ ! -d "$render/node_modules/vscode-textmate" ] || [ ! -d "$render/node_modules/vscode-oniguruma" ]; then
    (cd "$render" && npm ci --no-audit --no-fund >&2)
fi
node "$render/render.js" --check

bash scripts/install-test-deps.sh >&2 || exit 1
browser=""
for b in chromium chromium-browser google-chrome; do
    if command -v "$b" >/dev/null 2>&1; then browser=$b; break; fi
done

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
node "$render/render.js" --html "$work/highlighting.html" \
    shows/examples/ring_to_torus.show:5-35 shows/examples/music_pulse.show:7-28
rm -f "$out"
timeout 120 "$browser" --headless --no-sandbox --disable-gpu --disable-background-networking \
    --no-first-run --no-default-browser-check --user-data-dir="$work/profile" --hide-scrollbars \
    --host-resolver-rules="MAP * ~NOTFOUND" --window-size=1780,640 \
    --screenshot="$out" "file://$work/highlighting.html" >"$work/chromium.log" 2>&1 || true
if [ ! -s "$out" ]; then
    echo "FAIL: no screenshot; Chromium said:" >&2
    tail -n 20 "$work/chromium.log" >&2
    exit 1
fi
echo "screenshot: $out"
