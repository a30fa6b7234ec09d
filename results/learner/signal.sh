#!/usr/bin/env bash
# The learning signal's own ceiling: the MPC reference restricted to the candidates the
# learner scores (a heading held `hold` steps, then straight at the target, over
# `horizon` steps, no terminal term), against the straight line on tuning seed 0
# (30 problems per domain). Run from the repository root; writes
# results/learner/signal/DOMAIN_hHORIZON_holdHOLD/ (compare-baseline's files).
set -euo pipefail
for domain in agile dynamic large; do
    for setting in "4 2" "10 5"; do
        set -- $setting
        robosoccer compare-baseline --domain "$domain" --policy mpc --seeds 0 --problems 30 \
            --planner-option horizon="$1" --planner-option hold="$2" \
            --planner-option terminal_weight=0 --planner-option gamma=0.95 \
            --out "results/learner/signal/${domain}_h$1_hold$2" --force --no-progress > /dev/null
    done
done
