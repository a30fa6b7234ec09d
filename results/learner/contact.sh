#!/usr/bin/env bash
# What a contact should cost in the learner's branch returns, domain by domain: the MPC
# reference restricted to the learner's own candidates (a heading held 2 steps, then
# straight at the target, over 4 steps, the route left at the end as terminal term: the
# rows "4, 2, yes" of signal.sh), its rollouts pricing a step in contact at 1 point
# (the score metric's) or 3 (the shipped learner's `reward.collision_penalty`), against
# the straight line on tuning seed 0 (30 problems per domain).
# Run from the repository root; writes results/learner/contact/DOMAIN_cPRICE/
# (compare-baseline's files), then `python scripts/results_tables.py` renders contact.md.
set -euo pipefail
for domain in agile crowd dynamic large; do
    for price in 1 3; do
        robosoccer compare-baseline --domain "$domain" --policy mpc --seeds 0 --problems 30 \
            --planner-option horizon=4 --planner-option hold=2 --planner-option terminal_weight=1 \
            --planner-option gamma=0.95 --planner-option collision_weight="$price" \
            --out "results/learner/contact/${domain}_c${price}" --force --no-progress > /dev/null
    done
done
