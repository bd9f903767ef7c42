#!/usr/bin/env bash
# Installs what the tests need beyond Cargo.toml: Debian's Chromium, which
# tests/browser.rs drives headless (report.html, preview.html), and Debian's
# Neovim, the second real client of `showc lsp` (tests/neovim.rs).
#
#   scripts/install-test-deps.sh
#
# Installs each package (`chromium`, `neovim`) only when its binary is not
# already on the PATH, with apt-get (as root, or through sudo), updating the
# package lists only if the first attempt fails. Exits 0 when both are there
# afterwards and 1, saying why, when one cannot be installed; the tests that
# need it then skip with that message (unless SHOWC_REQUIRE_BROWSER or
# SHOWC_REQUIRE_NVIM is set, as .ci/run sets each after a successful
# install).
set -uo pipefail

have_browser() {
    for b in chromium chromium-browser google-chrome; do
        if command -v "$b" >/dev/null 2>&1; then
            echo "browser: $("$b" --version 2>/dev/null | head -n 1)"
            return 0
        fi
    done
    return 1
}

have_nvim() {
    if command -v nvim >/dev/null 2>&1; then
        echo "neovim: $(nvim --version 2>/dev/null | head -n 1)"
        return 0
    fi
    return 1
}

# install_package NAME PACKAGE CHECK: installs PACKAGE with apt-get unless CHECK
# already succeeds; returns 0 when CHECK succeeds afterwards.
install_package() {
    local name=$1 package=$2 check=$3
    if "$check"; then return 0; fi
    local as_root
    if [ "$(id -u)" -eq 0 ]; then
        as_root=()
    elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        as_root=(sudo -n)
    else
        echo "cannot install $name: not root and no password-less sudo" >&2
        return 1
    fi
    if ! command -v apt-get >/dev/null 2>&1; then
        echo "cannot install $name: no apt-get (install $package with this system's package manager)" >&2
        return 1
    fi
    echo "installing Debian's $package" >&2
    export DEBIAN_FRONTEND=noninteractive
    local log
    log=$(mktemp)
    if ! "${as_root[@]}" apt-get install -y --no-install-recommends "$package" >"$log" 2>&1; then
        "${as_root[@]}" apt-get update >"$log" 2>&1
        if ! "${as_root[@]}" apt-get install -y --no-install-recommends "$package" >"$log" 2>&1; then
            echo "cannot install $name: apt-get failed:" >&2
            tail -n 20 "$log" >&2
            rm -f "$log"
            return 1
        fi
    fi
    rm -f "$log"
    "$check" || { echo "cannot install $name: installed, yet not on the PATH" >&2; return 1; }
}

status=0
install_package Chromium chromium have_browser || status=1
install_package Neovim neovim have_nvim || status=1
exit "$status"
