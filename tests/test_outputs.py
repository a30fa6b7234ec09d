"""Output folders as units under a lock (sb3_robosoccer.common.outputs), driven by real
processes: concurrent commands, Ctrl-C, SIGKILL, and --force over another command."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from sb3_robosoccer.cli import app
from sb3_robosoccer.common.outputs import LOCK_FILE, MANIFEST, STAGING, OutputFolder, ResultsExistError

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
SMALL = ["--domain", "simple", "--policy", "baseline", "--seeds", "10", "--problems", "2", "--no-progress"]
# Long enough to be caught in the act on a loaded machine: it is interrupted, never waited for.
LONG = ["--domain", "large", "--policy", "baseline", "--seeds", "10,11,12", "--problems", "3000"]


def _env() -> dict[str, str]:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    env.pop("ROBOSOCCER_DEBUG", None)
    return env


def cli(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "sb3_robosoccer.cli", *args]
    return subprocess.run(command, capture_output=True, text=True, env=_env(), timeout=timeout, check=False)


def start(*args: str) -> subprocess.Popen:
    """A command in its own process group, so that a Ctrl-C can go to it as from a terminal."""
    command = [sys.executable, "-m", "sb3_robosoccer.cli", *args]
    return subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        start_new_session=True,
    )


def wait_for(condition, proc: subprocess.Popen, timeout: float = 180) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if proc.poll() is not None:
            raise AssertionError(f"ended early ({proc.returncode}): {proc.communicate()}")
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError("timed out")
        time.sleep(0.05)


def holds(folder: Path, proc: subprocess.Popen) -> bool:
    try:
        return json.loads((folder / STAGING / "holder.json").read_text())["pid"] == proc.pid
    except (OSError, ValueError):
        return False


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` (the lock and a running command's staging aside)."""
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != LOCK_FILE and STAGING not in p.parts
    }


def here(*args: str):
    """A command run in this process (the set-up and checks around the real processes)."""
    result = runner.invoke(app, list(args))
    result.returncode = result.exit_code
    return result


def one_line_error(result) -> str:
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


def test_a_second_command_is_refused_and_ctrl_c_leaves_the_folder_as_it_was(tmp_path):
    out = tmp_path / "out"
    assert here("eval", *SMALL, "--out", str(out)).returncode == 0
    before = snapshot(out)
    assert set(before) == {"episodes.csv", "summary.csv", "timing.csv", MANIFEST}
    busy = start("eval", *LONG, "--trajectories", "--no-progress", "--force", "--out", str(out))
    try:
        wait_for(lambda: holds(out, busy), busy)
        second = cli("eval", *SMALL, "--force", "--out", str(out))
        assert second.returncode == 1
        assert f"{out}: in use by PID {busy.pid} (robosoccer eval)" in one_line_error(second)
        assert snapshot(out) == before
    finally:
        os.killpg(busy.pid, signal.SIGINT)
        _, err = busy.communicate(timeout=120)
    assert busy.returncode == 130, err
    assert "interrupted" in err
    # Nothing of the interrupted run: no trajectories.csv beside the old episodes, no staging.
    assert snapshot(out) == before
    assert sorted(p.name for p in out.iterdir()) == sorted([*before, LOCK_FILE])


def test_force_over_another_command_replaces_its_whole_set_and_keeps_other_files(tmp_path):
    out = tmp_path / "out"
    compared = here("compare-baseline", *SMALL[:2], "--policy", "untrained", *SMALL[4:], "--out", str(out))
    assert compared.returncode == 0, compared.output
    (out / "notes.txt").write_text("mine")
    (out / "sub").mkdir()
    refused = here("eval", *SMALL, "--out", str(out))
    assert refused.returncode == 1
    assert "already holds results of robosoccer compare-baseline" in one_line_error(refused)
    forced = cli("eval", *SMALL, "--trajectories", "--force", "--out", str(out))
    assert forced.returncode == 0, forced.stderr
    assert "removed the earlier results (robosoccer compare-baseline)" in forced.stderr
    assert "paired.csv" in forced.stderr
    names = {"episodes.csv", "summary.csv", "timing.csv", "trajectories.csv"}
    assert {p.name for p in out.iterdir()} == names | {MANIFEST, LOCK_FILE, "notes.txt", "sub"}
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["command"] == "eval" and manifest["complete"] is True
    assert set(manifest["files"]) == names and manifest["args"]["trajectories"] is True
    # and without --trajectories: the old trajectories.csv goes with the rest of the set
    again = here("eval", *SMALL, "--force", "--out", str(out))
    assert again.returncode == 0 and "trajectories.csv" in again.stderr
    assert not (out / "trajectories.csv").exists() and (out / "notes.txt").read_text() == "mine"
    assert len(pd.read_csv(out / "episodes.csv")) == 2


