#!/usr/bin/env bash
# Learned pursuers against the learned planner (configs/train/pursuers.yaml), then the
# evaluation of results/team/pursuit/ (run from the repository root; runs/ is not committed).
set -euo pipefail
robosoccer train --config configs/train/pursuers.yaml --out results/team/runs/pursuers --no-progress --force
python scripts/team_results.py pursuit --pursuers results/team/runs/pursuers/model.zip --out results/team/pursuit
