"""Independent tasks, run one after another, in a pool of local processes, or on Ray.

Every experiment that trains or evaluates several things that do not depend on each
other (a sweep's trials, the trainings of ``robosoccer reproduce``, the headroom cells)
hands them to :func:`run_tasks`, which runs ``fn(*args)`` for every ``args`` and gives
back one :class:`TaskResult` per task, in the order of the tasks:

- ``"serial"``: in this process, one after another (no extra dependency);
- ``"process"``: a pool of spawned local worker processes, each pinned to its own core
  with one thread for numpy and torch, so timings stay those of one core;
- ``"ray"``: Ray tasks (the ``distributed`` extra: ``pip install
  "sb3-robosoccer[distributed]"``), with ``cpus`` CPUs reserved per task, on a local
  Ray started for the call or on the cluster at ``address``.

A task that raises, or whose worker process dies, is retried ``retries`` times; after
that its result holds the error (``"ValueError: ..."``) and the other tasks go on. Ray
retries both through its own ``max_retries`` and ``retry_exceptions``. ``on_result`` is
called in the calling process as each task ends, so a caller can record it at once: a
Ctrl-C (``KeyboardInterrupt``) cancels the tasks still running and propagates, and what
was recorded stays.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from sb3_robosoccer.common.outputs import sigint_handled_by

__all__ = [
    "BACKENDS",
    "BackendError",
    "TaskResult",
    "check_ray",
    "exit_with_parent",
    "ray_available",
    "ray_session",
    "run_tasks",
]

Backend = Literal["serial", "process", "ray"]
#: The ways :func:`run_tasks` can run tasks.
BACKENDS: tuple[str, ...] = ("serial", "process", "ray")


class BackendError(ValueError):
    """A backend cannot be used: Ray is not installed, or its cluster cannot be reached."""


@dataclass
class TaskResult:
    """What one task gave: its return value, or the error of its last attempt.

    :param index: the task's position in the list given to :func:`run_tasks`
    :param value: what ``fn`` returned (``None`` when it failed)
    :param error: ``"ExceptionType: message"`` of the last attempt, or ``None``
    """

    index: int
    value: Any = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _describe(exc: BaseException) -> str:
    """One line: the exception's type and the first line of its message."""
    cause = getattr(exc, "cause", None)  # a RayTaskError wraps the task's own exception
    if isinstance(cause, BaseException):
        exc = cause
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def ray_available() -> bool:
    """Whether Ray (the ``distributed`` extra) can be imported."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise BackendError(
            'Ray is not installed: pip install "sb3-robosoccer[distributed]" (or drop --address)'
        ) from None
    return ray


#: How long an ``--address`` has to answer as Ray (a gRPC server), seconds.
ADDRESS_TIMEOUT_S = 10.0
#: The client's connection preface of HTTP/2 (which gRPC speaks) and an empty SETTINGS frame.
_H2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])


def _check_reachable(address: str, timeout: float | None = None) -> None:
    """Fail fast on a ``host:port`` that does not answer as Ray does: nobody listens, the
    server says nothing, or it answers but not as a gRPC (HTTP/2) server (``ray.init``
    would hang, or retry noisily for a long time).

    Ray's head (``ray start --head``, and the Ray Client port of ``ray://``) is a gRPC
    server: sent HTTP/2's connection preface, it answers with a SETTINGS frame. All within
    ``timeout`` seconds (default :data:`ADDRESS_TIMEOUT_S`).
    """
    if address == "auto" or ("://" in address and not address.startswith("ray://")):
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        raise BackendError(f"--address: expected HOST:PORT, ray://HOST:PORT or auto, got {address!r}")
    timeout = ADDRESS_TIMEOUT_S if timeout is None else timeout
    deadline = time.monotonic() + timeout
    hint = "is it the port of `ray start --head`?"
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout) as conn:
            conn.sendall(_H2_PREFACE)
            header = b""
            while len(header) < 9:  # a frame header: length (3), type (1), flags (1), stream (4)
                conn.settimeout(max(deadline - time.monotonic(), 0.001))
                chunk = conn.recv(9 - len(header))
                if not chunk:
                    break
                header += chunk
    except TimeoutError:
        raise BackendError(
            f"cannot reach a Ray cluster at {address}: no answer within {timeout:g} s ({hint})"
        ) from None
    except OSError as exc:
        raise BackendError(f"cannot reach a Ray cluster at {address}: {exc.strerror or exc}") from None
    if len(header) < 9 or header[3] != 4 or header[5:9] != bytes(4):  # a SETTINGS frame on stream 0
        raise BackendError(f"{address} answers, but not as a Ray cluster does ({hint})")


def check_ray(address: str | None = None) -> None:
    """Fail early, before anything is written, when Ray or its cluster is not there.

    :raises BackendError: Ray is not installed, or ``address`` does not answer as Ray
    """
    _import_ray()
    if address is not None:
        _check_reachable(address)


@contextlib.contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None) -> Iterator[Any]:
    """Ray, connected: the running session, the cluster at ``address``, or a local one.

    A session this call starts is shut down at the end; one that was running already
    (``ray.init`` by the caller, as in the tests) is left running. A Ctrl-C while Ray
    starts or shuts down waits for it (Ray's start and shutdown cut off halfway leave its
    processes behind); one during the start is raised once Ray is shut down again.

    :param address: ``HOST:PORT`` of a cluster's head (``ray start --head``), ``auto``,
        or ``None``: start a local Ray on this machine's cores
    :param num_cpus: CPUs of a local Ray (default: every core)
    :raises BackendError: Ray is not installed, or the cluster cannot be reached
    """
    ray = _import_ray()
    if ray.is_initialized():
        yield ray
        return
    if address is not None:
        _check_reachable(address)
    caught: list[int] = []
    with sigint_handled_by(lambda signum, frame: caught.append(signum)):
        try:
            ray.init(
                address=address,
                num_cpus=None if address else num_cpus,
                include_dashboard=False,
                log_to_driver=False,
                logging_level="WARNING",
                configure_logging=True,
            )
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = address or "a local instance"
            raise BackendError(f"cannot start or join Ray at {where}: {exc}") from None
    try:
        if caught:
            raise KeyboardInterrupt
        yield ray
    finally:
        with sigint_handled_by(lambda signum, frame: None):
            ray.shutdown()


#: How often a worker checks that the process that started it is still there, seconds.
PARENT_POLL_S = 0.5


def exit_with_parent() -> None:
    """Process-pool initializer: the worker exits when the process that started it is gone.

    A pool's workers outlive a parent killed by SIGTERM or SIGKILL (it cannot shut its pool
    down), and would go on computing what nobody collects; a daemon thread polls the
    parent's pid and ends the worker when it changes (the worker was re-parented).
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _one_core(counter: Any) -> None:
    """Process-pool initializer: one core per worker (round robin), one thread for the math;
    the worker exits with its parent (:func:`exit_with_parent`)."""
    exit_with_parent()
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[var] = "1"
    if hasattr(os, "sched_setaffinity"):
        with counter.get_lock():
            index = counter.value
            counter.value += 1
        cores = list(range(os.cpu_count() or 1))  # not the parent's affinity: it may be one core
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, {cores[index % len(cores)]})
    import torch

    torch.set_num_threads(1)