def test_train_killed_then_resumed_logs_every_update_once(tmp_path):
    run = tmp_path / "run"
    args = ["--config", "paper", "--steps", "120", "--set", "checkpoint_every=60", "--set", "log_interval=10"]
    proc = start("train", *args, "--no-progress", "--out", str(run))

    def logged_past_the_checkpoint() -> bool:  # update 70 logged; the next checkpoint is at 120
        try:
            return bool((pd.read_csv(run / "progress.csv")["time/total_timesteps"] >= 70).any())
        except (OSError, ValueError, KeyError):  # not there yet, or caught mid-write
            return False

    try:
        wait_for(logged_past_the_checkpoint, proc)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL and not (run / "model.zip").exists()
    assert json.loads((run / MANIFEST).read_text())["complete"] is False
    resumed = here("train", "--resume", str(run), "--no-progress")
    assert resumed.returncode == 0, resumed.output
    progress = pd.read_csv(run / "progress.csv")
    # As an uninterrupted run logs them: every 10th update once (one env step each), then
    # the last update's own training values.
    expected = [*range(10, 121, 10), 120]
    assert progress["time/total_timesteps"].tolist() == expected
    assert progress["time/iterations"].tolist() == expected
    manifest = json.loads((run / MANIFEST).read_text())
    assert manifest["command"] == "train" and manifest["complete"] is True
    assert {"config.yaml", "model.zip", "checkpoints", "progress.csv"} <= set(manifest["files"])


TINY = """
algorithm: batch_mean_reinforce
domain: simple
n_envs: 2
training_steps: 2
checkpoint_every: 2
hyperparams: {n_steps: 2, learning_rate: 0.001}
"""


def test_reproduce_over_an_eval_folder_needs_force_and_then_replaces_it(tmp_path):
    out = tmp_path / "out"
    assert here("eval", *SMALL, "--trajectories", "--out", str(out)).returncode == 0
    (tmp_path / "tiny.yaml").write_text(TINY)
    args = ["--config", str(tmp_path / "tiny.yaml"), "--training-seeds", "1", "--seeds", "10"]
    args += ["--problems", "1", "--out", str(out)]
    refused = here("reproduce", *args)
    assert refused.returncode == 1 and "results of robosoccer eval" in one_line_error(refused)
    forced = here("reproduce", *args, "--force")
    assert forced.returncode == 0, forced.output
    assert "removed the earlier results (robosoccer eval)" in forced.stderr
    assert "trajectories.csv" in forced.stderr and not (out / "trajectories.csv").exists()
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["command"] == "reproduce" and manifest["complete"] is True
    assert {"runs", "curves.csv", "episodes.csv", "figure1_trajectory.png"} <= set(manifest["files"])
    assert json.loads((out / "runs" / "seed1" / MANIFEST).read_text())["command"] == "train"


SWEEP = """
config: paper
set: {training_steps: 5000, checkpoint_every: 1000}
grid: {hyperparams.learning_rate: [0.008, 0.001]}
eval: {domains: [simple], seeds: [10], problems: 2}
"""


def test_a_second_sweep_into_the_same_folder_is_refused(tmp_path):
    spec = tmp_path / "sweep.yaml"
    spec.write_text(SWEEP)
    out = tmp_path / "out"
    first = start("sweep", str(spec), "--out", str(out), "--backend", "serial")
    try:
        wait_for(lambda: holds(out, first) and (out / "sweep.yaml").exists(), first)
        second = here("sweep", str(spec), "--out", str(out), "--backend", "serial")
        assert second.returncode == 1
        assert f"in use by PID {first.pid} (robosoccer sweep)" in one_line_error(second)
    finally:
        os.killpg(first.pid, signal.SIGINT)
        _, err = first.communicate(timeout=120)
    assert first.returncode == 130, err
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["command"] == "sweep" and manifest["complete"] is False
    assert not (out / STAGING).exists()


