#!/usr/bin/env bash
# Installs what the tests need beyond Cargo.toml: Debian's Chromium, which
# tests/browser.rs drives headless (report.html, preview.html).
#
#   scripts/install-test-deps.sh
#
# Does nothing when a Chromium is already on the PATH. Installs the
# `chromium` package with apt-get (as root, or through sudo), updating the
# package lists only if the first attempt fails. Exits 0 when a Chromium is
# there afterwards and 1, saying why, when it cannot be installed; the
# browser tests then skip with that message (unless SHOWC_REQUIRE_BROWSER
# is set, as .ci/run sets it after a successful install).
set -uo pipefail

have() {
    for b in chromium chromium-browser google-chrome; do
        if command -v "$b" >/dev/null 2>&1; then
            echo "browser: $("$b" --version 2>/dev/null | head -n 1)"
            return 0
        fi
    done
    return 1
}

if have; then exit 0; fi

if [ "$(id -u)" -eq 0 ]; then
    as_root=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    as_root=(sudo -n)
else
    echo "cannot install Chromium: not root and no password-less sudo" >&2
    exit 1
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "cannot install Chromium: no apt-get (install chromium with this system's package manager)" >&2
    exit 1
fi

echo "installing Debian's chromium" >&2
export DEBIAN_FRONTEND=noninteractive
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! "${as_root[@]}" apt-get install -y --no-install-recommends chromium >"$log" 2>&1; then
    "${as_root[@]}" apt-get update >"$log" 2>&1
    if ! "${as_root[@]}" apt-get install -y --no-install-recommends chromium >"$log" 2>&1; then
        echo "cannot install Chromium: apt-get failed:" >&2
        tail -n 20 "$log" >&2
        exit 1
    fi
fi
have || { echo "cannot install Chromium: installed, yet not on the PATH" >&2; exit 1; }
