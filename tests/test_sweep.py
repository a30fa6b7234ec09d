"""Sweeps: validation, trials and their run folders, resume, failures, Ctrl-C, serial = Ray."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from sb3_robosoccer.cli.app import app
from sb3_robosoccer.common.config import ConfigError
from sb3_robosoccer.experiments.sweep import (
    SweepInterrupted,
    expand_trials,
    load_sweep,
    plot_sweep,
    run_sweep,
    summarize_sweep,
)
from sb3_robosoccer.experiments.tasks import run_tasks

TINY = {
    "algorithm": "batch_mean_reinforce",
    "domain": "simple",
    "n_envs": 2,
    "training_steps": 3,
    "seed": 3,
    "checkpoint_every": 2,
    "log_interval": 2,
    "hyperparams": {"n_steps": 2, "learning_rate": 1e-3, "action_clipping": "radial"},
    "policy_kwargs": {"net_arch": {"pi": [16], "vf": []}},
}
SWEEP = {
    "config": "tiny.yaml",
    "seeds": [1, 2],
    "grid": {"hyperparams.learning_rate": [1e-3, 1e-2]},
    "eval": {"domains": ["simple", "dynamic"], "seeds": [10], "problems": 3},
    "retries": 1,
}
METRICS = [
    "simple_score",
    "simple_collisions",
    "simple_path_length",
    "dynamic_score",
    "dynamic_targets_reached",
]


def write_sweep(folder: Path, **changes) -> Path:
    (folder / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    path = folder / "sweep.yaml"
    path.write_text(yaml.safe_dump({**SWEEP, **changes}))
    return path


def numbers(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "trials.csv").set_index("trial")[METRICS]


@pytest.fixture(scope="module")
def serial_sweep(tmp_path_factory):
    """The 2 x 2 sweep, run serially once (several tests read it; none writes into it)."""
    folder = tmp_path_factory.mktemp("serial")
    out = folder / "out"
    result = run_sweep(load_sweep(write_sweep(folder)), out, backend="serial")
    return folder, out, result


def test_trials_are_grid_times_seeds(tmp_path):
    spec = load_sweep(write_sweep(tmp_path, set={"training_steps": 2}))
    trials = expand_trials(spec)
    assert [t.name for t in trials] == [
        "learning_rate=0.001_seed1",
        "learning_rate=0.001_seed2",
        "learning_rate=0.01_seed1",
        "learning_rate=0.01_seed2",
    ]
    assert trials[2].overrides == ("training_steps=2", "hyperparams.learning_rate=0.01", "seed=1")
    config = trials[2].config
    assert (config["hyperparams"]["learning_rate"], config["seed"], config["training_steps"]) == (0.01, 1, 2)


def test_a_serial_sweep_writes_run_folders_tables_and_a_plot(serial_sweep):
    folder, out, result = serial_sweep
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 4 and (trials.status == "ok").all() and result.ran == 4
    assert list(trials.columns[:4]) == ["trial", "grid.hyperparams.learning_rate", "seed", "overrides"]
    assert trials.overrides[0] == "--set hyperparams.learning_rate=0.001"
    for run_dir in trials.run_dir:  # each a run folder as robosoccer train writes it
        for name in ("config.yaml", "model.zip", "progress.csv", "checkpoints/step_000003.zip"):
            assert (out / run_dir / name).is_file()
    assert (trials.train_s > 0).all() and trials.simple_score.notna().all()
    episodes = pd.read_csv(out / "trials" / trials.trial[0] / "episodes.csv")
    assert len(episodes) == 2 * 3 and set(episodes.domain) == {"simple", "dynamic"}
    assert trials.simple_score[0] == pytest.approx(episodes[episodes.domain == "simple"].score.mean())
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 2 * 2 * 5 and (summary.n == 2).all()
    row = summary[(summary["grid.hyperparams.learning_rate"] == 0.01) & (summary.domain == "dynamic")]
    scores = trials[trials["grid.hyperparams.learning_rate"] == 0.01].dynamic_score
    assert row[row.metric == "score"]["mean"].item() == pytest.approx(scores.mean(), abs=1e-6)
    assert (out / "sweep.png").stat().st_size > 0


def test_a_rerun_resumes_and_never_reruns_a_finished_trial(serial_sweep, tmp_path):
    folder, out, _ = serial_sweep
    copy = tmp_path / "out"
    import shutil

    shutil.copytree(out, copy)
    before = numbers(copy)
    mtime = (copy / "runs" / "learning_rate=0.001_seed1" / "model.zip").stat().st_mtime_ns
    # One trial cut off in training: its model and record gone, its checkpoints there.
    cut = copy / "runs" / "learning_rate=0.01_seed2"
    for name in ("model.zip", "checkpoints/step_000003.zip", "checkpoints/step_000003.state.pkl"):
        (cut / name).unlink()  # it resumes from step 2 and trains step 3 again
    (copy / "trials" / "learning_rate=0.01_seed2" / "result.json").unlink()
    messages = []
    result = run_sweep(load_sweep(folder / "sweep.yaml"), copy, backend="serial", progress=messages.append)
    assert result.ran == 1 and messages[0].startswith("3 of 4 trials finished already")
    assert (copy / "runs" / "learning_rate=0.001_seed1" / "model.zip").stat().st_mtime_ns == mtime
    pd.testing.assert_frame_equal(numbers(copy), before)  # resumed from a checkpoint: same numbers


def test_a_failing_trial_is_retried_then_recorded_and_the_others_stay(tmp_path):
    spec = load_sweep(write_sweep(tmp_path, seeds=[1], grid={"hyperparams.n_action_samples": [1, 4]}))
    result = run_sweep(spec, tmp_path / "out", backend="serial")
    trials = pd.read_csv(tmp_path / "out" / "trials.csv")
    assert list(trials.status) == ["failed", "ok"] and result.failed == 1
    assert trials.error[0] == (
        "ConfigError: cannot build the batch_mean_reinforce model: "
        "n_action_samples (K) must be at least 2, got 1"
    )
    assert trials.simple_score.isna().tolist() == [True, False]
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert summary.groupby("grid.hyperparams.n_action_samples").n.max().tolist() == [0, 1]


def test_ctrl_c_keeps_what_finished_and_a_rerun_continues(tmp_path):
    spec = load_sweep(write_sweep(tmp_path))

    def interrupt(message: str) -> None:
        if "(1/4 done)" in message:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted, match="1 of 4 trials finished"):
        run_sweep(spec, tmp_path / "out", backend="serial", progress=interrupt)
    trials = pd.read_csv(tmp_path / "out" / "trials.csv")
    assert list(trials.status) == ["ok", "pending", "pending", "pending"]
    assert run_sweep(spec, tmp_path / "out", backend="serial").ran == 3


def test_a_grid_key_named_like_a_column_keeps_its_own_column(tmp_path, monkeypatch):
    """``grid: {domain: [simple, dynamic]}``: the grid's domain is grid.domain in every
    table, the plot and the printed table; ``domain`` stays the evaluation's."""
    monkeypatch.chdir(tmp_path)
    write_sweep(
        tmp_path, seeds=[1], grid={"domain": ["simple", "dynamic"]}, eval={"seeds": [10], "problems": 2}
    )
    drawn = {}
    from matplotlib.figure import Figure

    savefig = Figure.savefig

    def keep(fig, *args, **kwargs):
        drawn["ticks"] = [t.get_text() for t in fig.axes[0].get_xticklabels()]
        drawn["title"] = fig.axes[0].get_title()
        return savefig(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    result = CliRunner().invoke(
        app, ["sweep", "sweep.yaml", "--out", "out", "--backend", "serial", "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    trials = pd.read_csv(tmp_path / "out" / "trials.csv")
    assert list(trials["grid.domain"]) == ["simple", "dynamic"] and list(trials.seed) == [1, 1]
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert list(summary["grid.domain"].unique()) == ["simple", "dynamic"] and set(summary.domain) == {
        "simple"
    }
    scores = summary[summary.metric == "score"].set_index("grid.domain")["mean"]
    assert scores.to_dict() == pytest.approx(trials.set_index("grid.domain").simple_score.to_dict())
    rows = [re.split("[│┃]", line) for line in result.stdout.splitlines() if re.search("[│┃]", line)]
    cells = [[cell.strip() for cell in row[1:3]] for row in rows]
    assert cells == [["grid.domain", "domain"], ["simple", "simple"], ["dynamic", "simple"]]
    assert drawn == {"ticks": ["simple", "dynamic"], "title": "eval: simple"}
    # The same folder with a smaller grid: one line, nothing changed; --force replaces.
    write_sweep(tmp_path, seeds=[1], grid={"domain": ["dynamic"]}, eval={"seeds": [10], "problems": 2})
    before = (tmp_path / "out" / "trials.csv").read_bytes()
    command = ["sweep", "sweep.yaml", "--out", "out", "--backend", "serial"]
    again = CliRunner().invoke(app, command)
    assert again.exit_code == 1 and len(again.stderr.splitlines()) == 1
    assert again.stderr.startswith(f"error: {tmp_path / 'out'}: holds a sweep with another grid: ")
    assert (tmp_path / "out" / "trials.csv").read_bytes() == before
    forced = CliRunner().invoke(app, [*command, "--force"])
    assert forced.exit_code == 0, forced.output
    assert list(pd.read_csv(tmp_path / "out" / "trials.csv")["grid.domain"]) == ["dynamic"]


def test_a_rerun_that_would_leave_out_trials_is_refused_and_force_replaces(serial_sweep, tmp_path):
    import shutil

    folder, out, _ = serial_sweep
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    files = {name: (copy / name).read_bytes() for name in ("trials.csv", "sweep.yaml", "summary.csv")}
    for changes, message in [
        ({"grid": {"hyperparams.learning_rate": [1e-3]}}, "grid.hyperparams.learning_rate leaves out 0.01"),
        ({"seeds": [1]}, "seeds leaves out 2"),
        ({"grid": {"n_envs": [2]}}, "grid keys n_envs; the folder's are hyperparams.learning_rate"),
        ({"grid": {}}, "grid keys none"),
    ]:
        spec = load_sweep(write_sweep(tmp_path, **changes))
        with pytest.raises(ConfigError) as info:
            run_sweep(spec, copy, backend="serial")
        assert str(info.value).startswith(f"{copy}: holds a sweep with another grid: this sweep's {message}")
        assert str(info.value).endswith(
            "pass --force to replace it, or choose another --out (nothing was changed)"
        )
        assert {name: (copy / name).read_bytes() for name in files} == files
    # More seeds: only the new trials run; sweep.yaml says so; the finished trials stay.
    said, counted = [], []
    spec = load_sweep(write_sweep(tmp_path, seeds=[1, 2, 3]))
    grown = run_sweep(spec, copy, backend="serial", progress=said.append, counts=lambda *c: counted.append(c))
    assert grown.ran == 2 and len(grown.trials) == 6 and (grown.trials.status == "ok").all()
    assert (
        said[0]
        == f"{copy / 'sweep.yaml'}: updated to this sweep (from 4 to 6 trials); the finished trials stay"
    )
    assert counted[:3] == [("expanding", 3, 6), ("expanding", 6, 6), ("trials", 4, 6)]
    assert counted[-1] == ("trials", 6, 6)
    pd.testing.assert_frame_equal(numbers(copy).loc[numbers(out).index], numbers(out))
    assert load_sweep(write_sweep(tmp_path)).seeds == [1, 2]
    assert yaml.safe_load((copy / "sweep.yaml").read_text())["sweep"]["seeds"] == [1, 2, 3]
    # --force: the folder's sweep is replaced by this one, whole.
    said.clear()
    spec = load_sweep(write_sweep(tmp_path, seeds=[1], grid={"hyperparams.learning_rate": [1e-2]}))
    replaced = run_sweep(spec, copy, backend="serial", force=True, progress=said.append)
    assert replaced.ran == 1 and list(replaced.trials.trial) == ["learning_rate=0.01_seed1"]
    assert sorted(p.name for p in (copy / "runs").iterdir()) == ["learning_rate=0.01_seed1"]
    assert said[0].startswith(f"--force: removed the earlier results (robosoccer sweep) from {copy}: ")


def test_a_folder_of_another_sweep_is_refused(serial_sweep, tmp_path):
    folder, out, _ = serial_sweep
    other = load_sweep(write_sweep(tmp_path, eval={"domains": ["simple"], "seeds": [10], "problems": 4}))
    before = (out / "trials.csv").read_bytes()
    with pytest.raises(ConfigError, match="holds a sweep with another evaluation; pass --force to replace"):
        run_sweep(other, out, backend="serial")
    assert (out / "trials.csv").read_bytes() == before
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="holds no sweep.yaml"):
        run_sweep(other, tmp_path / "junk", backend="serial")


BAD = [
    ("seeds: [1\n", "invalid YAML"),
    ("sedes: [1]\n", "sedes: unknown key"),
    ("config: tiny.yaml\nseeds: []\n", "seeds: must list at least one seed"),
    ("config: tiny.yaml\ngrid: {hyperparams.lerning_rate: [1]}\n", "grid.hyperparams.lerning_rate: 1: "),
    ("config: tiny.yaml\ngrid: {seed: [1, 2]}\n", "grid.seed: list training seeds under seeds:"),
    ("config: tiny.yaml\ngrid: {hyperparams.learning_rate: 0.1}\n", "must be a non-empty list"),
    ("config: nope.yaml\n", "config: nope.yaml: no such file"),
    ("config: tiny.yaml\neval: {domains: [moon]}\n", "eval.domains: "),
    ("config: tiny.yaml\neval: {problems: 0}\n", "eval.problems: must be >= 1"),
    ("config: tiny.yaml\nretries: -1\n", "retries: must be >= 0"),
    ("config: tiny.yaml\nset: {n_env: 2}\n", "set.n_env: "),
    ("config: tiny.yaml\nset: {n_envs: 2}\ngrid: {n_envs: [1, 2]}\n", "grid.n_envs: is also under set:"),
    # refused before the first trial trains: seeds out of range, an evaluation too large
    ("config: tiny.yaml\nseeds: [99999999999999]\n", "seeds: 99999999999999 is out of range"),
    ("config: tiny.yaml\neval: {seeds: [100000000000000000000000]}\n", "eval.seeds: 1000000000"),
    ("config: tiny.yaml\neval: {problems: 1000000000000}\n", "eval.problems: 1,000,000,000,000 problems"),
    # more trials than a sweep may have, refused before any value is tried
    (
        f"config: tiny.yaml\nseeds: [1, 2]\n"
        f"grid: {{n_envs: {list(range(1, 101))}, log_interval: {list(range(1, 52))}}}\n",
        "grid: 10,200 trials (100 n_envs x 51 log_interval x 2 seeds), more than the 10,000",
    ),
    (f"config: tiny.yaml\nseeds: {list(range(10001))}\n", "seeds: 10,001 trials (10001 seeds), more than"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_sweep_files_are_one_line_errors(tmp_path, text, message):
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    (tmp_path / "s.yaml").write_text(text)
    with pytest.raises(ConfigError) as info:
        load_sweep(tmp_path / "s.yaml")
    assert str(info.value).startswith(str(tmp_path / "s.yaml")) and message in str(info.value)
    assert "\n" not in str(info.value)


def test_cli_sweep_serial_and_its_errors(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_sweep(tmp_path, seeds=[1], grid={"hyperparams.learning_rate": [1e-3]})
    monkeypatch.setattr("sb3_robosoccer.experiments.tasks.ray_available", lambda: False)
    result = CliRunner().invoke(app, ["sweep", "sweep.yaml", "--out", "out"])
    assert result.exit_code == 0, result.output
    assert 'Ray is not installed (pip install "sb3-robosoccer[distributed]"): running 1 trial serially' in (
        result.stderr
    )
    assert "wrote" in result.stdout and (tmp_path / "out" / "sweep.png").is_file()
    (tmp_path / "broken.yaml").write_text("grid: [\n")
    for args, message in [
        (["sweep", "broken.yaml", "--out", "o2"], "error: broken.yaml: invalid YAML"),
        (["sweep", "sweep.yaml", "--out", "o3", "--backend", "serial", "--address", "x:1"], "--address goes"),
        (["sweep", "missing.yaml", "--out", "o4"], "error: missing.yaml: no such file"),
    ]:
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 1 and message in result.stderr and "Traceback" not in result.output
        assert len(result.stderr.strip().splitlines()) == 1


def test_the_2d_plot(tmp_path):
    trials = pd.DataFrame(
        {
            "grid.a": ["1", "1", "2", "2"],
            "grid.b": ["x", "y", "x", "y"],
            "status": ["ok", "ok", "ok", "failed"],
            **{f"simple_{m}": [1.0, 2.0, 3.0, float("nan")] for m in ("score", "collisions")},
        }
    )
    for m in ("targets_reached", "success", "path_length"):
        trials[f"simple_{m}"] = 0.0
    summary = summarize_sweep(trials, ["a", "b"], ["simple"])
    assert summary[summary.metric == "score"].n.tolist() == [1, 1, 1, 0]
    assert plot_sweep(summary, ["a", "b"], tmp_path / "p.png").stat().st_size > 0
    with pytest.raises(ValueError, match="1-D or 2-D"):
        plot_sweep(summary, [], tmp_path / "q.png")


# -- on a real local Ray with 2 CPUs ----------------------------------------------------------
def crash_once(marker: str, x: int) -> int:
    """Kills its Ray worker the first time (a marker file remembers), then succeeds."""
    if not os.path.exists(marker):
        Path(marker).touch()
        os._exit(3)
    return x


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    here = str(Path(__file__).parent)  # workers import this module (crash_once) by name
    path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH", "")) if p)
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        logging_level="ERROR",
        runtime_env={"env_vars": {"PYTHONPATH": path}},
    )
    yield ray
    ray.shutdown()


def test_ray_gives_the_serial_numbers(serial_sweep, local_ray, tmp_path):
    folder, out, _ = serial_sweep
    result = run_sweep(load_sweep(folder / "sweep.yaml"), tmp_path / "ray", backend="ray", max_concurrent=2)
    assert result.ran == 4 and (result.trials.status == "ok").all()
    pd.testing.assert_frame_equal(numbers(tmp_path / "ray"), numbers(out))
    assert run_sweep(load_sweep(folder / "sweep.yaml"), tmp_path / "ray", backend="ray").ran == 0


def test_ray_retries_a_dead_worker_and_records_one_that_keeps_failing(local_ray, tmp_path):
    results = run_tasks(crash_once, [(str(tmp_path / "m"), 7), ("/", 8)], "ray", retries=1)
    assert results[0].value == 7 and results[1].value == 8
    from sb3_robosoccer.experiments.sweep import run_trial

    bad = run_tasks(run_trial, [({"n_envs": 0}, str(tmp_path / "r"), "x", [], [10], 1)], "ray", retries=1)
    assert bad[0].error.startswith("ConfigError: ") and "n_envs: must be >= 1" in bad[0].error


def test_an_unreachable_address_is_one_line(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    monkeypatch.chdir(tmp_path)
    write_sweep(tmp_path, seeds=[1], grid={})
    result = CliRunner().invoke(app, ["sweep", "sweep.yaml", "--out", "out", "--address", "127.0.0.1:9"])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.stderr.startswith("error: cannot reach a Ray cluster at 127.0.0.1:9")
    assert not (tmp_path / "out").exists()


@contextlib.contextmanager
def loopback_server(answer: bytes | None):
    """A TCP server on 127.0.0.1 that accepts and then says nothing (``None``) or ``answer``."""
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    accepted = []

    def serve() -> None:
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            accepted.append(conn)
            if answer is not None:
                conn.recv(1024)
                conn.sendall(answer)
                conn.close()

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"127.0.0.1:{server.getsockname()[1]}"
    finally:
        server.close()
        for conn in accepted:
            conn.close()


@pytest.mark.parametrize(
    "answer, message",
    [
        (None, "error: cannot reach a Ray cluster at {}: no answer within 1 s (is it the port of"),
        (b"HTTP/1.0 400 Bad request\r\n\r\n", "error: {} answers, but not as a Ray cluster does (is it"),
        (b"\x00", "error: {} answers, but not as a Ray cluster does"),
    ],
)
def test_an_address_that_does_not_answer_as_ray_is_one_line(tmp_path, monkeypatch, answer, message):
    pytest.importorskip("ray")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("sb3_robosoccer.experiments.tasks.ADDRESS_TIMEOUT_S", 1.0)
    write_sweep(tmp_path, seeds=[1], grid={})
    with loopback_server(answer) as address:
        start = time.perf_counter()
        result = CliRunner().invoke(app, ["sweep", "sweep.yaml", "--out", "out", "--address", address])
        assert time.perf_counter() - start < 5
    assert result.exit_code == 1 and "Traceback" not in result.output, result.output
    assert result.stderr.startswith(message.format(address)) and len(result.stderr.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_cpus_no_node_has_are_refused_before_anything_is_written(local_ray, tmp_path):
    spec = load_sweep(write_sweep(tmp_path, seeds=[1], grid={}, cpus_per_trial=1000))
    with pytest.raises(ConfigError) as info:
        run_sweep(spec, tmp_path / "out", backend="ray", source="s.yaml")
    assert str(info.value) == (
        "s.yaml: cpus_per_trial: 1000 CPUs per trial, but no node of the local Ray has that many "
        "(the largest has 2, 2 in all)"
    )
    assert not (tmp_path / "out").exists()


def session_processes(sid: int) -> list[str]:
    """The processes of session ``sid``: ``PID COMMAND`` lines of ``ps``."""
    lines = subprocess.run(["ps", "-eo", "pid,sid,args"], capture_output=True, text=True).stdout.splitlines()
    return [line for line in lines[1:] if line.split()[1] == str(sid)]


def test_ctrl_c_of_a_ray_sweep_exits_130_leaves_no_process_and_resumes(tmp_path):
    """A terminal's Ctrl-C (SIGINT to the process group) while a trial trains on a local Ray."""
    pytest.importorskip("ray")
    (tmp_path / "tiny.yaml").write_text(
        yaml.safe_dump({**TINY, "training_steps": 100, "checkpoint_every": 5})
    )
    path = tmp_path / "sweep.yaml"
    path.write_text(
        yaml.safe_dump({**SWEEP, "seeds": [1], "grid": {"hyperparams.learning_rate": [1e-3, 1e-2]}})
    )
    command = [
        sys.executable,
        "-m",
        "sb3_robosoccer.cli",
        "sweep",
        str(path),
        "--out",
        str(tmp_path / "out"),
    ]
    env = {**os.environ, "RAY_DISABLE_IMPORT_WARNING": "1"}
    process = subprocess.Popen(
        [*command, "--backend", "ray", "--max-concurrent", "1", "--no-progress"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    try:
        deadline = time.monotonic() + 240
        while not list((tmp_path / "out" / "runs").glob("*/checkpoints/*.zip")):  # a trial trains
            assert process.poll() is None and time.monotonic() < deadline, process.stderr.read().decode()
            time.sleep(0.1)
        os.killpg(process.pid, signal.SIGINT)
        stderr = process.communicate(timeout=120)[1].decode()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, stderr
    assert "rerun the same command to continue" in stderr.splitlines()[-1]
    assert "Traceback" not in stderr and "bug in Ray" not in stderr
    deadline = time.monotonic() + 15
    while session_processes(process.pid) and time.monotonic() < deadline:  # Ray's processes end
        time.sleep(0.2)
    assert session_processes(process.pid) == []
    assert set(pd.read_csv(tmp_path / "out" / "trials.csv").status) <= {"ok", "pending"}
    result = run_sweep(load_sweep(path), tmp_path / "out", backend="serial")  # and it resumes
    assert (result.trials.status == "ok").all() and result.ran >= 1


def test_reproduce_trains_its_seeds_through_the_same_path_on_ray(local_ray, tmp_path):
    from sb3_robosoccer.experiments.protocol import reproduce

    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    kwargs = dict(
        config=tmp_path / "tiny.yaml", training_seeds=(1, 2), seeds=(10,), problems=2, domains=("simple",)
    )
    reproduce(tmp_path / "serial", **kwargs)
    files = reproduce(tmp_path / "ray", backend="ray", **kwargs)
    assert files["figure1"].is_file() and (tmp_path / "ray" / "runs" / "seed2" / "model.zip").is_file()
    columns = ["domain", "seed", "problem", "policy", "collisions", "targets_reached", "path_length"]
    serial, ray = (pd.read_csv(tmp_path / d / "episodes.csv")[columns] for d in ("serial", "ray"))
    pd.testing.assert_frame_equal(serial, ray)
    result = CliRunner().invoke(app, ["reproduce", "--out", str(tmp_path / "x"), "--address", "h:1"])
    assert result.exit_code == 1 and "--address goes with --backend ray" in result.stderr
