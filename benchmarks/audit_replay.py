"""Replay the bad inputs and faults of the audit of the newer surfaces; say which are clean.

``/work/shared/audit-newer-surfaces.md`` (the audit) lists 282 inputs and faults, in
numbered rows, tried on domain keys, sweeps, planners, the tracker and the team envs,
with what was expected. This script tries every one of them again, automatically, with
real processes (``robosoccer`` commands, or a Python child for the library rows), and
judges each by the audit's "expected" column:

- bad input: a one-line error on stderr (no ``Traceback`` anywhere), exit status 1 or 2
  (2 with a ``--help`` hint where the audit asks for it), and nothing written: the
  output folder absent, or unchanged where it existed before;
- valid input: a finished run (exit status 0 and its result files);
- library misuse: an exception of a clear type (``ValueError``, ``TypeError``, ...) with
  a message, never an internal one (``IndexError``, ``AssertionError``, a numba error).

As in the audit: ``NUMBA_NUM_THREADS=1``; every child under an 8,000,000 KiB address
space limit (``ulimit -v``), Ray runs excepted; signals go to the child's process group
(each child starts its own session); the only network peers are servers this script
starts on 127.0.0.1. Cases run two at a time, except those that test concurrency,
signals or timing, which run alone.

Usage::

    python benchmarks/audit_replay.py                      # every row, results/audit/
    python benchmarks/audit_replay.py --rows 1,2,30        # some rows
    python benchmarks/audit_replay.py --skip-ray --jobs 1  # no Ray rows, one at a time
    python benchmarks/audit_replay.py --rows 30 --merge    # row 30 again, the others kept

It writes ``replay.csv`` (per row: tried, clean, defect, skipped, reason),
``cases.csv`` (per case) and ``README.md`` into ``--results`` (default
``results/audit``); with ``--merge``, the rows not replayed keep their earlier results.
The exit status is 0 whatever the verdicts (2 on a bad option).
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import http.server
import json
import os
import re
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MEMORY_LIMIT = 8_000_000 * 1024  # ulimit -v 8000000 (KiB)
ERROR_TIMEOUT = 180.0
RUN_TIMEOUT = 600.0

CLEAN, DEFECT, SKIPPED = "clean", "defect", "skipped"


@dataclass
class Result:
    """One replayed input: its verdict and why."""

    case: str
    verdict: str
    reason: str
    seconds: float = 0.0
    row: int | None = None  # the audit row, where not the case's own


@dataclass
class Case:
    """A replayable unit: one audit row's input, or several that share a child process.

    :param row: the audit row
    :param name: what is tried
    :param fn: ``fn(ctx) -> list[Result]`` (one Result per input tried)
    :param count: how many inputs it tries
    :param ray: needs Ray (``--skip-ray`` leaves it out)
    :param solo: runs alone (concurrency, signals, timing)
    :param also: further audit rows its results belong to
    """

    row: int
    name: str
    fn: Callable[[Context], list[Result]]
    count: int = 1
    ray: bool = False
    solo: bool = False
    also: tuple[int, ...] = ()


# -- processes ---------------------------------------------------------------------------------


@dataclass
class Proc:
    """A finished child: exit status (None: killed after its timeout), output, wall time."""

    rc: int | None
    out: str
    err: str
    wall: float

    @property
    def text(self) -> str:
        return self.out + self.err

    def err_lines(self) -> list[str]:
        return [line for line in self.err.splitlines() if line.strip()]


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["NUMBA_NUM_THREADS"] = "1"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["COLUMNS"] = "200"
    env.pop("FORCE_COLOR", None)
    return env


def limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def robosoccer() -> list[str]:
    script = Path(sys.executable).parent / "robosoccer"
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-c", "from sb3_robosoccer.cli.app import app; app(prog_name='robosoccer')"]


class Running:
    """A child in its own session, its output in files (no pipe to fill)."""

    _count = 0
    _lock = threading.Lock()

    def __init__(self, args: Sequence[str], cwd: Path, memory: bool = True) -> None:
        with Running._lock:
            Running._count += 1
            n = Running._count
        logs = cwd / ".replay_logs"
        logs.mkdir(parents=True, exist_ok=True)
        self.out_path, self.err_path = logs / f"{n}.out", logs / f"{n}.err"
        self._out, self._err = open(self.out_path, "wb"), open(self.err_path, "wb")
        self.start = time.monotonic()
        self.popen = subprocess.Popen(
            list(args),
            cwd=cwd,
            env=child_env(),
            stdin=subprocess.DEVNULL,
            stdout=self._out,
            stderr=self._err,
            start_new_session=True,  # its own process group: a terminal-like Ctrl-C
            preexec_fn=limit_memory if memory else None,
        )

    def signal(self, sig: int) -> None:
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass

    def stderr_so_far(self) -> str:
        return self.err_path.read_text(errors="replace")

    def output_so_far(self) -> str:
        return self.out_path.read_text(errors="replace") + self.stderr_so_far()

    def alive(self) -> bool:
        return self.popen.poll() is None

    def wait(self, timeout: float) -> Proc:
        try:
            rc: int | None = self.popen.wait(timeout=max(0.0, timeout))
        except subprocess.TimeoutExpired:
            self.signal(signal.SIGKILL)
            self.popen.wait()
            rc = None
        self._out.close()
        self._err.close()
        wall = time.monotonic() - self.start
        read = lambda p: p.read_text(errors="replace")  # noqa: E731
        return Proc(rc, read(self.out_path), read(self.err_path), wall)


def run(args: Sequence[str], cwd: Path, timeout: float = RUN_TIMEOUT, memory: bool = True) -> Proc:
    return Running(args, cwd, memory).wait(timeout)


def wait_for(predicate: Callable[[], bool], timeout: float, every: float = 0.02) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(every)
    return predicate()


# -- what a folder holds -----------------------------------------------------------------------


def tree(path: Path) -> dict[str, str] | None:
    """Every file under ``path`` with its hash (None: no such path)."""
    if not path.exists():
        return None
    if path.is_file():
        return {"": hashlib.sha1(path.read_bytes()).hexdigest()}
    found = {}
    for p in sorted(path.rglob("*")):
        rel = str(p.relative_to(path))
        found[rel] = "dir" if p.is_dir() else hashlib.sha1(p.read_bytes()).hexdigest()
    return found


def changes(before: dict[str, str] | None, after: dict[str, str] | None) -> str:
    if before == after or (before is None and after == {}):
        return ""
    if before is None:
        return f"wrote {', '.join(sorted(after or {})[:6]) or 'an empty folder'}"
    if after is None:
        return "removed the folder"
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    return f"changed {', '.join(changed[:6])}"


# -- verdicts ----------------------------------------------------------------------------------


def short(text: str, n: int = 180) -> str:
    text = " ".join(text.split())
    return text if len(text) <= n else text[: n - 3] + "..."


def last_trace_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else ""


def judge_error(
    p: Proc,
    before: dict[str, str] | None,
    after: dict[str, str] | None,
    rcs: Sequence[int] = (1, 2),
    needs: Sequence[str] = (),
    lacks: Sequence[str] = (),
    hint: bool = False,
) -> tuple[str, str]:
    """Bad input: one line on stderr, exit status in ``rcs``, the output unchanged."""
    if p.rc is None:
        return DEFECT, f"hung: killed after {p.wall:.0f} s"
    if "Traceback" in p.text:
        return DEFECT, f"traceback (rc {p.rc}): {short(last_trace_line(p.err or p.out))}"
    lines = p.err_lines()
    message = lines[-1] if lines else ""
    if p.rc == 0:
        return DEFECT, f"accepted (rc 0): {short(last_trace_line(p.out))}"
    if p.rc not in rcs:
        return DEFECT, f"rc {p.rc} (expected {'/'.join(map(str, rcs))}): {short(message)}"
    if len(lines) != 1:
        return DEFECT, f"{len(lines)} lines on stderr: {short(' | '.join(lines[:4]))}"
    for s in needs:
        if s not in message:
            return DEFECT, f"the message lacks {s!r}: {short(message)}"
    for s in lacks:
        if s in message:
            return DEFECT, f"the message says {s!r}: {short(message)}"
    if hint and "--help" not in message:
        return DEFECT, f"no --help hint: {short(message)}"
    written = changes(before, after)
    if written:
        return DEFECT, f"rc {p.rc} but {written}: {short(message)}"
    return CLEAN, f"rc {p.rc}: {short(message)}"


def judge_runs(p: Proc, products: Sequence[Path] = ()) -> tuple[str, str]:
    """Valid input: a finished run."""
    if p.rc is None:
        return DEFECT, f"did not finish in {p.wall:.0f} s"
    if "Traceback" in p.text:
        return DEFECT, f"traceback (rc {p.rc}): {short(last_trace_line(p.err or p.out))}"
    if p.rc != 0:
        return DEFECT, f"rc {p.rc}: {short(last_trace_line(p.err))}"
    missing = [str(x.name) for x in products if not x.exists()]
    if missing:
        return DEFECT, f"rc 0 but no {', '.join(missing)}"
    return CLEAN, f"finished in {p.wall:.0f} s"


def judge(
    expect: str,
    p: Proc,
    before: dict[str, str] | None,
    out: Path,
    products: Sequence[Path] = (),
    **error_kwargs,
) -> tuple[str, str]:
    """``expect``: ``error``, ``runs`` or ``either`` (a one-line error or a finished run)."""
    if expect == "runs" or (expect == "either" and p.rc == 0):
        return judge_runs(p, products)
    return judge_error(p, before, tree(out), **error_kwargs)


# -- the context a case runs in ----------------------------------------------------------------


class Context:
    """A case's scratch folder and the shared fixtures (made once, on first use)."""

    def __init__(self, work: Path, case_dir: Path, fixtures: Fixtures) -> None:
        self.work = work
        self.dir = case_dir
        self.fixtures = fixtures

    def write(self, rel: str, text: str) -> Path:
        path = self.dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        return path

    def rs(self, *args: str, timeout: float = RUN_TIMEOUT, memory: bool = True) -> Proc:
        return run([*robosoccer(), *args], self.dir, timeout, memory)

    def start(self, *args: str, memory: bool = True) -> Running:
        return Running([*robosoccer(), *args], self.dir, memory)


class Fixtures:
    """Files several cases need: an MLP model, model files with tracker settings."""

    def __init__(self, work: Path) -> None:
        self.dir = work / "fixtures"
        self.dir.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._made: dict[str, Path] = {}

    def mlp_model(self) -> Path:
        with self._lock:
            if "mlp" not in self._made:
                out = self.dir / "mlp"
                p = run(
                    [*robosoccer(), "train", "--config", "paper", "--steps", "2", "--out", str(out)]
                    + ["--no-progress"],
                    self.dir,
                )
                if p.rc != 0:
                    raise RuntimeError(f"could not train the MLP fixture: {short(p.err)}")
                self._made["mlp"] = out / "model.zip"
            return self._made["mlp"]

    def tracking_models(self, settings: dict[str, object]) -> dict[str, Path]:
        """Copies of the embedded model with ``robosoccer_tracking`` set, one per name."""
        with self._lock:
            missing = {k: v for k, v in settings.items() if f"trk:{k}" not in self._made}
            if missing:
                spec = self.dir / "tracking.json"
                spec.write_text(json.dumps({k: v for k, v in missing.items()}))
                code = (
                    "import json, sys\n"
                    "from sb3_robosoccer.agents.models import load_default_model\n"
                    "model = load_default_model()\n"
                    "for name, value in json.load(open(sys.argv[1])).items():\n"
                    "    model.robosoccer_tracking = value['value']\n"
                    "    model.save(f'{name}.zip')\n"
                )
                p = run([sys.executable, "-c", code, str(spec)], self.dir)
                if p.rc != 0:
                    raise RuntimeError(f"could not write the tracking models: {short(p.err)}")
                for k in missing:
                    self._made[f"trk:{k}"] = self.dir / f"{k}.zip"
            return {k: self._made[f"trk:{k}"] for k in settings}


