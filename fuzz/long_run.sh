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
#   fuzz/long_run.sh check-figures
#                                     the check run's figures so far, summed
#                                     over every mutant line of the
#                                     fuzz/logs/check*.log (a chunk still
#                                     running included)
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
check-figures)
    cat fuzz/logs/check*.log | awk '
        /^mutant [0-9]+ of / {
            # A failed chunk repeats its bad lines in the failure message.
            if (seen[$2]++) next
            n++
            low = ($0 ~ /: lowered,/)
            if (!low) { if ($0 ~ /exit 2,/) nl2++; else nlother++; next }
            l++
            if ($0 ~ /exit 0, proven/) p++
            else if ($0 ~ /UNCHECKED/) u++
            else if ($0 ~ /, exit 1,/) e1++
            else if ($0 ~ /, exit 2,/) e2++
            else if ($0 ~ /TIMED OUT/) to++
            else if ($0 ~ /CRASH/) c++
            else o++
            if ($0 ~ /WITHOUT an error/) w++
            match($0, /stages run [0-9]+/); k = substr($0, RSTART + 11, RLENGTH - 11) + 0
            for (j = 1; j <= k; j++) reached[j]++
        }
        END {
            printf "mutants %d; not lowered %d (exit 2: %d, other: %d); lowered %d: proven %d, exit 1 %d, exit 2 %d, timed out %d; unchecked %d, crashes %d, other exits %d, exits without an error %d\n", n, n - l, nl2, nlother, l, p, e1, e2, to, u, c, o, w
            printf "lowered mutants by stages run (parse .. simulate):"
            for (j = 1; j <= 8; j++) printf " %d", reached[j]
            printf "\n"
        }'
    ;;
*)
    echo "usage: fuzz/long_run.sh fuzz [RUNS] | mutants [FIRST] [LAST] | check [FIRST] [LAST] | check-figures" >&2
    exit 2
    ;;
esac
