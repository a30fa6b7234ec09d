#!/usr/bin/env bash
# Episodes that a refactoring must not change, written under OUT for a later `diff -r`:
# the straight-line baseline in the paper's domains (with its trajectories) and the
# embedded model on the test problems (seeds 10-12, 100 problems each) of every built-in
# domain. Only episodes.csv and trajectories.csv are compared; timing.csv holds wall times.
#
#   bash scripts/behaviour_snapshot.sh OUT      # then: diff -r OUT_before OUT_after
set -euo pipefail
out=${1:?usage: behaviour_snapshot.sh OUT}
export NUMBA_NUM_THREADS=${NUMBA_NUM_THREADS:-1}
mkdir -p "$out"
for domain in simple dynamic large; do
    robosoccer eval --policy baseline --domain "$domain" --trajectories --out "$out/tmp" --force --no-progress > /dev/null
    mkdir -p "$out/baseline/$domain"
    cp "$out/tmp/episodes.csv" "$out/tmp/trajectories.csv" "$out/baseline/$domain/"
done
for domain in simple dynamic large agile crowd agile_partial; do
    robosoccer eval --policy model --domain "$domain" --out "$out/tmp" --force --no-progress > /dev/null
    mkdir -p "$out/model/$domain"
    cp "$out/tmp/episodes.csv" "$out/model/$domain/"
done
rm -rf "$out/tmp"
(cd "$out" && find . -name '*.csv' | sort | xargs sha256sum) > "$out/SHA256SUMS"
