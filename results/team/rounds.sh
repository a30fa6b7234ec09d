#!/usr/bin/env bash
# Adversarial rounds (configs/train/rounds.yaml): pursuers and planner trained in turn,
# three rounds, each evaluated on the test problems; then rounds.csv and rounds.png into
# results/team/ and the table of docs/findings.md (run from the repository root; runs/
# is not committed).
set -euo pipefail
robosoccer train --config rounds --out results/team/runs/rounds --no-progress --force
cp results/team/runs/rounds/rounds.csv results/team/runs/rounds/rounds.png results/team/
python scripts/results_tables.py
