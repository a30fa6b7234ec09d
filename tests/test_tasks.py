"""run_tasks: results in order, retries, a dead worker, errors that leave the others alone."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sb3_robosoccer.common.config import ConfigError, build_config
from sb3_robosoccer.experiments.tasks import BackendError, run_tasks


def square(x: int) -> int:
    if x < 0:
        raise ValueError(f"negative: {x}\nsecond line")
    return x * x


def fail_once(marker: str, x: int) -> int:
    """Raises the first time (a marker file remembers), then succeeds."""
    if not os.path.exists(marker):
        Path(marker).touch()
        raise RuntimeError("transient")
    return x


def die_once(marker: str, x: int) -> int:
    """Kills its worker process the first time, then succeeds."""
    if not os.path.exists(marker):
        Path(marker).touch()
        os._exit(3)
    return x


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_results_in_order_and_a_failure_is_one_line(backend):
    seen = []
    results = run_tasks(
        square, [(3,), (-1,), (2,)], backend, jobs=2, on_result=lambda r: seen.append(r.index)
    )
    assert [r.value for r in results] == [9, None, 4]
    assert [r.ok for r in results] == [True, False, True]
    assert results[1].error == "ValueError: negative: -1"
    assert sorted(seen) == [0, 1, 2]


def test_serial_retries_a_failing_task(tmp_path):
    marker = str(tmp_path / "m")
    assert run_tasks(fail_once, [(marker, 5)], "serial", retries=0)[0].error == "RuntimeError: transient"
    assert run_tasks(fail_once, [(marker + "2", 5)], "serial", retries=1)[0].value == 5


def test_process_pool_survives_a_dead_worker(tmp_path):
    results = run_tasks(
        die_once, [(str(tmp_path / "m"), 7), (str(tmp_path / "n"), 8)], "process", jobs=1, retries=1
    )
    assert [r.value for r in results] == [7, 8]  # each died once, in a pool of its own


def test_bad_backend_and_retries():
    with pytest.raises(BackendError, match="unknown backend 'gpu'"):
        run_tasks(square, [(1,)], "gpu")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="retries"):
        run_tasks(square, [(1,)], "serial", retries=-1)
    assert run_tasks(square, [], "ray") == []  # nothing to run: Ray is not even started


def test_configs_can_hold_lists():
    from dataclasses import dataclass, field

    @dataclass(frozen=True)
    class C:
        seeds: list[int] = field(default_factory=list)

    assert build_config(C, {"seeds": [1, 2]}, "f.yaml").seeds == [1, 2]
    with pytest.raises(ConfigError, match=r"f.yaml: seeds\[1\]: must be an integer"):
        build_config(C, {"seeds": [1, "x"]}, "f.yaml")
    with pytest.raises(ConfigError, match="f.yaml: seeds: must be a list"):
        build_config(C, {"seeds": 3}, "f.yaml")


def record_and_sleep(path: str, seconds: float) -> None:
    """Writes its worker's pid, then sleeps."""
    Path(path).write_text(str(os.getpid()))
    time.sleep(seconds)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    status = Path(f"/proc/{pid}/status")  # a zombie nobody has reaped yet is gone too
    return not (status.exists() and "\nState:\tZ" in status.read_text())


@pytest.mark.skipif(sys.platform == "win32", reason="workers are re-parented on POSIX")
def test_process_workers_exit_when_their_caller_is_killed(tmp_path):
    pid_file = tmp_path / "worker.pid"
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
        "from test_tasks import record_and_sleep; from sb3_robosoccer.experiments.tasks import run_tasks; "
        f"run_tasks(record_and_sleep, [({str(pid_file)!r}, 120.0)], 'process', jobs=1)"
    )
    caller = subprocess.Popen([sys.executable, "-c", code])
    worker = None
    try:
        deadline = time.monotonic() + 90
        while not (pid_file.exists() and pid_file.read_text()):
            assert caller.poll() is None and time.monotonic() < deadline, "the task never started"
            time.sleep(0.05)
        worker = int(pid_file.read_text())
        caller.kill()  # SIGKILL: the caller cannot shut its pool down
        caller.wait()
        deadline = time.monotonic() + 15
        while _alive(worker):
            assert time.monotonic() < deadline, "the worker outlived its caller"
            time.sleep(0.1)
    finally:
        caller.kill()
        if worker is not None and _alive(worker):  # no orphan left behind by a failure
            os.kill(worker, 9)