# -- eval-Y(NAME), sweep(NAME), B ---------------------------------------------------------------


def eval_y(row: int, name: str, yaml_text: str, expect: str, extra: Sequence[str] = (), **kwargs) -> Case:
    """``robosoccer eval --domain y/NAME.yaml --policy baseline --seeds 10 --problems 3``."""

    def fn(ctx: Context) -> list[Result]:
        ctx.write(f"y/{name}.yaml", yaml_text)
        out = ctx.dir / "out" / "dom" / name
        policy = list(extra) if "--policy" in extra else ["--policy", "baseline", *extra]
        p = ctx.rs(
            "eval",
            "--domain",
            f"y/{name}.yaml",
            *policy,
            "--seeds",
            "10",
            "--problems",
            "3",
            "--out",
            f"out/dom/{name}",
            "--no-progress",
            timeout=ERROR_TIMEOUT if expect == "error" else RUN_TIMEOUT,
        )
        verdict, reason = judge(expect, p, None, out, [out / "summary.csv"], **kwargs)
        check = kwargs_check.get((row, name))
        if verdict == CLEAN and check:
            verdict, reason = check(p, out, reason)
        return [Result(name, verdict, reason, p.wall)]

    return Case(row, f"eval-Y {name}: {short(yaml_text, 60)}", fn)


kwargs_check: dict[tuple[int, str], Callable[[Proc, Path, str], tuple[str, str]]] = {}

B = {
    "config": "paper",
    "set": {"training_steps": 20, "checkpoint_every": 5},
    "eval": {"domains": ["simple"], "seeds": [10], "problems": 3},
}


def sweep_text(**changes: object) -> str:
    import yaml

    spec = {**B, **changes}
    return yaml.safe_dump({k: v for k, v in spec.items() if v is not None}, sort_keys=False)


def sweep_case(
    row: int,
    name: str,
    text: str,
    expect: str,
    extra: Sequence[str] = ("--backend", "serial"),
    ray: bool = False,
    timeout: float | None = None,
    **kwargs,
) -> Case:
    """``robosoccer sweep sw/NAME.yaml --out out/sw/NAME --backend serial``."""

    def fn(ctx: Context) -> list[Result]:
        ctx.write(f"sw/{name}.yaml", text)
        out = ctx.dir / "out" / "sw" / name
        t = timeout or (ERROR_TIMEOUT if expect == "error" else RUN_TIMEOUT)
        p = ctx.rs("sweep", f"sw/{name}.yaml", "--out", f"out/sw/{name}", *extra, timeout=t, memory=not ray)
        verdict, reason = judge(expect, p, None, out, [out / "summary.csv"], **kwargs)
        return [Result(name, verdict, reason, p.wall)]

    return Case(row, f"sweep {name}", fn, ray=ray)


# -- library rows: one Python child per row ------------------------------------------------------

API_PRELUDE = """
import json, math, sys, warnings
import numpy as np
warnings.filterwarnings("ignore")
import gymnasium as gym
import sb3_robosoccer
from sb3_robosoccer.envs.pettingzoo_env import RoboSoccerParallelEnv as P
from sb3_robosoccer.envs.team_vec_env import make_team_vec_env
from sb3_robosoccer.envs.vec_env import make_vec_env
from sb3_robosoccer.sim.tracking import EntityTracker
from sb3_robosoccer.sim.world import World
EXT = {"name": "ext", "n_agents": 2, "n_targets": 2, "n_obstacles": 2, "obstacle_motion": "chase",
       "obstacle_control": "external"}

def pz(domain="dynamic"):
    e = P(domain)
    e.reset(seed=1)
    return e

def acts(e, value, names=None):
    return {a: value for a in (e.agents if names is None else names)}

def finish(e):
    while e.agents:
        e.step(acts(e, np.zeros(2, np.float32)))
    return e

def vec(n=2):
    v = make_vec_env("simple", n_envs=n, seed=0)
    v.reset()
    return v
"""

API_RUNNER = """
CLEAR = (ValueError, TypeError, KeyError, RuntimeError, LookupError, gym.error.Error)
results = []
for label, code in CASES:
    try:
        exec(code, dict(globals()))
        results.append({"label": label, "raised": None})
    except BaseException as exc:
        kind = type(exc)
        results.append({"label": label, "raised": f"{kind.__module__}.{kind.__qualname__}",
                        "clear": isinstance(exc, CLEAR) and not kind.__module__.startswith("numba"),
                        "message": str(exc)})
print("RESULTS " + json.dumps(results))
"""

INTERNAL = ("IndexError", "AttributeError", "AssertionError", "ZeroDivisionError", "NameError")


def api_case(row: int, title: str, cases: Sequence[tuple[str, str, str]]) -> Case:
    """``cases``: (label, expect, code) run in one child under the memory limit.

    ``expect``: ``raise`` (a clear exception), ``ok`` (none), ``either``; ``raise+NAME``
    also takes the exception type NAME (``AttributeError`` for a method that is not there).
    """

    def fn(ctx: Context) -> list[Result]:
        program = API_PRELUDE + f"CASES = {[(label, code) for label, _, code in cases]!r}\n" + API_RUNNER
        p = run([sys.executable, "-c", program], ctx.dir, RUN_TIMEOUT)
        found = re.search(r"^RESULTS (.*)$", p.out, re.M)
        if not found:
            why = f"the child failed (rc {p.rc}): {short(last_trace_line(p.err))}"
            return [Result(label, DEFECT, why, p.wall) for label, _, _ in cases]
        results = []
        for (label, expect, _), got in zip(cases, json.loads(found.group(1)), strict=True):
            raised, message = got["raised"], got.get("message", "")
            kind = (raised or "").rsplit(".", 1)[-1]
            what = f"{raised}: {short(message, 140)}" if raised else "no exception"
            if raised is None:
                verdict = CLEAN if expect in ("ok", "either") else DEFECT
                reason = "no exception" + ("" if verdict == CLEAN else " (expected an error)")
            elif not message.strip() or ((not got["clear"] or kind in INTERNAL) and f"+{kind}" not in expect):
                verdict, reason = DEFECT, f"unclear exception {what}"
            else:
                verdict = CLEAN if expect.split("+")[0] in ("raise", "either") else DEFECT
                reason = what if verdict == CLEAN else f"expected no exception, got {what}"
            results.append(Result(label, verdict, reason, p.wall / len(cases)))
        return results

    return Case(row, title, fn, count=len(cases))


# -- the rows ----------------------------------------------------------------------------------


def rows_domain_keys() -> list[Case]:
    cases: list[Case] = []
    E = "error"
    mixes = {
        "mix_08": "{chase: 0.4, patrol: 0.4}",
        "mix_0": "{chase: 0.0, patrol: 0.0}",
        "mix_negative": "{chase: -0.5, patrol: 1.5}",
        "mix_unknown": "{chase: 0.5, teleport: 0.5}",
        "mix_nan": "{chase: .nan, patrol: 0.5}",
        "mix_inf": "{chase: .inf, patrol: 0.5}",
        "mix_bool": "{chase: true}",
        "motion_teleport": "teleport",
    }
    for name, value in mixes.items():
        cases.append(eval_y(1, name, f"obstacle_motion: {value}\n", E))
    cases.append(
        eval_y(2, "mix_string", "obstacle_motion: {chase: '0.5', patrol: 0.5}\n", E, needs=["'0.5'"])
    )
    cases.append(eval_y(3, "mix_zero_chase", "obstacle_motion: {chase: 0.0, patrol: 1.0}\n", "runs"))
    speeds = {
        "speed_inverted": "[1.0, 0.5]",
        "speed_negative": "[-1.0, 1.0]",
        "speed_zero": "[0.0, 0.0]",
        "speed_three": "[0.5, 1.0, 1.5]",
        "speed_inf": "[1.0, .inf]",
        "speed_nan": "[.nan, 1.0]",
    }
    for name, value in speeds.items():
        cases.append(eval_y(4, name, f"obstacle_motion: chase\nobstacle_speed: {value}\n", E))
    cases.append(
        eval_y(5, "speed_huge", "obstacle_motion: chase\nobstacle_speed: [1.0e+6, 1.0e+9]\n", "either")
    )
    cases.append(eval_y(5, "speed_scalar", "obstacle_motion: chase\nobstacle_speed: 0.5\n", "either"))
    for name, value in {"delay_m1": "-1", "delay_25": "2.5", "delay_30": "3.0", "delay_true": "true"}.items():
        cases.append(eval_y(6, name, f"obstacle_motion: chase\nobstacle_delay: {value}\n", E))
    cases.append(eval_y(7, "delay_huge", "obstacle_motion: chase\nobstacle_delay: 1000000000\n", E))
    for name, value in {"turn_0": "0", "turn_m10": "-10", "turn_1e9": "1.0e+9", "turn_nan": ".nan"}.items():
        cases.append(eval_y(8, name, f"obstacle_motion: chase\nobstacle_turn_rate: {value}\n", E))
    for name, value, expect in [
        ("noise_neg", "-0.1", E),
        ("noise_inf", ".inf", E),
        ("noise_nan", ".nan", E),
        ("noise_1e9", "1.0e+9", "runs"),
    ]:
        cases.append(eval_y(9, name, f"obstacle_motion: chase\nobstacle_noise: {value}\n", expect))
    for name, value, expect in [
        ("lead_m5", "-5", E),
        ("lead_inf", ".inf", E),
        ("lead_1e12", "1.0e+12", "runs"),
    ]:
        cases.append(eval_y(10, name, f"obstacle_motion: intercept\nobstacle_lead_steps: {value}\n", expect))
    for name, value, expect in [("patrol_0", "0", E), ("patrol_1", "1", "runs")]:
        cases.append(eval_y(11, name, f"obstacle_motion: patrol\nobstacle_patrol_points: {value}\n", expect))
    cases.append(eval_y(12, "patrol_huge", "obstacle_motion: patrol\nobstacle_patrol_points: 100000000\n", E))
    for name, value in {
        "sensing_0": "sensing_radius: 0",
        "sensing_m1": "sensing_radius: -1",
        "sensing_nan": "sensing_radius: .nan",
        "noise_std_neg": "noise_std: -0.1",
        "noise_std_nan": "noise_std: .nan",
        "noise_std_inf": "noise_std: .inf",
        "dropout_1": "dropout: 1.0",
        "dropout_15": "dropout: 1.5",
        "dropout_nan": "dropout: .nan",
    }.items():
        cases.append(eval_y(13, name, f"observation: {{{value}}}\n", E))
    for name, value in {
        "max_entities_0": "{mode: entities, max_entities: 0}",
        "max_entities_m3": "{mode: entities, max_entities: -3}",
        "n_closest_0": "{n_closest: 0}",
    }.items():
        cases.append(eval_y(14, name, f"observation: {value}\n", E))

    def no_max_entities(p: Proc, out: Path, reason: str) -> tuple[str, str]:
        episodes = out / "episodes.csv"
        if p.rc == 0 and episodes.exists() and "observation_max_entities" in episodes.read_text()[:4000]:
            text = episodes.read_text().splitlines()
            header, first = text[0].split(","), text[1].split(",")
            value = dict(zip(header, first, strict=False)).get("observation_max_entities", "")
            if value not in ("", "nan", "None"):
                return DEFECT, f"accepted; episodes.csv records observation_max_entities={value}"
        return CLEAN, reason

    kwargs_check[(15, "paper_max_entities")] = no_max_entities
    cases.append(eval_y(15, "paper_max_entities", "observation: {mode: paper, max_entities: 5}\n", "either"))
    cases.append(eval_y(16, "external_static", "obstacle_control: external\nobstacle_motion: static\n", E))
    cases.append(eval_y(16, "control_remote", "obstacle_control: remote\n", E))
    cases.append(eval_y(16, "observe_opponents", "observe_opponents: nosuch\n", E))
    cases.append(eval_y(17, "external_chase", "obstacle_control: external\nobstacle_motion: chase\n", "runs"))
    for name, value in {
        "reward_string": "reward: paper",
        "reward_list": "reward: [1, 2]",
        "reward_mode": "reward: {mode: nosuch}",
        "reward_m1": "reward: {alpha: -1}",
        "reward_nan": "reward: {alpha: .nan}",
        "reward_inf": "reward: {beta2: .inf}",
        "reward_scalar": "reward: 5",
        "reward_key": "reward: {nosuch: 1}",
    }.items():
        cases.append(eval_y(18, name, value + "\n", E))
    for name, value in {
        "opponents_2000": "n_obstacles: 2000",
        "radii_huge": "obstacle_radius: [50.0, 60.0]",
        "target_huge": "target_radius: 100.0",
        "agents_100000": "n_agents: 100000",
        "targets_100000": "n_targets: 100000",
    }.items():
        cases.append(eval_y(19, name, value + "\n", E))
    for name, value in {"horizon_0": "0", "horizon_m5": "-5", "horizon_float": "10000000.0"}.items():
        cases.append(eval_y(20, name, f"horizon: {value}\n", E))
    cases.append(eval_y(21, "horizon_1e7", "horizon: 10000000\n", "runs"))
    cases.append(eval_y(21, "horizon_1e7_traj", "horizon: 10000000\n", "error", extra=["--trajectories"]))
    cases.append(row21_untrained())
    cases.append(eval_y(21, "horizon_1", "horizon: 1\n", "runs"))
    for name, value, expect in [
        ("field_nan", "field: {length: .nan}", E),
        ("field_inf", "field: {width: .inf}", E),
        ("agent_speed_inf", "agent_speed: .inf", E),
        ("radius_nan", "agent_radius: .nan", E),
        ("empty", "", "either"),
        ("top_list", "- 1\n- 2", E),
        ("name_dotdot", "name: ../x", E),
        ("unknown_key", "nosuch: 1", E),
    ]:
        cases.append(eval_y(22, name, value + "\n", expect))
    return cases


