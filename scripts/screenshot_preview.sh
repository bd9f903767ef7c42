#!/usr/bin/env bash
# Writes the book's picture of the preview, book/src/figures/preview.png:
# figure 5's preview.html from its audience at show time 7.5 s, 800 × 600,
# as the browser test that checks it takes it (tests/browser.rs).
#
#   scripts/screenshot_preview.sh [OUT.png]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-book/src/figures/preview.png}
bash scripts/install-test-deps.sh >&2
SHOWC_REQUIRE_BROWSER=1 SHOWC_SCREENSHOT_OUT="$(cd "$(dirname "$out")" && pwd)/$(basename "$out")" \
    cargo test --release --quiet --test browser the_books_screenshot_of_the_preview >&2
echo "wrote $out"