def run_tasks(
    fn: Callable[..., Any],
    args_list: Sequence[Sequence[Any]],
    backend: Backend = "serial",
    *,
    jobs: int | None = None,
    retries: int = 0,
    cpus: float = 1.0,
    address: str | None = None,
    on_result: Callable[[TaskResult], None] | None = None,
) -> list[TaskResult]:
    """Run ``fn(*args)`` for every ``args`` of ``args_list``; one result per task, in order.

    :param fn: a module-level function (worker processes import it by name)
    :param backend: ``"serial"``, ``"process"`` or ``"ray"`` (module docstring)
    :param jobs: at most this many tasks at once (process: the pool's size, default
        every core; ray: tasks in flight, default all of them; serial: ignored)
    :param retries: further attempts for a task that raised or whose worker died
    :param cpus: ray only: CPUs reserved for each task
    :param address: ray only: the cluster (``None``: a local Ray on this machine)
    :param on_result: called in this process with each result as its task ends
    :raises BackendError: the backend cannot be used
    :raises KeyboardInterrupt: Ctrl-C; tasks still running were cancelled
    """
    if backend not in BACKENDS:
        raise BackendError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    if retries < 0:
        raise ValueError(f"retries must be >= 0, got {retries}")
    results: dict[int, TaskResult] = {}

    def finish(result: TaskResult) -> None:
        results[result.index] = result
        if on_result is not None:
            on_result(result)

    if args_list:
        runner = {"serial": _run_serial, "process": _run_processes, "ray": _run_ray}[backend]
        runner(fn, args_list, finish, jobs=jobs, retries=retries, cpus=cpus, address=address)
    return [results[i] for i in range(len(args_list))]