def row21_untrained() -> Case:
    def fn(ctx: Context) -> list[Result]:
        ctx.write("y/horizon_untrained.yaml", "horizon: 10000000\n")
        out = ctx.dir / "out" / "dom" / "horizon_untrained"
        r = ctx.start(
            "eval",
            "--domain",
            "y/horizon_untrained.yaml",
            "--policy",
            "untrained",
            "--seeds",
            "10",
            "--problems",
            "3",
            "--out",
            "out/dom/horizon_untrained",
            "--no-progress",
        )
        time.sleep(25)
        finished_first = not r.alive()
        r.signal(signal.SIGINT)
        p = r.wait(60)
        if finished_first:
            return [Result("untrained", DEFECT, f"finished before Ctrl-C (rc {p.rc})", p.wall)]
        verdict, reason = judge_error(p, None, tree(out), rcs=(130,))
        if verdict == DEFECT and p.rc == 130 and "lines on stderr" in reason and "Traceback" not in p.text:
            verdict, reason = judge_error(
                Proc(p.rc, p.out, p.err_lines()[-1], p.wall), None, tree(out), rcs=(130,)
            )
        return [Result("untrained", verdict, "Ctrl-C after 25 s: " + reason, p.wall)]

    return Case(21, "eval-Y horizon 10000000, untrained, Ctrl-C", fn, solo=True)


def train_case(
    row: int, name: str, sets: Sequence[str], expect: str, files: dict[str, str] | None = None
) -> Case:
    def fn(ctx: Context) -> list[Result]:
        for rel, text in (files or {}).items():
            ctx.write(rel, text)
        out = ctx.dir / "out" / "train" / name
        args = ["train", "--config", "paper", "--steps", "20", "--out", f"out/train/{name}", "--no-progress"]
        for s in sets:
            args += ["--set", s]
        p = ctx.rs(*args, timeout=ERROR_TIMEOUT if expect == "error" else RUN_TIMEOUT)
        verdict, reason = judge(expect, p, None, out, [out / "model.zip"])
        return [Result(name, verdict, reason, p.wall)]

    return Case(row, f"train --set {' '.join(sets)}", fn)


def rows_train_sets() -> list[Case]:
    E = "error"
    ext = {"y/ext.yaml": "obstacle_control: external\nobstacle_motion: chase\n"}
    return [
        train_case(23, "delay_m1", ["domain_overrides.obstacle_delay=-1"], E),
        train_case(23, "dropout_1", ["domain_overrides.observation.dropout=1.0"], E),
        train_case(23, "mix_04", ["domain_overrides.obstacle_motion={chase: 0.4}"], E),
        train_case(23, "n_envs_0", ["n_envs=0"], E),
        train_case(23, "horizon_1e7", ["domain_overrides.horizon=1e7"], E),
        train_case(23, "external", ["domain=y/ext.yaml"], "either", files=ext),
        train_case(24, "delay_huge", ["domain_overrides.obstacle_delay=1000000000"], E),
    ]


def rows_sweep_schemas() -> list[Case]:
    E = "error"
    lr = "hyperparams.learning_rate"
    bad: dict[str, str] = {
        "config_nosuch": sweep_text(config="nosuch"),
        "grid_key_top_level": sweep_text(**{lr: [0.001, 0.01]}),
        "grid_key_unknown": sweep_text(grid={"nosuch": [1, 2]}),
        "grid_scalar": sweep_text(grid={lr: 0.001}),
        "grid_empty_list": sweep_text(grid={lr: []}),
        "grid_duplicate": sweep_text(grid={lr: [0.001, 0.001]}),
        "grid_bad_value": sweep_text(grid={lr: ["abc"]}),
        "grid_seed": sweep_text(grid={"seed": [1, 2]}),
        "grid_list": sweep_text(grid=[0.001, 0.01]),
        "seeds_empty": sweep_text(seeds=[]),
        "seeds_negative": sweep_text(seeds=[-1]),
        "seeds_duplicate": sweep_text(seeds=[1, 1]),
        "seeds_str": sweep_text(seeds="abc"),
        "seeds_float": sweep_text(seeds=[1.5]),
        "problems_0": sweep_text(eval={**B["eval"], "problems": 0}),
        "domains_nosuch": sweep_text(eval={**B["eval"], "domains": ["nosuch"]}),
        "domains_empty": sweep_text(eval={**B["eval"], "domains": []}),
        "retries_m1": sweep_text(retries=-1),
        "cpus_0": sweep_text(cpus_per_trial=0),
        "set_and_grid": sweep_text(grid={"training_steps": [10, 20]}),
        "top_level_list": "- config: paper\n- grid: {}\n",
    }
    cases = [sweep_case(25, n, t, E, rcs=(1,), needs=[f"{n}.yaml"]) for n, t in bad.items()]
    no_config = {k: v for k, v in B.items() if k != "config"}
    import yaml

    cases.append(sweep_case(26, "no_config", yaml.safe_dump(no_config), "runs"))
    cases.append(sweep_case(26, "empty", "", "runs", timeout=1500))
    cases.append(sweep_case(26, "grid_empty", sweep_text(grid={}), "runs"))
    for n, seed in [("seeds_huge", 99999999999999), ("seeds_2_32", 4294967296)]:
        cases.append(
            sweep_case(27, n, sweep_text(seeds=[seed]), E, needs=[f"{n}.yaml", "seeds"], lacks=["--set"])
        )
    cases.append(sweep_case(28, "eval_seeds_1e23", sweep_text(eval={**B["eval"], "seeds": [10**23]}), E))
    cases.append(sweep_case(28, "eval_problems_1e9", sweep_text(eval={**B["eval"], "problems": 10**9}), E))
    cases.append(row29_failed_trial())
    cases.append(row30_grid_domain())
    cases.append(row31_interrupt_resume())
    cases.append(row32_not_a_sweep_folder())
    return cases


def row29_failed_trial() -> Case:
    def fn(ctx: Context) -> list[Result]:
        huge = ctx.write("y/obs_huge.yaml", "n_obstacles: 2000\n")
        ctx.write("sw/retry.yaml", sweep_text(grid={"domain": ["simple", str(huge)]}, retries=1))
        args = ("sweep", "sw/retry.yaml", "--out", "out/sw/retry", "--backend", "serial")
        first = ctx.rs(*args)
        out = ctx.dir / "out" / "sw" / "retry"
        results = []
        if first.rc is None or "Traceback" in first.text:
            return [
                Result("first run", DEFECT, judge_runs(first)[1], first.wall),
                Result("rerun", SKIPPED, ""),
            ]
        if first.rc != 0 and not out.exists():  # refused before training: also clean
            verdict, reason = judge_error(first, None, tree(out), needs=["obs_huge"])
            return [
                Result("first run", verdict, "refused up front: " + reason, first.wall),
                Result("rerun", verdict, "nothing to rerun", 0.0),
            ]
        import pandas as pd

        trials = pd.read_csv(out / "trials.csv") if (out / "trials.csv").exists() else None
        failed = 0 if trials is None else int((trials["status"] != "ok").sum())
        ok = first.rc == 1 and failed == 1
        why = f"rc {first.rc}, {failed} failed trial(s) in trials.csv; stderr: {short(first.err_lines()[-1])}"
        results.append(Result("first run", CLEAN if ok else DEFECT, why, first.wall))
        rerun = ctx.rs(*args)
        ran = re.search(r"ran (\d+) trials", rerun.out)
        ok = rerun.rc == 1 and ran is not None and ran.group(1) == "1" and "Traceback" not in rerun.text
        why = f"rc {rerun.rc}, ran {ran.group(1) if ran else '?'} trial(s) (expected: only the failed one)"
        results.append(Result("rerun", CLEAN if ok else DEFECT, why, rerun.wall))
        return results

    return Case(29, "sweep grid {domain: [simple, y/obs_huge.yaml]}, retries 1, rerun", fn, count=2)


def row30_grid_domain() -> Case:
    def fn(ctx: Context) -> list[Result]:
        ctx.write("sw/grid_domain.yaml", sweep_text(grid={"domain": ["simple", "dynamic"]}))
        p = ctx.rs("sweep", "sw/grid_domain.yaml", "--out", "out/sw/grid_domain", "--backend", "serial")
        out = ctx.dir / "out" / "sw" / "grid_domain"
        verdict, reason = judge_runs(p, [out / "summary.csv"])
        if verdict == CLEAN:
            import pandas as pd

            summary = pd.read_csv(out / "summary.csv")
            columns = [c for c in summary.columns if set(summary[c].astype(str)) >= {"simple", "dynamic"}]
            if not columns:
                verdict, reason = DEFECT, "no summary.csv column tells the grid points apart (both 'simple')"
            else:
                reason = f"summary.csv column {columns[0]!r} holds simple and dynamic"
        return [Result("grid domain", verdict, reason, p.wall)]

    return Case(30, "sweep grid {domain: [simple, dynamic]}", fn)


INTR = {
    "config": "paper",
    "set": {"training_steps": 3000},
    "seeds": [10, 11],
    "grid": {"hyperparams.learning_rate": [0.001, 0.003]},
    "eval": {"domains": ["simple"], "seeds": [10], "problems": 3},
}


