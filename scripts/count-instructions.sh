#!/usr/bin/env bash
# Instructions per update and per residual evaluation F of one of the benchmark's cases, and
# update / ((kmax + 2)·F), counted by callgrind (repeatable on a busy machine, unlike times).
# Usage: scripts/count-instructions.sh CASE [EVALS] [BINARY]   (PRECONDITION=1: dummies preconditioned;
#   DEFAULTS=1: the prediction and recovery at their defaults)
#   CASE: cartpole-ss, cartpole-ss-jit (the cart-pole compiled at run time), cartpole-ms, hexacopter-ms, hexacopter-ms-closed, pendubot-ms,
#   mobile-robot; EVALS: kmax + 2 of the case (default 12); BINARY: an instructions example
#   built elsewhere (to compare two builds), by default this tree's.
set -euo pipefail
case=$1
evals=${2:-12}
bin=${3:-}
if [ -z "$bin" ]; then
    cargo build --quiet --release --example instructions
    bin=target/release/examples/instructions
fi
count() {
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" "$case" ${PRECONDITION:+--precondition} ${DEFAULTS:+--defaults} "$@" 2>&1 |
        awk '/refs:/ { gsub(",", "", $NF); print $NF }'
}
n=1000
base=$(count)
update=$(count --updates $n)
residual=$(count --residuals $n)
awk -v b="$base" -v u="$update" -v r="$residual" -v n="$n" -v e="$evals" 'BEGIN {
    pu = (u - b) / n; pr = (r - b) / n
    printf "update %.0f instructions, F %.0f, update / (%d·F) = %.3f\n", pu, pr, e, pu / (e * pr)
}'