def _run_serial(fn: Callable, args_list: Sequence, finish: Callable, *, retries: int, **_: Any) -> None:
    for index, args in enumerate(args_list):
        for attempt in range(retries + 1):
            try:
                value = fn(*args)
            except Exception as exc:  # a task's failure is its result, not the caller's
                if attempt == retries:
                    finish(TaskResult(index, error=_describe(exc)))
            else:
                finish(TaskResult(index, value))
                break


def _run_processes(
    fn: Callable, args_list: Sequence, finish: Callable, *, jobs: int | None, retries: int, **_: Any
) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    jobs = max(1, min(jobs or os.cpu_count() or 1, len(args_list)))
    ctx = multiprocessing.get_context("spawn")
    counter = ctx.Value("i", 0)
    pending = deque(range(len(args_list)))
    attempts = [0] * len(args_list)
    running: dict[Any, int] = {}
    pool: ProcessPoolExecutor | None = None
    try:
        while pending or running:
            if pool is None:  # (again, after a worker died: a broken pool takes no work)
                pool = ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_one_core, initargs=(counter,))
            # No more tasks than workers in the pool: those in flight are those running, so
            # when a worker dies (which breaks the pool) only they count an attempt.
            while pending and len(running) < jobs:
                index = pending.popleft()
                running[pool.submit(fn, *args_list[index])] = index
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            broken = False
            for future in done:
                index = running.pop(future)
                try:
                    value = future.result()
                except Exception as exc:
                    # A dead worker breaks the pool: every task running counts an attempt.
                    broken |= isinstance(exc, BrokenProcessPool)
                    attempts[index] += 1
                    if attempts[index] <= retries:
                        pending.append(index)
                    else:
                        finish(TaskResult(index, error=_describe(exc)))
                else:
                    finish(TaskResult(index, value))
            if broken:
                pool.shutdown(wait=False, cancel_futures=True)
                pool = None
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


def _run_ray(
    fn: Callable,
    args_list: Sequence,
    finish: Callable,
    *,
    jobs: int | None,
    retries: int,
    cpus: float,
    address: str | None,
) -> None:
    stop: list[int] = []
    # Ctrl-C: a flag that the loop below reads, never a KeyboardInterrupt inside a call
    # into Ray (which can leave Ray's state broken and its processes behind).
    with sigint_handled_by(lambda signum, frame: stop.append(signum)), ray_session(address) as ray:
        remote = ray.remote(num_cpus=cpus, max_retries=retries, retry_exceptions=True)(_in_ray_worker)
        remote = remote.options(name=getattr(fn, "__name__", "task"))  # its name in Ray, not the wrapper's
        pending = deque(range(len(args_list)))
        limit = jobs or len(args_list)
        running: dict[Any, int] = {}
        try:
            while pending or running:
                while pending and len(running) < limit and not stop:
                    index = pending.popleft()
                    running[remote.remote(fn, *args_list[index])] = index
                if stop:
                    raise KeyboardInterrupt
                done, _ = ray.wait(list(running), num_returns=1, timeout=RAY_POLL_S)
                for ref in done:
                    if stop:
                        raise KeyboardInterrupt
                    index = running.pop(ref)
                    try:
                        result = TaskResult(index, ray.get(ref))
                    except Exception as exc:  # RayTaskError, WorkerCrashedError, ...
                        result = TaskResult(index, error=_describe(exc))
                    finish(result)
        finally:
            for ref in running:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)


#: How often the driver of Ray tasks looks for a Ctrl-C while it waits, seconds.
RAY_POLL_S = 0.2


def _in_ray_worker(fn: Callable[..., Any], *args: Any) -> Any:
    """Run ``fn(*args)`` in a Ray worker that ignores Ctrl-C: a terminal's Ctrl-C reaches
    the whole process group, workers included, and it is the driver's to handle (it
    cancels the tasks and shuts Ray down); a task cut off so continues from its run's
    last checkpoint when run again."""
    import signal

    with contextlib.suppress(ValueError):  # not the main thread: signals are not ours to touch
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    return fn(*args)