def model_weights(folder: Path) -> dict[str, str]:
    """The hash of every trial's policy weights (``policy.pth`` inside ``model.zip``)."""
    found = {}
    for path in sorted(folder.rglob("model.zip")):
        with zipfile.ZipFile(path) as z:
            found[str(path.parent.relative_to(folder))] = hashlib.sha1(z.read("policy.pth")).hexdigest()
    return found


def interrupt_when(r: Running, pattern: str, timeout: float, sig: int = signal.SIGINT) -> bool:
    """Send ``sig`` to the group once stderr matches ``pattern``; False if it never did."""
    hit = wait_for(lambda: re.search(pattern, r.stderr_so_far()) is not None or not r.alive(), timeout, 0.2)
    if hit and r.alive():
        r.signal(sig)
        return True
    return False


def row31_interrupt_resume() -> Case:
    def fn(ctx: Context) -> list[Result]:
        import yaml

        ctx.write("sw/intr.yaml", yaml.safe_dump(INTR))
        args = ("sweep", "sw/intr.yaml", "--out", "out/sw/intr", "--backend", "serial")
        r = ctx.start(*args)
        if not interrupt_when(r, r"\(1/4 done\)", RUN_TIMEOUT):
            p = r.wait(1)
            return [Result("SIGINT + rerun", SKIPPED, f"the sweep ended before a trial finished (rc {p.rc})")]
        first = r.wait(120)
        rerun = ctx.rs(*args)
        whole = ctx.rs("sweep", "sw/intr.yaml", "--out", "out/sw/intr_whole", "--backend", "serial")
        ran = re.search(r"ran (\d+) trials", rerun.out)
        same = model_weights(ctx.dir / "out/sw/intr") == model_weights(ctx.dir / "out/sw/intr_whole")
        ok = first.rc == 130 and rerun.rc == 0 and ran and ran.group(1) == "3" and same
        ok = ok and "Traceback" not in first.text + rerun.text
        why = (
            f"SIGINT after 1 trial: rc {first.rc}; rerun rc {rerun.rc}, ran {ran.group(1) if ran else '?'}; "
            f"weights {'identical to' if same else 'differ from'} an uninterrupted sweep"
        )
        return [Result("SIGINT + rerun", CLEAN if ok else DEFECT, why, first.wall + rerun.wall + whole.wall)]

    return Case(31, "sweep intr.yaml, SIGINT, rerun", fn, solo=True)


def row32_not_a_sweep_folder() -> Case:
    def fn(ctx: Context) -> list[Result]:
        ctx.write("sw/ok.yaml", sweep_text())
        ctx.write("out/other/notes.txt", "mine\n")
        ctx.write("out/afile", "mine\n")
        results = []
        for label, target in [("non-sweep folder", "out/other"), ("--out a file", "out/afile")]:
            before = tree(ctx.dir / target)
            p = ctx.rs("sweep", "sw/ok.yaml", "--out", target, "--backend", "serial", timeout=ERROR_TIMEOUT)
            verdict, reason = judge_error(p, before, tree(ctx.dir / target))
            results.append(Result(label, verdict, reason, p.wall))
        return results

    return Case(32, "sweep into a non-sweep folder; --out a file", fn, count=2)


# -- Ray and the network -------------------------------------------------------------------------


def ray_installed(folder: Path) -> bool:
    return run([sys.executable, "-c", "import ray"], folder, 120, memory=False).rc == 0


class SlowTCP:
    """A server on 127.0.0.1 that accepts and answers nothing for a long while."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(64)
        self.port = self.sock.getsockname()[1]
        self.conns: list[socket.socket] = []
        self._stop = False
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        self.sock.settimeout(0.5)
        while not self._stop:
            try:
                conn, _ = self.sock.accept()
                self.conns.append(conn)  # held open, never answered
            except OSError:
                continue

    def close(self) -> None:
        self._stop = True
        for c in self.conns:
            c.close()
        self.sock.close()


class HTTPServer:
    """``python -m http.server`` on 127.0.0.1, in a thread of this process."""

    def __init__(self, folder: Path) -> None:
        handler = lambda *a, **k: http.server.SimpleHTTPRequestHandler(*a, directory=str(folder), **k)  # noqa: E731
        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        self.port = self.server.server_address[1]
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def address_case(
    row: int, name: str, make: Callable[[Path], tuple[str, Callable[[], None]]], fast: float
) -> Case:
    def fn(ctx: Context) -> list[Result]:
        ctx.write("sw/ok.yaml", sweep_text())
        address, close = make(ctx.dir)
        try:
            p = ctx.rs(
                "sweep",
                "sw/ok.yaml",
                "--out",
                f"out/sw/{name}",
                "--backend",
                "ray",
                "--address",
                address,
                timeout=150,
                memory=False,
            )
        finally:
            close()
        verdict, reason = judge_error(p, None, tree(ctx.dir / "out" / "sw" / name))
        if verdict == CLEAN and p.wall > fast:
            verdict, reason = DEFECT, f"slow: {p.wall:.0f} s (> {fast:.0f} s): {reason}"
        return [Result(name, verdict, f"{reason} ({p.wall:.0f} s)", p.wall)]

    return Case(row, f"sweep --address {name}", fn, ray=True)


def plain_address(address: str) -> Callable[[Path], tuple[str, Callable[[], None]]]:
    return lambda folder: (address, lambda: None)


def slow_tcp(folder: Path) -> tuple[str, Callable[[], None]]:
    server = SlowTCP()
    return f"127.0.0.1:{server.port}", server.close


def http_server(folder: Path) -> tuple[str, Callable[[], None]]:
    server = HTTPServer(folder)
    return f"127.0.0.1:{server.port}", server.close


def ray_processes() -> set[int]:
    """Processes named ``ray::...`` or running Ray's raylet/gcs binaries (their ids)."""
    found = set()
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if cmd.startswith("ray::") or "/ray/core/src/ray/" in cmd or "ray/_private/" in cmd:
            found.add(int(d.name))
    return found


def rows_sweep_run() -> list[Case]:
    cases = [
        address_case(33, "port_1", plain_address("127.0.0.1:1"), 20),
        address_case(33, "nosuchhost", plain_address("nosuchhost.invalid:6379"), 20),
        address_case(33, "garbage", plain_address("garbage"), 20),
        address_case(34, "slow_tcp", slow_tcp, 20),
        address_case(35, "http_server", http_server, 20),
    ]
    for name, value in [("max_concurrent_0", "0"), ("max_concurrent_m1", "-1")]:
        cases.append(
            sweep_case(
                36,
                name,
                sweep_text(),
                "error",
                extra=["--backend", "serial", "--max-concurrent", value],
                rcs=(2,),
                hint=True,
            )
        )
    cases.append(
        sweep_case(
            37,
            "ray_one",
            sweep_text(grid={"hyperparams.learning_rate": [0.001, 0.01]}),
            "runs",
            extra=["--backend", "ray", "--max-concurrent", "1"],
            ray=True,
        )
    )
    cases.append(sweep_case(38, "cpus_1000_serial", sweep_text(cpus_per_trial=1000), "runs"))
    cases.append(
        sweep_case(
            38,
            "cpus_1000_ray",
            sweep_text(cpus_per_trial=1000),
            "error",
            extra=["--backend", "ray"],
            ray=True,
            timeout=150,
        )
    )
    cases.append(row39_large_sweep())
    cases.append(row40_smaller_grid())
    cases.append(row41_ray_ctrl_c())
    cases.append(row43_two_sweeps())
    return cases


def row39_large_sweep() -> Case:
    def fn(ctx: Context) -> list[Result]:
        grid = {"hyperparams.learning_rate": [round(1e-4 * (i + 1), 6) for i in range(100)]}
        ctx.write("sw/big.yaml", sweep_text(grid=grid, seeds=list(range(100))))
        r = ctx.start("sweep", "sw/big.yaml", "--out", "out/sw/big", "--backend", "serial")
        out = ctx.dir / "out" / "sw" / "big"
        said = wait_for(lambda: bool(r.output_so_far().strip()) or not r.alive(), 90, 0.5)
        refused = not r.alive()
        r.signal(signal.SIGINT)
        p = r.wait(120)
        if refused:
            verdict, reason = judge_error(p, None, tree(out))
            return [Result("10,000 trials", verdict, "refused: " + reason, p.wall)]
        if said:
            first = (p.out + p.err).strip().splitlines()[0]
            return [Result("10,000 trials", CLEAN, f"progress within 90 s: {short(first)}", p.wall)]
        return [Result("10,000 trials", DEFECT, "nothing printed within 90 s", p.wall)]

    return Case(39, "a sweep of 10,000 trials", fn, solo=True)


def row40_smaller_grid() -> Case:
    def fn(ctx: Context) -> list[Result]:
        lr = "hyperparams.learning_rate"
        ctx.write("sw/grid2.yaml", sweep_text(grid={lr: [0.001, 0.01]}, seeds=[1]))
        first = ctx.rs("sweep", "sw/grid2.yaml", "--out", "out/sw/g", "--backend", "serial")
        out = ctx.dir / "out" / "sw" / "g"
        if first.rc != 0:
            return [
                Result("smaller grid", SKIPPED, f"the first sweep failed: {judge_runs(first)[1]}", first.wall)
            ]
        import pandas as pd

        before_trials = set(pd.read_csv(out / "trials.csv")["trial"])
        before = tree(out)
        ctx.write("sw/grid2.yaml", sweep_text(grid={lr: [0.001]}, seeds=[1]))
        p = ctx.rs("sweep", "sw/grid2.yaml", "--out", "out/sw/g", "--backend", "serial")
        if p.rc != 0:
            verdict, reason = judge_error(p, before, tree(out))
            return [Result("smaller grid", verdict, "refused: " + reason, p.wall)]
        after_trials = set(pd.read_csv(out / "trials.csv")["trial"])
        lost = sorted(before_trials - after_trials)
        if lost:
            return [Result("smaller grid", DEFECT, f"rc 0; trials.csv dropped finished {lost}", p.wall)]
        return [Result("smaller grid", CLEAN, "rc 0; trials.csv keeps every finished trial", p.wall)]

    return Case(40, "rerun a finished sweep with a smaller grid", fn)


def row41_ray_ctrl_c() -> Case:
    def fn(ctx: Context) -> list[Result]:
        import yaml

        ctx.write("sw/intr.yaml", yaml.safe_dump(INTR))
        results = []
        args = ("sweep", "sw/intr.yaml", "--out", "out/sw/ray_intr", "--backend", "ray")
        for attempt in range(3):
            before = ray_processes()
            r = ctx.start(*args, memory=False)
            if not interrupt_when(r, r"trial .*\(\d+/4 done\)|Started a local Ray", RUN_TIMEOUT):
                p = r.wait(1)
                results.append(
                    Result(f"SIGINT try {attempt + 1}", SKIPPED, f"ended first (rc {p.rc})", p.wall)
                )
                continue
            p = r.wait(120)
            time.sleep(5)
            orphans = ray_processes() - before
            ok = p.rc == 130 and "Traceback" not in p.text and not orphans
            why = f"rc {p.rc}; {len(orphans)} Ray processes left" + (
                "" if p.rc == 130 else f": {short(last_trace_line(p.err))}"
            )
            results.append(Result(f"SIGINT try {attempt + 1}", CLEAN if ok else DEFECT, why, p.wall))
        rerun = ctx.rs(*args, memory=False)
        verdict, reason = judge_runs(rerun, [ctx.dir / "out/sw/ray_intr/summary.csv"])
        return [
            Result(
                "Ctrl-C x3",
                DEFECT if any(r.verdict == DEFECT for r in results) else CLEAN,
                "; ".join(f"{r.case}: {r.reason}" for r in results),
                sum(r.seconds for r in results),
            ),
            Result("rerun after", verdict, reason, rerun.wall, row=42),
        ]

    return Case(
        41,
        "Ray sweep intr.yaml, SIGINT to the group x3, rerun (row 42)",
        fn,
        count=2,
        ray=True,
        solo=True,
        also=(42,),
    )


