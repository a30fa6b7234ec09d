"""A sweep on a Ray cluster (a head and two worker nodes on this machine, as Ray's own tests
build one) that loses a worker node while both run a trial."""

from __future__ import annotations

import functools
import os
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from sb3_robosoccer.experiments import sweep
from sb3_robosoccer.experiments.sweep import load_sweep, run_sweep

TINY = {
    "algorithm": "batch_mean_reinforce",
    "domain": "simple",
    "n_envs": 2,
    "training_steps": 6,
    "seed": 3,
    "checkpoint_every": 2,
    "log_interval": 2,
    "hyperparams": {"n_steps": 2, "learning_rate": 1e-3, "action_clipping": "radial"},
    "policy_kwargs": {"net_arch": {"pi": [16], "vf": []}},
}
SWEEP = {
    "config": "tiny.yaml",
    "seeds": [1, 2],
    "eval": {"domains": ["simple"], "seeds": [10], "problems": 2},
    "retries": 2,
}
METRICS = ["simple_score", "simple_collisions", "simple_targets_reached", "simple_path_length"]


def logged_trial(folder: str, *args):
    """:func:`~sb3_robosoccer.experiments.sweep.run_trial`, each attempt logged with its
    node; the first attempts wait for ``go`` (so both nodes hold a trial when one is lost)."""
    import ray

    node = ray.get_runtime_context().get_node_id()
    with open(os.path.join(folder, "attempts.log"), "a") as log:
        log.write(f"{args[2]} {node}\n")
    deadline = time.monotonic() + 60
    while not os.path.exists(os.path.join(folder, "go")) and time.monotonic() < deadline:
        time.sleep(0.05)
    return sweep.run_trial(*args)


@pytest.fixture
def cluster(monkeypatch):
    """A head without CPUs and two worker nodes of one CPU each; the workers can import
    this module (:func:`logged_trial`)."""
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    here = str(Path(__file__).parent)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p))
    # A lost node is declared dead within about a second (Ray's default waits longer).
    system = {
        "health_check_initial_delay_ms": 0,
        "health_check_period_ms": 300,
        "health_check_failure_threshold": 3,
    }
    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 0, "include_dashboard": False, "_system_config": system},
    )
    workers = [cluster.add_node(num_cpus=1, wait=False) for _ in range(2)]
    cluster.wait_for_nodes()
    ray.init(address=cluster.address, log_to_driver=False, logging_level="ERROR")
    yield cluster, workers
    ray.shutdown()
    cluster.shutdown()


@pytest.mark.cluster
def test_a_lost_node_s_trial_is_retried_on_the_other_and_gives_the_serial_numbers(
    cluster, tmp_path, monkeypatch
):
    ray_cluster, workers = cluster
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump(SWEEP))
    spec = load_sweep(tmp_path / "sweep.yaml")
    log = tmp_path / "attempts.log"
    monkeypatch.setattr(sweep, "run_trial", functools.partial(logged_trial, str(tmp_path)))
    lost = workers[1].node_id
    removed = {}

    def remove_when_both_run() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            attempts = log.read_text().split("\n")[:-1] if log.exists() else []
            if len({a.split()[1] for a in attempts}) == 2:  # a trial on each worker node
                removed["at_s"] = time.perf_counter() - start
                ray_cluster.remove_node(workers[1], allow_graceful=False)
                break
            time.sleep(0.05)
        (tmp_path / "go").touch()

    start = time.perf_counter()
    watcher = threading.Thread(target=remove_when_both_run, daemon=True)
    watcher.start()
    result = run_sweep(spec, tmp_path / "ray", backend="ray", address=ray_cluster.address)
    ray_s = time.perf_counter() - start
    watcher.join(5)
    attempts = [line.split() for line in log.read_text().splitlines()]
    assert "at_s" in removed, attempts
    assert result.ran == 2 and (result.trials.status == "ok").all()
    on_lost = [name for name, node in attempts if node == lost]
    assert len(on_lost) == 1 and len(attempts) == 3  # the lost node's trial ran once more ...
    assert [node for name, node in attempts if name == on_lost[0]][-1] != lost  # ... on the other
    monkeypatch.undo()
    start = time.perf_counter()
    run_sweep(spec, tmp_path / "serial", backend="serial")
    serial_s = time.perf_counter() - start
    ray_numbers, serial_numbers = (
        pd.read_csv(tmp_path / d / "trials.csv").set_index("trial")[METRICS] for d in ("ray", "serial")
    )
    pd.testing.assert_frame_equal(ray_numbers, serial_numbers)
    print(  # the measurement of docs/performance.md (pytest -s shows it)
        f"\ncluster sweep: {ray_s:.1f} s, node lost at {removed['at_s']:.1f} s, {len(attempts)} attempts "
        f"for 2 trials ({len(attempts) - 2} retried); serial: {serial_s:.1f} s"
    )
