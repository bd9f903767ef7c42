#!/bin/sh
# The long robustness run, outside CI, resumable (see the book's
# "Robustness" chapter). Run from the repository's root:
#
#   fuzz/long_run.sh fuzz [RUNS]      cargo-fuzz on parse + lower (RUNS
#                                     executions, default 1000000); the corpus
#                                     in fuzz/corpus/parse_lower carries over
#                                     from one run to the next
#   fuzz/long_run.sh mutants [FIRST] [LAST]
#                                     semantic mutant chunks FIRST..LAST
#                                     (default 0..9) of 2,000 each, every small
#                                     one through all the passes; a chunk's
#                                     figures go to fuzz/logs/chunkK.log, and
#                                     a chunk whose log says it passed is not
#                                     run again, so a rerun resumes
#   fuzz/long_run.sh check [FIRST] [LAST]
#                                     semantic mutant chunks FIRST..LAST
#                                     (default 0..11) of 1,000 each through
#                                     the release binary's `showc check
#                                     --report`, 2 at a time, each killed
#                                     after 20 s, niced; a chunk's lines (one
#                                     per mutant) and figures go to
#                                     fuzz/logs/checkK.log; a chunk whose log
#                                     has its figures is not run again
#
# Needs no nightly: RUSTC_BOOTSTRAP=1 lets stable take cargo-fuzz's -Z flags,
# and the sanitizer is off (-s none).
set -eu
what=${1:-}
mkdir -p fuzz/logs
case "$what" in
fuzz)
    runs=${2:-1000000}
    mkdir -p fuzz/corpus/parse_lower
    if [ -z "$(ls -A fuzz/corpus/parse_lower)" ]; then
        find shows stdlib -name '*.show' -size -8k | while read -r f; do
            cp "$f" "fuzz/corpus/parse_lower/$(echo "$f" | tr / _)"
        done
    fi
    RUSTC_BOOTSTRAP=1 cargo fuzz run --release -s none parse_lower fuzz/corpus/parse_lower \
        -- -runs="$runs" -max_len=4096 -timeout=20 -rss_limit_mb=4096 -print_final_stats=1 \
        2>&1 | tee fuzz/logs/fuzz.log
    ;;
mutants)
    first=${2:-0}
    last=${3:-9}
    k=$first
    while [ "$k" -le "$last" ]; do
        if grep -q 'test result: ok' "fuzz/logs/chunk$k.log" 2>/dev/null; then
            echo "chunk $k already done"
            k=$((k + 1))
            continue
        fi
        SHOWC_MUTANTS=2000 SHOWC_MUTANTS_FROM=$((k * 2000)) SHOWC_MUTANTS_EVERY=1 \
            cargo test --release --test robust semantic_mutants -- --nocapture \
            >"fuzz/logs/chunk$k.log" 2>&1 || echo "chunk $k failed: see fuzz/logs/chunk$k.log"
        grep 'semantic mutants' "fuzz/logs/chunk$k.log" || true
        k=$((k + 1))
    done
    ;;
check)
    first=${2:-0}
    last=${3:-11}
    k=$first
    while [ "$k" -le "$last" ]; do
        # A chunk that ran to its figures is done, even if it failed (a
        # timeout fails it): its log says which mutants did what.
        if grep -q '^check mutants' "fuzz/logs/check$k.log" 2>/dev/null; then
            echo "check chunk $k already done"
            k=$((k + 1))
            continue
        fi
        SHOWC_CHECK_MUTANTS=1000 SHOWC_CHECK_FROM=$((k * 1000)) SHOWC_CHECK_WORKERS=2 SHOWC_CHECK_TIMEOUT=20 \
            nice -n 19 cargo test --release --test robust semantic_mutants_through_check -- --nocapture \
            >"fuzz/logs/check$k.log" 2>&1 || echo "check chunk $k failed: see fuzz/logs/check$k.log"
        grep 'check mutants' "fuzz/logs/check$k.log" || true
        grep -E 'TIMED OUT|UNCHECKED|CRASH|outside the contract|WITHOUT' "fuzz/logs/check$k.log" || true
        k=$((k + 1))
    done
    ;;
*)
    echo "usage: fuzz/long_run.sh fuzz [RUNS] | mutants [FIRST] [LAST] | check [FIRST] [LAST]" >&2
    exit 2
    ;;
esac