def progress_rows_consistent(folder: Path) -> str:
    """'' if every progress.csv under ``folder`` has as many fields per row as its header."""
    for path in folder.rglob("progress.csv"):
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        if rows and any(len(r) != len(rows[0]) for r in rows[1:]):
            bad = next(len(r) for r in rows[1:] if len(r) != len(rows[0]))
            return f"{path.relative_to(folder)}: a {bad}-field row under a {len(rows[0])}-column header"
    return ""


def row43_two_sweeps() -> Case:
    def fn(ctx: Context) -> list[Result]:
        ctx.write("sw/two.yaml", sweep_text(grid={"hyperparams.learning_rate": [0.001, 0.01]}, seeds=[1, 2]))
        args = ("sweep", "sw/two.yaml", "--out", "out/sw/two", "--backend", "serial")
        a, b = ctx.start(*args), ctx.start(*args)
        pa, pb = a.wait(RUN_TIMEOUT), b.wait(RUN_TIMEOUT)
        ran = [int(m.group(1)) if (m := re.search(r"ran (\d+) trials", p.out)) else 0 for p in (pa, pb)]
        broken = progress_rows_consistent(ctx.dir / "out" / "sw" / "two")
        rcs = (pa.rc, pb.rc)
        why = f"rc {rcs[0]} and {rcs[1]}; ran {ran[0]} and {ran[1]} trials"
        if "Traceback" in pa.text + pb.text:
            return [Result("two sweeps", DEFECT, why + "; a traceback", max(pa.wall, pb.wall))]
        if broken:
            return [Result("two sweeps", DEFECT, f"{why}; {broken}", max(pa.wall, pb.wall))]
        wall = max(pa.wall, pb.wall)
        if 0 not in rcs:
            return [Result("two sweeps", DEFECT, why + "; neither finished", wall)]
        if sum(ran) > 4:
            return [Result("two sweeps", DEFECT, why + "; trials ran twice", wall)]
        if rcs == (0, 0):  # the second waited for the first, then found every trial done
            return [Result("two sweeps", CLEAN, why, wall)]
        loser = pb if pa.rc == 0 else pa
        lines = loser.err_lines()
        if len(lines) != 1:
            return [Result("two sweeps", DEFECT, f"{why}; the refusal has {len(lines)} lines", wall)]
        return [Result("two sweeps", CLEAN, f"{why}; {short(lines[-1])}", wall)]

    return Case(43, "two serial sweeps into one --out at once", fn, solo=True)


# -- planners, entity slots, scaling -------------------------------------------------------------


def planner_case(row: int, name: str, args: Sequence[str], expect: str, **kwargs) -> Case:
    def fn(ctx: Context) -> list[Result]:
        out = ctx.dir / "out" / "pl" / name
        p = ctx.rs(
            "eval",
            *args,
            "--seeds",
            "10",
            "--problems",
            "3",
            "--out",
            f"out/pl/{name}",
            "--no-progress",
            timeout=ERROR_TIMEOUT if expect == "error" else RUN_TIMEOUT,
        )
        verdict, reason = judge(expect, p, None, out, [out / "summary.csv"], **kwargs)
        return [Result(name, verdict, reason, p.wall)]

    return Case(row, f"eval {' '.join(args)}", fn)


def rows_planners() -> list[Case]:
    mpc = ["--domain", "dynamic", "--policy", "mpc"]
    options = {
        "unknown_key": "nosuch=1",
        "abc": "candidates=abc",
        "candidates_0": "candidates=0",
        "candidates_m4": "candidates=-4",
        "horizon_0": "horizon=0",
        "horizon_15": "horizon=1.5",
        "horizon_nan": "horizon=nan",
        "horizon_inf": "horizon=inf",
        "elite_0": "elite_fraction=0",
        "elite_2": "elite_fraction=2",
        "cem_m1": "cem_iterations=-1",
        "rollout": "rollout=nosuch",
        "hold_0": "hold=0",
        "commit_0": "commit=0",
        "terminal": "terminal_weight=-1e308",
        "no_equals": "candidates",
        "equals_5": "=5",
    }
    cases = [
        planner_case(44, n, [*mpc, "--planner-option", o], "error", rcs=(2,), hint=True)
        for n, o in options.items()
    ]
    for name, policy, option in [
        ("orca_horizon_0", "orca", "time_horizon=0"),
        ("orca_horizon_m1", "orca", "time_horizon=-1"),
        ("orca_chasers", "orca", "chasers=maybe"),
        ("greedy_headings_0", "greedy", "headings=0"),
        ("greedy_headings_m1", "greedy", "headings=-1"),
    ]:
        args = ["--domain", "dynamic", "--policy", policy, "--planner-option", option]
        cases.append(planner_case(44, name, args, "error", rcs=(2,), hint=True))
    # --planner-option without a planner is a flag given without the flag it goes with: exit
    # status 1, naming it, as every such pair of flags (docs/cli.md, "Bad input")
    args = ["--domain", "dynamic", "--policy", "baseline", "--planner-option", "candidates=5"]
    cases.append(planner_case(44, "on_baseline", args, "error", rcs=(1,)))
    cases.append(
        planner_case(45, "candidates_1e6", [*mpc, "--planner-option", "candidates=1000000"], "error")
    )
    cases.append(interrupted_eval(46, "mpc_horizon_10000", [*mpc, "--planner-option", "horizon=10000"], 30))
    cases.append(interrupted_eval(46, "mpc_problems_100000", [*mpc, "--problems", "100000"], 30))
    for name, args in [
        ("slots_nosuch", ["--entity-slots", "nosuch"]),
        ("slots_5", ["--entity-slots", "5"]),
        ("slots_empty", ["--entity-slots", ""]),
        ("slots_all_baseline", ["--entity-slots", "all", "--policy", "baseline"]),
    ]:
        cases.append(planner_case(47, name, ["--domain", "agile", *args], "error"))
    cases.append(slots_all_mlp())
    return cases


def slots_all_mlp() -> Case:
    def fn(ctx: Context) -> list[Result]:
        model = ctx.fixtures.mlp_model()
        out = ctx.dir / "out" / "pl" / "slots_mlp"
        p = ctx.rs(
            "eval",
            "--domain",
            "agile",
            "--model",
            str(model),
            "--entity-slots",
            "all",
            "--seeds",
            "10",
            "--problems",
            "3",
            "--out",
            "out/pl/slots_mlp",
            "--no-progress",
            timeout=ERROR_TIMEOUT,
        )
        verdict, reason = judge_error(p, None, tree(out))
        return [Result("slots_all_mlp", verdict, reason, p.wall)]

    return Case(47, "--entity-slots all with an MLP model", fn)


def interrupted_eval(
    row: int, name: str, args: Sequence[str], after: float | Sequence[float], sig: int = signal.SIGINT
) -> Case:
    """Starts an eval, sends Ctrl-C to its group after ``after`` s (each, one run per time):
    rc 130, nothing written."""
    times = [after] if isinstance(after, (int, float)) else list(after)

    def once(ctx: Context, t: float, k: int) -> Result:
        out = ctx.dir / "out" / "int" / f"{name}_{k}"
        base = [] if "--problems" in args else ["--problems", "3"]
        base += [] if "--seeds" in args else ["--seeds", "10"]
        r = ctx.start("eval", *args, *base, "--out", str(out.relative_to(ctx.dir)), "--no-progress")
        time.sleep(t)
        if not r.alive():
            p = r.wait(1)
            return Result(name, SKIPPED, f"finished before the signal at {t:.0f} s (rc {p.rc})", p.wall)
        r.signal(sig)
        p = r.wait(120)
        verdict, reason = judge_error(p, None, tree(out), rcs=(130,))
        return Result(name, verdict, f"Ctrl-C at {t:.0f} s: {reason}", p.wall)

    def fn(ctx: Context) -> list[Result]:
        each = [once(ctx, t, k) for k, t in enumerate(times)]
        worst = next((r for v in (DEFECT, SKIPPED) for r in each if r.verdict == v), each[0])
        reason = "; ".join(r.reason for r in each)
        return [Result(name, worst.verdict, reason, sum(r.seconds for r in each))]

    when = "/".join(f"{t:.0f}" for t in times)
    return Case(row, f"eval {' '.join(args)}, Ctrl-C at {when} s", fn, solo=True)


def scaling_case(row: int, name: str, args: Sequence[str], expect: str, **kwargs) -> Case:
    def fn(ctx: Context) -> list[Result]:
        ctx.write("y/delay_huge.yaml", "obstacle_motion: chase\nobstacle_delay: 1000000000\n")
        out = ctx.dir / "out" / "sc" / name
        defaults = {
            "--policy": "baseline",
            "--seeds": "10",
            "--problems": "1",
            "--extra": "none",
            "--agents": "1",
            "--opponents": "5",
        }
        given = set(args)
        flat = [x for k, v in defaults.items() if k not in given for x in (k, v)]
        p = ctx.rs(
            "scaling",
            *args,
            *flat,
            "--out",
            f"out/sc/{name}",
            "--no-progress",
            timeout=ERROR_TIMEOUT if expect == "error" else RUN_TIMEOUT,
        )
        verdict, reason = judge(expect, p, None, out, [out / "scaling.csv"], **kwargs)
        if verdict == CLEAN and name == "agents_100000" and "skip" not in p.text.lower():
            verdict, reason = DEFECT, "finished without saying the cell was skipped"
        return [Result(name, verdict, reason, p.wall)]

    return Case(row, f"scaling {' '.join(args)}", fn)


def rows_scaling() -> list[Case]:
    E = "error"
    cases = [
        scaling_case(48, n, a, E, rcs=(2,))
        for n, a in [
            ("agents_0", ["--agents", "0"]),
            ("opponents_m1", ["--opponents", "-1"]),
            ("agents_11", ["--agents", "1,1"]),
            ("agents_empty", ["--agents", ""]),
            ("opponents_0", ["--opponents", "0"]),
            ("jobs_0", ["--jobs", "0"]),
            ("extra_nosuch", ["--extra", "nosuch"]),
            ("extra_empty", ["--extra", ""]),
            ("planner_option", ["--planner-option", "candidates=5"]),
        ]
    ]
    cases.append(scaling_case(49, "agents_100000", ["--agents", "100000"], "runs"))
    cases.append(scaling_case(49, "jobs_1000", ["--jobs", "1000", "--agents", "1,2"], "runs"))
    cases.append(scaling_grid_ctrl_c())
    cases.append(scaling_case(50, "base_delay_huge", ["--base", "y/delay_huge.yaml"], E))
    return cases


def scaling_grid_ctrl_c() -> Case:
    def fn(ctx: Context) -> list[Result]:
        counts = ",".join(str(i) for i in range(1, 201))
        out = ctx.dir / "out" / "sc" / "grid200"
        r = ctx.start(
            "scaling",
            "--policy",
            "baseline",
            "--agents",
            counts,
            "--opponents",
            counts,
            "--seeds",
            "10",
            "--problems",
            "1",
            "--extra",
            "none",
            "--out",
            "out/sc/grid200",
            "--no-progress",
        )
        time.sleep(30)
        if not r.alive():
            # 40,000 cells are more than a scaling grid may have: refused up front in one
            # line, with nothing written, is what a bounded grid should give
            p = r.wait(1)
            if p.rc == 0:
                return [Result("200x200", DEFECT, "finished before Ctrl-C (rc 0)", p.wall)]
            verdict, reason = judge_error(p, None, tree(out), rcs=(1, 2))
            return [Result("200x200", verdict, "refused before Ctrl-C: " + reason, p.wall)]
        r.signal(signal.SIGINT)
        p = r.wait(120)
        verdict, reason = judge_error(p, None, tree(out), rcs=(130,))
        return [Result("200x200", verdict, "Ctrl-C at 30 s: " + reason, p.wall)]

    return Case(49, "scaling 200x200 grid, Ctrl-C", fn, solo=True)


