#!/usr/bin/env bash
# Trains the four runs compared in results/team/README.md (run from the repository root;
# runs/ is not committed). Same config (configs/train/team.yaml), same samples per update
# (48 agent decisions x 200 steps) and the same 100 updates: team-trained (16 worlds, every
# agent learns) against single-agent-trained (48 worlds, agent 0 learns, teammates on the
# baseline), on the paper's team domain (dynamic) and a beyond-paper one (agile).
set -euo pipefail
for domain in dynamic agile; do
  robosoccer train --config configs/train/team.yaml --set domain=$domain \
    --out results/team/runs/${domain}_team --no-progress --force &
  robosoccer train --config configs/train/team.yaml --set domain=$domain --set team=false --set n_envs=48 \
    --out results/team/runs/${domain}_single --no-progress --force
  wait
done
