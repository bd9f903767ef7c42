#!/usr/bin/env bash
# Renders a show's report.html in headless Chromium and checks it.
#
#   scripts/screenshot_report.sh [SHOW] [OUT_DIR]
#
# SHOW defaults to shows/paper/fig5_sphere_square.show, OUT_DIR to
# build/report-screenshot. Writes OUT_DIR/report.html, OUT_DIR/report.png
# (1280 px wide, the top 4000 px of the page) and OUT_DIR/chromium.log, and
# fails (exit 1) when
#   - the page names a URL other than the SVG and XLink namespaces
#     (report.html must be self-contained: no network at all),
#   - Chromium logs a console error or a failed or attempted network load,
#   - or the screenshot is missing.
# Installs Debian's `chromium` package when no Chromium is on the PATH,
# with scripts/install-test-deps.sh.
set -euo pipefail

cd "$(dirname "$0")/.."
show=${1:-shows/paper/fig5_sphere_square.show}
out=${2:-build/report-screenshot}
mkdir -p "$out"
out=$(cd "$out" && pwd)

bash scripts/install-test-deps.sh >&2 || exit 1
browser=""
for b in chromium chromium-browser google-chrome; do
    if command -v "$b" >/dev/null 2>&1; then browser=$b; break; fi
done

# The report: through the CLI when it writes report.html, else through the
# example that calls showc::html::report_html directly.
cargo build --release --quiet --bin showc --example report_html
build_dir=$(mktemp -d)
trap 'rm -rf "$build_dir"' EXIT
./target/release/showc --quiet build "$show" -o "$build_dir/out" >/dev/null 2>&1 || true
if [ -f "$build_dir/out/report.html" ]; then
    cp "$build_dir/out/report.html" "$out/report.html"
else
    ./target/release/examples/report_html "$show" "$out/report.html" >/dev/null
fi
html="$out/report.html"
echo "report.html: $(wc -c <"$html") bytes"

status=0
# No URL but the namespaces.
urls=$(grep -oE '(https?|ftp)://[^"'"'"' )<>]*' "$html" | grep -vE '^http://www\.w3\.org/(2000/svg|1999/xlink)$' || true)
if [ -n "$urls" ]; then
    echo "FAIL: external URLs in report.html:" >&2
    echo "$urls" | sort -u >&2
    status=1
fi
# No script, no external stylesheet or image.
if grep -qiE '<script|<link |<img |<iframe|@import|url\(' "$html"; then
    echo "FAIL: report.html loads or runs something (script, link, img, iframe, @import, url())" >&2
    status=1
fi

rm -f "$out/report.png" "$out/netlog.json"
# Every request is logged (--log-net-log) and none can leave the machine
# (every host name resolves to nothing).
profile=$(mktemp -d)
timeout 120 "$browser" --headless --disable-gpu --no-sandbox --no-first-run --no-default-browser-check \
    --user-data-dir="$profile" --hide-scrollbars --enable-logging=stderr --v=0 \
    --log-net-log="$out/netlog.json" --host-resolver-rules="MAP * ~NOTFOUND" \
    --window-size=1280,4000 --screenshot="$out/report.png" "file://$html" \
    >"$out/chromium.log" 2>&1 || true
rm -rf "$profile"
if [ ! -s "$out/report.png" ]; then
    echo "FAIL: no screenshot (see $out/chromium.log)" >&2
    status=1
else
    echo "screenshot: $out/report.png"
fi
# Console messages are logged as `INFO:CONSOLE:line] "..."`; the page has
# no script, so any message at all is a fault.
if grep -qE 'CONSOLE' "$out/chromium.log"; then
    echo "FAIL: console messages:" >&2
    grep -E 'CONSOLE' "$out/chromium.log" >&2
    status=1
fi
# The page's own requests are those of the file:// network isolation key
# (the browser's background requests have other keys); any that is not a
# file: URL is a network load.
if [ -s "$out/netlog.json" ] && command -v python3 >/dev/null 2>&1; then
    loads=$(python3 - "$out/netlog.json" <<'PY'
import json, sys
try:
    events = json.load(open(sys.argv[1])).get("events", [])
except ValueError:
    # Chromium may leave the log unterminated; the events are still there.
    text = open(sys.argv[1]).read().rstrip().rstrip(",")
    events = json.loads(text + "]}").get("events", [])
urls = set()
for e in events:
    p = e.get("params") or {}
    if "file://" in str(p.get("network_isolation_key", "")) and not str(p.get("url", "file:")).startswith(("file:", "data:")):
        urls.add(p["url"])
print("\n".join(sorted(urls)))
PY
)
    if [ -n "$loads" ]; then
        echo "FAIL: the page requested:" >&2
        echo "$loads" >&2
        status=1
    fi
else
    echo "warning: no network log (or no python3): network loads not checked" >&2
fi
# The DOM as Chromium parsed it: every inline SVG survived.
profile=$(mktemp -d)
dom=$(timeout 120 "$browser" --headless --disable-gpu --no-sandbox --no-first-run \
    --user-data-dir="$profile" --dump-dom "file://$html" 2>/dev/null || true)
rm -rf "$profile"
want=$(grep -o '<svg' "$html" | wc -l || true)
got=$(printf '%s' "$dom" | grep -o '<svg' | wc -l || true)
echo "inline SVGs: $want in the file, $got in Chromium's DOM"
if [ "$want" -ne "$got" ]; then
    echo "FAIL: Chromium's DOM lost SVGs" >&2
    status=1
fi
[ "$status" -eq 0 ] && echo "ok: no external URL, no console error, no network load"
exit "$status"
