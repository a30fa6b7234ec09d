# The 4-trial sweep of benchmarks/sweep_speedup.py (docs/performance.md, "Sweeps on Ray"):
# the default config (300 updates, about a minute of training per trial on one core of
# the development machine), two learning rates x two seeds, each final model evaluated
# on 100 problems of two domains.
config: default
seeds: [10, 11]
grid: {hyperparams.learning_rate: [3.0e-3, 1.0e-3]}
eval: {domains: [simple, dynamic], seeds: [10], problems: 100}
