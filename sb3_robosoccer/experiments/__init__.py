"""Experiments built from training and evaluation: the paper's protocol, sweeps, the
scaling grid, the headroom table, the adversarial rounds, the benchmark suite, and the
task runner they share."""
