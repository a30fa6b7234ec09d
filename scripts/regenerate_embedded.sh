#!/usr/bin/env bash
# Regenerate every committed result that depends on the embedded default model
# (sb3_robosoccer/data/default_model.zip), after scripts/make_default_model.py changed it.
# Run from the repository root with the package installed; about an hour and a half on two cores.
#
#   bash scripts/regenerate_embedded.sh [STEP ...]   # steps: compare quality scaling headroom pursuit rounds bench tables
#
# quality and scaling compare the embedded model with the one it replaced
# (tests/data/heading_dagger.zip), the MLP before that (tests/data/mlp_relative_simple.zip)
# and runs/q_crowd_mlp/model.zip (the crowd-trained 10-closest MLP, 100 s:
# robosoccer train --config studies/configs/bmr_crowd_mlp.yaml --out runs/q_crowd_mlp); the
# script skips the last one's column (and scaling its paired grid) if it is missing.
# The last step, tables, renders every Markdown table of results/ from its CSV files
# (scripts/results_tables.py); the README and the documentation pages include those tables,
# so nothing is edited by hand (tests/test_results_tables.py checks that they match).
set -euo pipefail
steps=("$@")
[ ${#steps[@]} -gt 0 ] || steps=(compare quality scaling headroom pursuit rounds bench tables)
known=" compare quality scaling headroom pursuit rounds bench tables "
for step in "${steps[@]}"; do
    if [[ "$known" != *" $step "* ]]; then
        echo "error: unknown step '$step' (compare quality scaling headroom pursuit rounds bench tables)" >&2
        exit 2
    fi
done
export NUMBA_NUM_THREADS=${NUMBA_NUM_THREADS:-1}
for step in "${steps[@]}"; do
    echo "== $step ($(date -u +%H:%M:%S))"
    case $step in
    compare)
        for domain in simple dynamic large; do
            robosoccer compare-baseline --domain "$domain" --out "results/compare/$domain" --force --no-progress
        done
        ;;
    quality)
        models=(--model default --model tests/data/heading_dagger.zip --model tests/data/mlp_relative_simple.zip)
        [ -f runs/q_crowd_mlp/model.zip ] && models+=(--model runs/q_crowd_mlp/model.zip)
        robosoccer quality "${models[@]}" --out results/quality/quality.csv
        python studies/partial_observation.py --out results/quality/partial_observation.csv
        ;;
    scaling)
        robosoccer scaling --policy model --policy orca --model sb3_robosoccer/data/default_model.zip \
            --model tests/data/heading_dagger.zip --model tests/data/mlp_relative_simple.zip \
            --out results/scaling --force --no-progress
        for other in heading_dagger mlp_relative_simple; do
            python scripts/scaling_paired.py results/scaling default_model "$other" \
                --out "results/scaling/paired_default_model_vs_$other.csv"
        done
        if [ -f runs/q_crowd_mlp/model.zip ]; then  # the crowd-trained 10-closest MLP, paired per cell
            tmp=$(mktemp -d)
            cp runs/q_crowd_mlp/model.zip "$tmp/q_crowd_mlp.zip"  # labelled by its file name
            robosoccer scaling --policy model --model sb3_robosoccer/data/default_model.zip \
                --model "$tmp/q_crowd_mlp.zip" --problems 100 --jobs 2 --out "$tmp/scaling" \
                --no-progress > /dev/null  # 100 problems a cell: 30 leave most cells tied
            python scripts/scaling_paired.py "$tmp/scaling" default_model q_crowd_mlp \
                --out results/scaling/paired_default_model_vs_q_crowd_mlp.csv
            rm -rf "$tmp"
        fi
        ;;
    headroom)
        robosoccer bench --sections headroom --out results/headroom
        ;;
    pursuit)
        bash results/team/train_pursuers.sh
        ;;
    rounds)  # planner 0 is the embedded model
        bash results/team/rounds.sh
        ;;
    bench)
        taskset -c 0 python benchmarks/bench_eval.py --out results/bench/eval.csv
        taskset -c 0 python benchmarks/bench_extractors.py --out results/bench/extractors.csv
        robosoccer bench --sections planners --out results/bench
        ;;
    tables)
        python scripts/results_tables.py
        ;;
    esac
done