# A writer killed between the two files of its commit (after its plan was written).
KILLED_IN_COMMIT = """
import os, signal
from sb3_robosoccer.common import outputs

folder = outputs.OutputFolder({out!r}, "eval", force=True)
folder.__enter__()
folder.stage("a.csv").write_text("new a")
folder.stage("b.csv").write_text("new b")
real = os.replace
def replace_then_die(source, target):
    real(source, target)
    if str(target).endswith("a.csv"):  # the plan is written, the first file moved
        os.kill(os.getpid(), signal.SIGKILL)
os.replace = replace_then_die
folder.commit()
"""


def test_sigkill_in_a_commit_is_rolled_forward_by_the_next_command(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out, "eval", files=["a.csv", "b.csv", "old.csv"]) as folder:
        for name in ("a.csv", "b.csv", "old.csv"):
            folder.stage(name).write_text(f"old {name}")
        folder.commit()
    script = textwrap.dedent(KILLED_IN_COMMIT).format(out=str(out))
    done = subprocess.run([sys.executable, "-c", script], env=_env(), capture_output=True, timeout=120)
    assert done.returncode == -signal.SIGKILL, done.stderr
    assert (out / "a.csv").read_text() == "new a" and (out / "b.csv").read_text() == "old b.csv"
    with pytest.raises(ResultsExistError, match="already holds results"):
        with OutputFolder(out, "eval", files=["a.csv"]):
            pass  # rolls the commit forward before it looks
    assert (out / "b.csv").read_text() == "new b" and not (out / "old.csv").exists()
    assert json.loads((out / MANIFEST).read_text())["files"] == ["a.csv", "b.csv"]
    assert not (out / STAGING).exists()


def test_an_unfinished_staging_is_dropped_and_an_error_leaves_the_folder_as_it_was(tmp_path):
    out = tmp_path / "out"
    (out / STAGING / "files").mkdir(parents=True)
    (out / STAGING / "files" / "a.csv").write_text("half")  # no plan: an interrupted run
    with pytest.raises(RuntimeError):
        with OutputFolder(out, "eval", files=["a.csv"]) as folder:
            assert not (out / STAGING / "files" / "a.csv").exists()
            folder.stage("a.csv").write_text("a")
            raise RuntimeError
    assert sorted(p.name for p in out.iterdir()) == []  # not even the lock file


def test_a_failed_command_in_a_new_folder_leaves_no_folder(tmp_path):
    out = tmp_path / "new" / "out"
    missing = str(tmp_path / "missing.zip")
    result = here("eval", *SMALL, "--model", missing, "--policy", "model", "--out", str(out))
    assert result.exit_code == 1 and "no such model file" in one_line_error(result)
    assert not out.exists()


def test_render_locks_its_folder_but_leaves_no_manifest_or_lock(tmp_path):
    out = tmp_path / "episode.png"
    (tmp_path / "notes.txt").write_text("mine")
    result = here("render", *SMALL[:4], "--problem-seed", "10", "--out", str(out))
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episode.png", "notes.txt"]


def test_accumulate_keeps_the_earlier_files_of_the_same_command(tmp_path):
    with OutputFolder(tmp_path, "bench", accumulate=True) as folder:
        folder.stage("bench_env.csv").write_text("1")
        folder.stage("bench_memory.csv").write_text("1")
        folder.commit()
    with OutputFolder(tmp_path, "bench", accumulate=True) as folder:
        folder.stage("bench_planners.csv").write_text("2")
        folder.stage("bench_memory.csv").write_text("2")
        folder.commit()
    manifest = json.loads((tmp_path / MANIFEST).read_text())
    assert sorted(manifest["files"]) == ["bench_env.csv", "bench_memory.csv", "bench_planners.csv"]
    assert (tmp_path / "bench_memory.csv").read_text() == "2"
    with pytest.raises(ResultsExistError, match="robosoccer bench"):
        with OutputFolder(tmp_path, "scaling", files=["scaling.csv"]):
            pass