# -- library rows -------------------------------------------------------------------------------


def rows_library() -> list[Case]:
    z2 = "np.zeros(2, np.float32)"
    pettingzoo = [
        ("domain nosuch", "raise", "P('nosuch')"),
        ("domain 5", "raise", "P(5)"),
        ("bad render_mode", "raise", "P('simple', render_mode='nosuch')"),
        ("step before reset", "raise", f"P('simple').step({{'agent_0': {z2}}})"),
        ("NaN action", "either", "e = pz(); e.step(acts(e, np.array([np.nan, 0.0], np.float32)))"),
        ("inf action", "either", "e = pz(); e.step(acts(e, np.array([np.inf, 0.0], np.float32)))"),
        ("shape (3,)", "raise", "e = pz(); e.step(acts(e, np.zeros(3, np.float32)))"),
        ("shape (2, 2)", "raise", "e = pz(); e.step(acts(e, np.zeros((2, 2), np.float32)))"),
        ("shape [0.0]", "raise", "e = pz(); e.step(acts(e, [0.0]))"),
        ("a string", "raise", "e = pz(); e.step(acts(e, 'x'))"),
        ("a missing agent", "either", f"e = pz(); e.step(acts(e, {z2}, e.agents[1:]))"),
        ("an unknown agent", "raise", f"e = pz(); e.step({{**acts(e, {z2}), 'nosuch': {z2}}})"),
        ("{}", "either", "e = pz(); e.step({})"),
        ("None", "raise", "e = pz(); e.step(None)"),
        ("1e30", "either", "e = pz(); e.step(acts(e, np.array([1e30, 1e30], np.float32)))"),
        ("problem -1", "raise", "P('dynamic').reset(seed=1, options={'problem': -1})"),
        ("problem 'x'", "raise", "P('dynamic').reset(seed=1, options={'problem': 'x'})"),
        ("seed -5", "raise", "P('dynamic').reset(seed=-5)"),
        ("seed 2**70", "either", "P('dynamic').reset(seed=2**70)"),
        ("unknown option", "either", "P('dynamic').reset(seed=1, options={'nosuch': 1})"),
        ("step after all done, {}", "either", "e = finish(pz('simple')); e.step({})"),
        ("step after all done, actions", "either", f"e = finish(pz('simple')); e.step({{'agent_0': {z2}}})"),
    ]
    team = [
        ("n_envs 0", "raise", "make_team_vec_env('dynamic', n_envs=0, seed=10)"),
        ("n_envs -2", "raise", "make_team_vec_env('dynamic', n_envs=-2, seed=10)"),
        ("a bad team", "raise", "make_team_vec_env('dynamic', n_envs=1, seed=10, team='nosuch')"),
        (
            "opponents, built-in domain",
            "raise",
            "make_team_vec_env('dynamic', n_envs=1, seed=10, team='opponents')",
        ),
        ("seed -1", "raise", "make_team_vec_env('dynamic', n_envs=1, seed=-1).reset()"),
    ]
    vec = [
        ("make_vec_env n_envs 0", "raise", "make_vec_env('simple', n_envs=0)"),
        ("make_vec_env n_envs -1", "raise", "make_vec_env('simple', n_envs=-1)"),
        ("make_vec_env CartPole-v1", "raise", "make_vec_env('CartPole-v1', n_envs=1)"),
        ("make_vec_env Nope", "raise", "make_vec_env('Nope', n_envs=1)"),
        (
            "make_vec_env prefixed id",
            "either",
            "make_vec_env('sb3_robosoccer:RoboSoccer-v0', n_envs=1)",
        ),
        ("make_vec_env None", "raise", "make_vec_env(None, n_envs=1)"),
        ("make_vec_env 123", "raise", "make_vec_env(123, n_envs=1)"),
        ("make_vec_env ''", "raise", "make_vec_env('', n_envs=1)"),
        (
            "gym.make_vec 0",
            "raise",
            "gym.make_vec('RoboSoccer-v0', 0, vectorization_mode='vector_entry_point')",
        ),
        (
            "gym.make_vec -3",
            "raise",
            "gym.make_vec('RoboSoccer-v0', -3, vectorization_mode='vector_entry_point')",
        ),
        ("gym.make_vec nosuch", "raise", "gym.make_vec('RoboSoccerNosuch-v0', 2)"),
        ("vec step (3, 2)", "raise", "vec().step(np.zeros((3, 2), np.float32))"),
        ("vec step (2, 3)", "raise", "vec().step(np.zeros((2, 3), np.float32))"),
        ("vec step NaN", "either", "vec().step(np.full((2, 2), np.nan, np.float32))"),
        ("vec step a string", "raise", "vec().step('x')"),
        ("vec step None", "raise", "vec().step(None)"),
        (
            "vec step before reset",
            "either",
            "make_vec_env('simple', n_envs=2).step(np.zeros((2, 2), np.float32))",
        ),
        ("vec seed -1", "either", "make_vec_env('simple', n_envs=2, seed=-1).reset()"),
        ("vec env_method nosuch", "raise+AttributeError", "vec().env_method('nosuch')"),
        ("gym step before reset", "raise", "gym.make('RoboSoccer-v0').step(np.zeros(2, np.float32))"),
        (
            "gym step shape (3,)",
            "raise",
            "e = gym.make('RoboSoccer-v0'); e.reset(seed=1); e.step(np.zeros(3, np.float32))",
        ),
        ("gym step a string", "raise", "e = gym.make('RoboSoccer-v0'); e.reset(seed=1); e.step('x')"),
        ("gym reset seed -1", "raise", "gym.make('RoboSoccer-v0').reset(seed=-1)"),
        (
            "gym reset problem -1",
            "raise",
            "gym.make('RoboSoccer-v0').reset(seed=1, options={'problem': -1})",
        ),
        (
            "gym vector step (3, 2)",
            "raise",
            "v = gym.make_vec('RoboSoccer-v0', 2, vectorization_mode='vector_entry_point'); "
            "v.reset(seed=1); "
            "v.step(np.zeros((3, 2), np.float32))",
        ),
    ]
    tracker = [
        ("gain 0", "raise", "EntityTracker(gain=0)"),
        ("gain -1", "raise", "EntityTracker(gain=-1)"),
        ("gain NaN", "raise", "EntityTracker(gain=float('nan'))"),
        ("gain 1.5", "raise", "EntityTracker(gain=1.5)"),
        ("gain 'x'", "raise", "EntityTracker(gain='x')"),
        ("coast -1", "raise", "EntityTracker(coast=-1)"),
        ("coast 1.5", "raise", "EntityTracker(coast=1.5)"),
        ("coast None", "raise", "EntityTracker(coast=None)"),
        ("call (2, 44)", "raise", "EntityTracker()(np.zeros((2, 44), np.float32))"),
        ("call (26,)", "raise", "EntityTracker()(np.zeros(26, np.float32))"),
    ]
    ext = [
        (
            "World step without opponent actions",
            "raise",
            "w = World(EXT); w.reset(1, [0]); w.step(np.zeros((1, 2, 2)))",
        ),
        (
            "World opponent actions (1, 3, 2)",
            "raise",
            "w = World(EXT); w.reset(1, [0]); "
            "w.step(np.zeros((1, 2, 2)), obstacle_actions=np.zeros((1, 3, 2)))",
        ),
        (
            "World opponent actions on a built-in domain",
            "either",
            "w = World('dynamic'); w.reset(1, [0]); "
            "w.step(np.zeros((1, 3, 2)), obstacle_actions=np.zeros((1, 10, 2)))",
        ),
        (
            "World opponent actions NaN",
            "either",
            "w = World(EXT); w.reset(1, [0]); "
            "w.step(np.zeros((1, 2, 2)), obstacle_actions=np.full((1, 2, 2), np.nan))",
        ),
        (
            "PettingZoo without the opponents' actions",
            "either",
            f"e = pz(EXT); e.step(acts(e, {z2}, [a for a in e.agents if a.startswith('agent')]))",
        ),
        (
            "PettingZoo opponent action shape (3,)",
            "raise",
            f"e = pz(EXT); e.step({{**acts(e, {z2}), e.agents[-1]: np.zeros(3, np.float32)}})",
        ),
        ("PettingZoo observation_space of nosuch", "raise", "pz(EXT).observation_space('nosuch')"),
        ("make_vec_env(external)", "either", "make_vec_env(EXT, n_envs=2).reset()"),
        (
            "make_vec_env(external) step (2, 3)",
            "raise",
            "v = make_vec_env(EXT, n_envs=2); v.reset(); v.step(np.zeros((2, 3), np.float32))",
        ),
        ("gym.make(domain=external)", "either", "gym.make('RoboSoccer-v0', domain=EXT).reset(seed=1)"),
        (
            "team VecEnv opponents step (2, 3)",
            "raise",
            "v = make_team_vec_env(EXT, n_envs=1, seed=1, team='opponents'); v.reset(); "
            "v.step(np.zeros((2, 3)))",
        ),
    ]
    return [
        api_case(51, "PettingZoo misuse", pettingzoo),
        api_case(52, "make_team_vec_env misuse", team),
        api_case(
            53,
            "make_team_vec_env n_envs=1.5",
            [("n_envs 1.5", "raise", "make_team_vec_env('dynamic', n_envs=1.5, seed=10)")],
        ),
        api_case(54, "make_vec_env / gym.make_vec / vector and single-env misuse", vec),
        api_case(55, "EntityTracker misuse", tracker),
        api_case(56, "external-domain misuse", ext),
    ]


def rows_tracking_models() -> list[Case]:
    settings = {
        57: {
            "gain_0": ({"gain": 0}, "error"),
            "gain_m05": ({"gain": -0.5}, "error"),
            "gain_2": ({"gain": 2}, "error"),
            "gain_fast": ({"gain": "fast"}, "error"),
            "coast_m1": ({"coast": -1}, "error"),
            "coast_25": ({"coast": 2.5}, "error"),
            "unknown_key": ({"nosuch": 1}, "error"),
            "a_list": ([0.2, 3], "error"),
            "a_string": ("fast", "error"),
            "empty": ({}, "runs"),
        },
        58: {"coast_str": ({"coast": "3"}, "error")},
        59: {
            "gain_null": ({"gain": None}, "error"),
            "coast_null": ({"coast": None}, "error"),
            "bare_5": (5, "error"),
            "coast_1e30": ({"coast": 1e30}, "error"),
        },
    }
    cases = []
    for row, named in settings.items():
        for name, (value, expect) in named.items():
            cases.append(tracking_case(row, name, value, expect))
    return cases


def tracking_case(row: int, name: str, value: object, expect: str) -> Case:
    def fn(ctx: Context) -> list[Result]:
        model = ctx.fixtures.tracking_models({f"trk_{name}": {"value": value}})[f"trk_{name}"]
        out = ctx.dir / "out" / "trk" / name
        p = ctx.rs(
            "eval",
            "--model",
            str(model),
            "--domain",
            "agile_partial",
            "--seeds",
            "10",
            "--problems",
            "2",
            "--out",
            f"out/trk/{name}",
            "--no-progress",
            timeout=ERROR_TIMEOUT if expect == "error" else RUN_TIMEOUT,
        )
        needs = [model.name] + (["'3'"] if row == 58 else [])
        verdict, reason = judge(expect, p, None, out, [out / "summary.csv"], needs=needs)
        return [Result(name, verdict, reason, p.wall)]

    return Case(row, f"model zip robosoccer_tracking={value!r}", fn)


