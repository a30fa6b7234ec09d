#!/usr/bin/env bash
# The learning signal's own ceiling: the MPC reference restricted to the candidates the
# learner scores (a heading held `hold` steps, then straight at the target, over
# `horizon` steps), against the straight line on tuning seed 0 (30 problems per
# domain), scored by targets and collisions alone (no terminal term) and with the route
# left at the end as the terminal term (`_route`: what the score reward's progress adds
# up to over the steps with `reward.progress: route`).
# Run from the repository root; writes results/learner/signal/DOMAIN_hHORIZON_holdHOLD[_route]/
# (compare-baseline's files).
set -euo pipefail
for domain in agile dynamic large; do
    for setting in "4 2" "10 5"; do
        set -- $setting
        for terminal in 0 1; do
            suffix=$([ "$terminal" = 1 ] && echo _route || true)
            robosoccer compare-baseline --domain "$domain" --policy mpc --seeds 0 --problems 30 \
                --planner-option horizon="$1" --planner-option hold="$2" \
                --planner-option terminal_weight="$terminal" --planner-option gamma=0.95 \
                --out "results/learner/signal/${domain}_h$1_hold$2${suffix}" --force --no-progress > /dev/null
        done
    done
done