# -- concurrency, signals, --force ---------------------------------------------------------------


def row60_two_evals() -> list[Case]:
    def make(label: str, first: Sequence[str], second: Sequence[str], sizes: tuple[int, int]) -> Case:
        def fn(ctx: Context) -> list[Result]:
            common = ["--domain", "dynamic", "--out", "out/both", "--no-progress"]
            a = ctx.start("eval", *first, *common)
            b = ctx.start("eval", *second, *common)
            pa, pb = a.wait(RUN_TIMEOUT), b.wait(RUN_TIMEOUT)
            rcs = (pa.rc, pb.rc)
            wrote = [("wrote" in p.out) for p in (pa, pb)]
            why = f"rc {rcs[0]} and {rcs[1]}"
            if "Traceback" in pa.text + pb.text:
                return [Result(label, DEFECT, why + "; a traceback", 0)]
            if all(wrote):
                return [Result(label, DEFECT, why + "; both said 'wrote' into one folder", 0)]
            if sum(wrote) != 1:
                return [Result(label, DEFECT, why + f"; {sum(wrote)} wrote", 0)]
            winner = 0 if wrote[0] else 1
            loser = (pb, pa)[winner]
            episodes = ctx.dir / "out" / "both" / "episodes.csv"
            n = sum(1 for _ in open(episodes)) - 1 if episodes.exists() else -1
            if n != sizes[winner]:
                return [
                    Result(
                        label,
                        DEFECT,
                        why + f"; episodes.csv has {n} rows, the winner wrote {sizes[winner]}",
                        0,
                    )
                ]
            if len(loser.err_lines()) != 1:
                return [Result(label, DEFECT, why + f"; the refusal has {len(loser.err_lines())} lines", 0)]
            return [Result(label, CLEAN, f"{why}; {short(loser.err_lines()[-1])}", max(pa.wall, pb.wall))]

        return Case(60, f"two evals into one --out at once: {label}", fn, solo=True)

    base = ["--policy", "baseline", "--seeds", "10", "--problems", "200"]
    untrained = ["--policy", "untrained", "--seeds", "10,11", "--problems", "200"]
    return [
        make("baseline + untrained", base, untrained, (200, 400)),
        make("equal size", base, base, (200, 200)),
    ]


def row61_train_kill_resume() -> Case:
    def fn(ctx: Context) -> list[Result]:
        args = [
            "train",
            "--config",
            "paper",
            "--steps",
            "3000",
            "--set",
            "checkpoint_every=500",
            "--no-progress",
        ]
        r = ctx.start(*args, "--out", "out/killed")
        run_dir = ctx.dir / "out" / "killed"
        got = wait_for(
            lambda: len(list((run_dir / "checkpoints").glob("*.state.pkl"))) >= 2 or not r.alive(),
            RUN_TIMEOUT,
            0.1,
        )
        time.sleep(1.0)
        if not got or not r.alive():
            p = r.wait(1)
            return [
                Result("SIGKILL + --resume", SKIPPED, f"ended before two checkpoints (rc {p.rc})", p.wall)
            ]
        r.signal(signal.SIGKILL)
        r.wait(30)
        resumed = ctx.rs("train", "--resume", "out/killed", "--no-progress")
        whole = ctx.rs(*args, "--out", "out/whole")
        verdict, reason = judge_runs(resumed, [run_dir / "model.zip"])
        if verdict == CLEAN:
            import pandas as pd

            progress = pd.read_csv(run_dir / "progress.csv")
            reference = pd.read_csv(ctx.dir / "out" / "whole" / "progress.csv") if whole.rc == 0 else None
            problems = []
            if reference is None:
                problems.append(f"the uninterrupted run failed: {judge_runs(whole)[1]}")
            else:
                column = "time/iterations"
                if set(progress.columns) != set(reference.columns):
                    problems.append("progress.csv has other columns than an uninterrupted run's")
                elif column in progress and list(progress[column]) != list(reference[column]):
                    problems.append(
                        f"{column} {short(str(list(progress[column])), 80)} differs from an uninterrupted "
                        f"run's {short(str(list(reference[column])), 80)}"
                    )
                if _weights(run_dir) != _weights(ctx.dir / "out" / "whole"):
                    problems.append("weights differ from an uninterrupted run")
            verdict = DEFECT if problems else CLEAN
            reason = "; ".join(problems) or (
                "resumed; progress.csv rows as an uninterrupted run's; weights identical"
            )
        return [Result("SIGKILL + --resume", verdict, reason, resumed.wall + whole.wall)]

    return Case(61, "train 3000 steps, SIGKILL after 2 checkpoints, --resume", fn, solo=True)


def _weights(run_dir: Path) -> str:
    with zipfile.ZipFile(run_dir / "model.zip") as z:
        return hashlib.sha1(z.read("policy.pth")).hexdigest()


def row62_train_faults() -> Case:
    def fn(ctx: Context) -> list[Result]:
        results = []
        args = [
            "train",
            "--config",
            "paper",
            "--steps",
            "3000",
            "--set",
            "checkpoint_every=500",
            "--no-progress",
        ]
        for t in (3, 5, 6):
            name = f"kill_{t}s"
            r = ctx.start(*args, "--out", f"out/{name}")
            time.sleep(t)
            r.signal(signal.SIGKILL)
            r.wait(30)
            resumed = ctx.rs("train", "--resume", f"out/{name}", "--no-progress")
            if resumed.rc == 0:
                verdict, reason = judge_runs(resumed, [ctx.dir / "out" / name / "model.zip"])
            else:
                verdict, reason = judge_error(
                    resumed, tree(ctx.dir / "out" / name), tree(ctx.dir / "out" / name)
                )
            results.append(Result(f"SIGKILL at {t} s, --resume", verdict, reason, resumed.wall + t))
        # truncated checkpoints: copies of a run killed after two checkpoints
        source = ctx.dir / "out" / "two_ckpt"
        r = ctx.start(*args, "--out", "out/two_ckpt")
        wait_for(
            lambda: len(list((source / "checkpoints").glob("*.state.pkl"))) >= 2 or not r.alive(),
            RUN_TIMEOUT,
            0.1,
        )
        r.signal(signal.SIGKILL)
        r.wait(30)
        for suffix in (".zip", ".state.pkl"):
            copy = ctx.dir / "out" / f"trunc{suffix.replace('.', '_')}"
            shutil.copytree(source, copy)
            last = sorted((copy / "checkpoints").glob(f"step_*{suffix}"))
            if not last:
                results.append(Result(f"truncated {suffix}", SKIPPED, "no checkpoint was written", 0))
                continue
            data = last[-1].read_bytes()
            last[-1].write_bytes(data[: len(data) // 2])
            p = ctx.rs("train", "--resume", str(copy.relative_to(ctx.dir)), "--no-progress")
            if p.rc == 0:
                verdict, reason = judge_runs(p, [copy / "model.zip"])
                reason = "resumed from the checkpoint before: " + reason
            else:
                # the checkpoint is the pair step_N.zip + step_N.state.pkl: naming either will do
                verdict, reason = judge_error(p, None, None, needs=[last[-1].name.split(".")[0]])
            results.append(Result(f"truncated checkpoint {suffix}", verdict, reason, p.wall))
        r = ctx.start(*args, "--out", "out/sigint")
        wait_for(lambda: (ctx.dir / "out/sigint/checkpoints").exists() or not r.alive(), RUN_TIMEOUT, 0.1)
        time.sleep(2)
        r.signal(signal.SIGINT)
        first = r.wait(120)
        resumed = ctx.rs("train", "--resume", "out/sigint", "--no-progress")
        ok = first.rc == 130 and resumed.rc == 0 and "Traceback" not in first.text + resumed.text
        why = f"SIGINT: rc {first.rc}; --resume: rc {resumed.rc}" + (
            "" if resumed.rc == 0 else f": {short(last_trace_line(resumed.err))}"
        )
        results.append(Result("SIGINT + --resume", CLEAN if ok else DEFECT, why, first.wall + resumed.wall))
        return results

    return Case(
        62, "train SIGKILL at 3/5/6 s; truncated .zip / .pkl; SIGINT + resume", fn, count=6, solo=True
    )


def row63_eval_sigint() -> list[Case]:
    # the embedded model on 3 x 3000 problems of the large domain: still running at 14 s
    # (the baseline finishes 3000 problems in a few seconds)
    big = ["--domain", "large", "--policy", "model", "--seeds", "10,11,12", "--problems", "3000"]
    cases = [
        interrupted_eval(63, "sigint_9_14", big, (9, 14)),
        interrupted_eval(63, "sigint_11_traj", [*big, "--trajectories"], 11),
    ]

    def rerun(ctx: Context) -> list[Result]:
        args = [
            "eval",
            "--domain",
            "simple",
            "--policy",
            "baseline",
            "--seeds",
            "10",
            "--problems",
            "3",
            "--out",
            "out/done",
            "--no-progress",
        ]
        first = ctx.rs(*args)
        if first.rc != 0:
            return [
                Result("rerun without --force", SKIPPED, f"the first eval failed: {judge_runs(first)[1]}")
            ]
        before = tree(ctx.dir / "out" / "done")
        p = ctx.rs(*args, timeout=ERROR_TIMEOUT)
        verdict, reason = judge_error(p, before, tree(ctx.dir / "out" / "done"))
        return [Result("rerun without --force", verdict, reason, p.wall)]

    cases.append(Case(63, "eval rerun without --force", rerun))
    return cases


def row64_traj_sigint() -> Case:
    def fn(ctx: Context) -> list[Result]:
        out = ctx.dir / "out" / "traj"
        r = ctx.start(
            "eval",
            "--domain",
            "large",
            "--seeds",
            "10",
            "--problems",
            "3000",
            "--trajectories",
            "--policy",
            "baseline",
            "--out",
            "out/traj",
            "--no-progress",
        )
        # Ctrl-C as the first result file is staged (the window where a folder could be half written)
        staged = out / ".robosoccer.staging" / "files"
        hit = wait_for(
            lambda: (staged.is_dir() and any(staged.iterdir())) or not r.alive(), RUN_TIMEOUT, 0.005
        )
        alive = r.alive()
        r.signal(signal.SIGINT)
        p = r.wait(120)
        files = sorted(x.name for x in out.iterdir() if not x.name.startswith(".")) if out.exists() else []
        complete = {"episodes.csv", "summary.csv", "timing.csv", "trajectories.csv"} <= set(files)
        how = "as the first result file was staged" if hit and alive else "after it ended"
        if "Traceback" in p.text:
            return [Result("SIGINT while writing", DEFECT, f"a traceback (rc {p.rc})", p.wall)]
        if files and not complete:
            return [Result("SIGINT while writing", DEFECT, f"Ctrl-C {how}: rc {p.rc}, left {files}", p.wall)]
        state = "all files" if complete else "nothing written"
        return [Result("SIGINT while writing", CLEAN, f"Ctrl-C {how}: rc {p.rc}, {state}", p.wall)]

    return Case(64, "eval large 3000 --trajectories, SIGINT while it writes", fn, solo=True)


def row65_66_force() -> list[Case]:
    simple = [
        "--domain",
        "simple",
        "--policy",
        "baseline",
        "--seeds",
        "10",
        "--problems",
        "3",
        "--no-progress",
    ]

    def keep(ctx: Context) -> list[Result]:
        first = ctx.rs("eval", *simple, "--out", "out/f")
        out = ctx.dir / "out" / "f"
        if first.rc != 0:
            return [
                Result("--force keeps unrelated", SKIPPED, f"the first eval failed: {judge_runs(first)[1]}")
            ]
        ctx.write("out/f/notes.txt", "mine\n")
        ctx.write("out/f/sub/x.txt", "mine\n")
        shutil.copy(out / "episodes.csv", out / "episodes copy.csv")
        mine = {k: tree(out).get(k) for k in ("notes.txt", "sub/x.txt", "episodes copy.csv")}
        p = ctx.rs("eval", *simple, "--out", "out/f", "--force")
        verdict, reason = judge_runs(p, [out / "summary.csv"])
        after = tree(out) or {}
        lost = [k for k, v in mine.items() if after.get(k) != v]
        if verdict == CLEAN and lost:
            verdict, reason = DEFECT, f"--force removed or changed {lost}"
        return [Result("--force keeps unrelated", verdict, reason, p.wall)]

    def stale(label: str, first: Sequence[str], stale_file: str) -> Callable[[Context], list[Result]]:
        def fn(ctx: Context) -> list[Result]:
            p0 = ctx.rs(*first, "--out", "out/s")
            out = ctx.dir / "out" / "s"
            if p0.rc != 0 or not (out / stale_file).exists():
                return [
                    Result(
                        label, SKIPPED, f"the first command did not write {stale_file}: {judge_runs(p0)[1]}"
                    )
                ]
            p = ctx.rs("eval", *simple, "--out", "out/s", "--force")
            verdict, reason = judge_runs(p, [out / "summary.csv"])
            if verdict == CLEAN and (out / stale_file).exists():
                verdict, reason = DEFECT, f"stale {stale_file} kept"
            return [Result(label, verdict, reason, p.wall)]

        return fn

    traj = ["eval", *simple, "--trajectories"]
    compare = ["compare-baseline", "--domain", "simple", "--seeds", "10", "--problems", "3", "--no-progress"]
    return [
        Case(65, "eval --force into a folder with notes.txt, sub/, a copy", keep),
        Case(
            66,
            "eval --force over a --trajectories run",
            stale("over --trajectories", traj, "trajectories.csv"),
        ),
        Case(66, "eval --force over compare-baseline", stale("over compare-baseline", compare, "paired.csv")),
    ]


def all_cases() -> list[Case]:
    return [
        *rows_domain_keys(),
        *rows_train_sets(),
        *rows_sweep_schemas(),
        *rows_sweep_run(),
        *rows_planners(),
        *rows_scaling(),
        *rows_library(),
        *rows_tracking_models(),
        *row60_two_evals(),
        row61_train_kill_resume(),
        row62_train_faults(),
        *row63_eval_sigint(),
        row64_traj_sigint(),
        *row65_66_force(),
    ]


# -- running and reporting -----------------------------------------------------------------------


@dataclass
class Done:
    case: Case
    results: list[Result] = field(default_factory=list)


def run_case(case: Case, index: int, work: Path, fixtures: Fixtures) -> Done:
    case_dir = work / f"row{case.row:02d}_{index:03d}"
    case_dir.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    try:
        results = case.fn(Context(work, case_dir, fixtures))
    except Exception as exc:  # noqa: BLE001 - the replay itself broke: reported, not raised
        why = f"the replay failed: {type(exc).__name__}: {short(str(exc))}"
        results = [Result(f"{case.name} #{i + 1}", SKIPPED, why) for i in range(case.count)]
    for r in results:
        r.seconds = r.seconds or (time.monotonic() - start) / max(1, len(results))
    return Done(case, results)


def parse_rows(text: str | None) -> set[int] | None:
    if text is None:
        return None
    try:
        return {int(x) for x in text.split(",") if x.strip()}
    except ValueError:
        raise ValueError(f"--rows: expected comma-separated row numbers, got {text!r}") from None


def earlier_results(results_dir: Path, replayed: set[int]) -> tuple[list[Done], list[str]]:
    """``--merge``: the cases of the rows not replayed now, and the commands that made them."""
    done: list[Done] = []
    path = results_dir / "cases.csv"
    if path.exists():
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                row = int(r["row"])
                if row not in replayed:
                    case = Case(row, r["input"], lambda ctx: [])
                    done.append(
                        Done(case, [Result(r["case"], r["verdict"], r["reason"], float(r["seconds"]))])
                    )
    readme = results_dir / "README.md"
    text = readme.read_text() if readme.exists() else ""
    found = re.search(r"^```\n(.*?)^```", text, re.M | re.S)
    commands = found.group(1).strip().splitlines() if found and done else []
    return done, commands


def write_reports(done: list[Done], results_dir: Path, commands: Sequence[str]) -> tuple[int, int, int, int]:
    results_dir.mkdir(parents=True, exist_ok=True)
    by_row: dict[int, list[tuple[Case, Result]]] = {}
    for d in done:
        for r in d.results:
            by_row.setdefault(r.row or d.case.row, []).append((d.case, r))
    with open(results_dir / "cases.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["row", "input", "case", "verdict", "reason", "seconds"])
        for row in sorted(by_row):
            for case, r in by_row[row]:
                w.writerow([row, case.name, r.case, r.verdict, r.reason, f"{r.seconds:.1f}"])
    totals = [0, 0, 0, 0]
    lines = []
    with open(results_dir / "replay.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["row", "tried", "clean", "defect", "skipped", "reason"])
        for row in sorted(by_row):
            rs = [r for _, r in by_row[row]]
            n = [len(rs), *(sum(r.verdict == v for r in rs) for v in (CLEAN, DEFECT, SKIPPED))]
            totals = [a + b for a, b in zip(totals, n, strict=True)]
            bad = [f"{r.case}: {r.reason}" for r in rs if r.verdict != CLEAN]
            reason = " | ".join(bad) if bad else rs[0].reason if len(rs) == 1 else "all clean"
            w.writerow([row, *n, reason])
            lines.append((row, n, reason))
    defects = [(row, n, reason) for row, n, reason in lines if n[2] or n[3]]
    readme = [
        "# Replay of the audit of the newer surfaces",
        "",
        "Every input and fault of the audit (`audit-newer-surfaces.md`), replayed with real",
        'processes by `benchmarks/audit_replay.py` and judged by the audit\'s "expected" column',
        "(bad input: a one-line error, no traceback, exit status 1 or 2, nothing written; valid",
        "input: a finished run). `replay.csv` has one line per audit row, `cases.csv` one per input.",
        "",
        "Produced by (from the repository root; each command with its wall time):",
        "",
        "```",
        *commands,
        "```",
        "",
        f"Totals: **{totals[0]} tried, {totals[1]} clean, {totals[2]} defects, {totals[3]} skipped**.",
        "",
    ]
    if defects:
        readme += [
            "Rows with defects or skipped cases:",
            "",
            "| row | tried | clean | defect | skipped | reason |",
            "|---|---|---|---|---|---|",
        ]
        for row, n, reason in defects:
            readme.append(f"| {row} | {n[0]} | {n[1]} | {n[2]} | {n[3]} | {reason.replace('|', '/')} |")
        readme.append("")
    (results_dir / "README.md").write_text("\n".join(readme))
    return tuple(totals)  # type: ignore[return-value]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", help="comma-separated audit rows to replay (default: all)")
    parser.add_argument("--skip-ray", action="store_true", help="leave out the cases that need Ray")
    parser.add_argument(
        "--jobs", type=int, default=2, help="cases at once, where the audit allows (default 2)"
    )
    parser.add_argument(
        "--results", type=Path, default=ROOT / "results" / "audit", help="where the reports go"
    )
    parser.add_argument(
        "--work", type=Path, help="scratch folder (default: a new temporary one, removed after)"
    )
    parser.add_argument("--keep", action="store_true", help="keep the scratch folder")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the earlier results of the rows not replayed now (with --rows)",
    )
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error("--jobs must be >= 1")
    try:
        rows = parse_rows(args.rows)
    except ValueError as exc:
        parser.error(str(exc))
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        # started in the background by a shell without job control: the children would
        # inherit the ignored SIGINT, and a Ctrl-C sent to them would do nothing
        signal.signal(signal.SIGINT, signal.default_int_handler)
    cases = [c for c in all_cases() if rows is None or {c.row, *c.also} & rows]
    if args.list:
        for c in cases:
            print(
                f"row {c.row:2d} x{c.count:2d} {'ray ' if c.ray else ''}{'solo ' if c.solo else ''}{c.name}"
            )
        print(f"{sum(c.count for c in cases)} inputs in {len(cases)} cases")
        return 0
    work = args.work or Path(tempfile.mkdtemp(prefix="audit_replay_"))
    work.mkdir(parents=True, exist_ok=True)
    skipped: list[Done] = []
    if args.skip_ray:
        why = "left out (--skip-ray)"
    elif any(c.ray for c in cases) and not ray_installed(work):
        why = "Ray is not installed (pip install -e '.[distributed]')"
    else:
        why = ""
    if why:
        for c in [c for c in cases if c.ray]:
            rows_of = [c.row, *c.also] + [c.row] * (c.count - 1 - len(c.also))
            results = [Result(f"{c.name} #{i + 1}", SKIPPED, why, row=rows_of[i]) for i in range(c.count)]
            skipped.append(Done(c, results))
        cases = [c for c in cases if not c.ray]
    fixtures = Fixtures(work)
    total = sum(c.count for c in cases)
    print(
        f"replaying {total} inputs in {len(cases)} cases ({args.jobs} at a time, "
        "concurrency and signal cases alone)"
        f"; scratch {work}",
        flush=True,
    )
    done: list[Done] = list(skipped)
    counter = [0]
    lock = threading.Lock()
    start = time.monotonic()

    command = "python benchmarks/audit_replay.py " + " ".join(sys.argv[1:] if argv is None else argv)
    kept: list[Done] = []
    earlier: list[str] = []
    if args.merge:
        replayed = {row for c in cases + [d.case for d in skipped] for row in (c.row, *c.also)}
        kept, earlier = earlier_results(args.results, replayed)

    def write(note: str) -> tuple[int, int, int, int]:
        return write_reports(done + kept, args.results, [*earlier, f"{command.strip()}  # {note}"])

    def report(d: Done) -> None:
        with lock:
            done.append(d)
            for r in d.results:
                counter[0] += 1
                print(
                    f"[{counter[0]:3d}/{total}] row {r.row or d.case.row:2d} {r.case}: {r.verdict}: "
                    f"{short(r.reason, 150)} ({r.seconds:.0f} s)",
                    flush=True,
                )
            # the reports so far, so that a run cut short still leaves its results
            write(
                f"in progress: {counter[0]} of {total} inputs after {(time.monotonic() - start) / 60:.1f} min"
            )

    indexed = list(enumerate(cases))
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(run_case, c, i, work, fixtures) for i, c in indexed if not c.solo]
        for future in as_completed(futures):
            report(future.result())
    for i, c in indexed:
        if c.solo:
            report(run_case(c, i, work, fixtures))
    wall = time.monotonic() - start
    tried, clean, defect, skip = write(f"{wall / 60:.1f} min")
    print(
        f"\n{tried} tried, {clean} clean, {defect} defects, {skip} skipped in {wall / 60:.1f} min;"
        f" wrote {args.results / 'replay.csv'}, {args.results / 'cases.csv'}, {args.results / 'README.md'}"
    )
    for d in sorted(done, key=lambda d: d.case.row):
        for r in d.results:
            if r.verdict == DEFECT:
                print(f"  defect row {r.row or d.case.row} {r.case}: {short(r.reason, 200)}")
    if args.work is None and not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
