"""The benchmark suite behind ``robosoccer bench``: throughput, scaling, memory.

Every section runs in a fresh child process (so its peak memory is its own) pinned to
one core where the platform allows, with numpy and torch on one thread, and reports
medians over repeated timed runs after a warm-up:

- ``env``: env-steps/s of the native batched VecEnv (``make_vec_env``) against SB3's
  ``DummyVecEnv`` of ``RoboSoccerEnv`` for the same domain and number of envs, per
  domain and batch size; the ratio native / dummy.
  The native vector is timed twice: over a few steps right after a reset (the step
  alone), and over runs of one horizon each, which include one automatic reset of every
  sub-environment (problem generation included: the steady state of training).
- ``scaling``: the cost of one batched world step (observations included) as agents
  (1 to 22) and obstacles (10 to 100) grow.
- ``motions``: env-steps/s of the native VecEnv at 1024 worlds of the large domain for
  each opponent motion and observation option (the paper's chase first), and each
  one's cost per step relative to the paper's.
- ``planners`` (optional, minutes): quality and decision time per agent-step of the
  straight-line baseline, the embedded model, ORCA, RRT* (first solution and
  fixed budgets) and RRTConnect on the same problems of every domain.
- ``headroom`` (optional, about half an hour on two cores): the straight line, ORCA,
  RRT*, the true-model MPC and the embedded model on the 300 test problems of every
  built-in domain (:mod:`sb3_robosoccer.experiments.headroom`); cells run on every core, one each.
- ``training`` (optional, minutes, every core): end-to-end training env-steps/s of
  SB3 PPO and BatchMeanREINFORCE at 1024 worlds (``configs/train/*_scale.yaml``).
- ``protocol`` (optional, minutes): wall time of training the paper protocol and of
  ``robosoccer reproduce`` with fewer problems.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["SECTIONS", "median_time", "run_bench"]


def _one_core() -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[var] = "1"
    if hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        except OSError:
            pass
    import torch

    torch.set_num_threads(1)


def median_time(step: Callable[[], object], steps: int, repeats: int) -> tuple[float, float]:
    """Median seconds per call of ``step`` over ``repeats`` runs of ``steps`` calls, and the min."""
    step()  # warm-up
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            step()
        runs.append((time.perf_counter() - start) / steps)
    return statistics.median(runs), min(runs)


def _vec_rate(venv: Any, steps: int, repeats: int) -> float:
    """Median seconds per ``venv.step`` of random actions, from a fresh reset."""
    venv.reset()
    n = venv.num_envs
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
    median, _ = median_time(lambda: venv.step(actions), steps, repeats)
    return median


def section_env(
    batch_sizes: Sequence[int], domains: Sequence[str], repeats: int, work: int = 20000
) -> list[dict]:
    """:param work: env-steps per timed run of the native vector (a tenth of it for DummyVecEnv)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_robosoccer.envs import RoboSoccerEnv, make_vec_env

    rows = []
    for domain in domains:
        agents = RoboSoccerEnv(domain).config.n_agents
        for n in batch_sizes:
            # Fewer steps where one step is slow, so every cell takes about the same time.
            native = _vec_rate(
                make_vec_env(domain, n_envs=n, seed=0, monitor=False), max(5, work // n), repeats
            )
            horizon = RoboSoccerEnv(domain).config.horizon
            with_resets = _vec_rate(
                make_vec_env(domain, n_envs=n, seed=0, monitor=False), horizon, max(3, repeats // 2)
            )
            dummy_envs = DummyVecEnv([lambda d=domain: RoboSoccerEnv(d) for _ in range(n)])
            dummy_envs.seed(0)
            dummy = _vec_rate(dummy_envs, max(2, work // 10 // n), max(3, repeats // 2))
            rows.append(
                dict(
                    domain=domain,
                    n_envs=n,
                    agents_per_world=agents,
                    native_ms_per_step=native * 1e3,
                    native_env_steps_per_s=n / native,
                    native_agent_steps_per_s=n * agents / native,
                    native_ms_per_step_with_resets=with_resets * 1e3,
                    native_agent_steps_per_s_with_resets=n * agents / with_resets,
                    dummy_ms_per_step=dummy * 1e3,
                    dummy_env_steps_per_s=n / dummy,
                    speedup=dummy / native,
                )
            )
    return rows


def section_scaling(repeats: int, n_worlds: int = 256) -> list[dict]:
    from sb3_robosoccer.sim.baselines import baseline_actions
    from sb3_robosoccer.sim.domains import load_domain
    from sb3_robosoccer.sim.observation import observe
    from sb3_robosoccer.sim.world import World

    rows = []
    cases = [("agents", a, 10) for a in (1, 2, 3, 5, 8, 11, 16, 22)]
    cases += [("obstacles", 3, o) for o in (10, 20, 40, 60, 80, 100)]
    for vary, agents, obstacles in cases:
        domain = load_domain("large").replace(
            n_agents=agents, n_obstacles=obstacles, obstacle_radius=[0.1, 0.2]
        )
        world = World(domain)
        world.reset(0, np.arange(n_worlds))
        actions = baseline_actions(world.state)

        def step(world: World = world, actions: np.ndarray = actions) -> None:
            world.step(actions)
            observe(world.config, world.state, world.entities())

        median, _ = median_time(step, 20, repeats)
        entities = obstacles + agents + domain.n_targets
        rows.append(
            dict(
                vary=vary,
                n_agents=agents,
                n_obstacles=obstacles,
                n_entities=entities,
                n_worlds=n_worlds,
                ms_per_step=median * 1e3,
                us_per_agent_step=median * 1e6 / (n_worlds * agents),
                agent_steps_per_s=n_worlds * agents / median,
            )
        )
    return rows


#: The variants of the ``motions`` section: changes to the large domain.
MOTION_VARIANTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("paper chase", {}),
    ("static", {"obstacle_motion": "static"}),
    ("slower chase [0.6, 0.85]", {"obstacle_speed": [0.6, 0.85]}),
    ("delay 3", {"obstacle_delay": 3}),
    ("turn rate 30", {"obstacle_turn_rate": 30.0}),
    ("heading noise 0.1", {"obstacle_noise": 0.1}),
    ("intercept", {"obstacle_motion": "intercept"}),
    ("patrol", {"obstacle_motion": "patrol"}),
    ("agile opponents", "agile"),
    ("agile opponents, partial observation", "agile_partial"),
)


def section_motions(repeats: int, n_envs: int = 1024, work: int = 20000) -> list[dict]:
    """The native VecEnv's step for every variant of :data:`MOTION_VARIANTS`: the large
    domain's agents, targets and obstacle count, each variant's opponents (the agile
    ones: the agile domain's rules on the large domain's counts)."""
    from sb3_robosoccer.envs import make_vec_env
    from sb3_robosoccer.sim.domains import domain_to_dict, load_domain

    large = load_domain("large")
    counts = dict(n_agents=large.n_agents, n_targets=large.n_targets, n_obstacles=large.n_obstacles)
    rows = []
    for label, change in MOTION_VARIANTS:
        if isinstance(change, str):
            data = domain_to_dict(load_domain(change))
            config = load_domain("large").replace(
                **{k: v for k, v in data.items() if k.startswith("obstacle_") or k == "observation"}, **counts
            )
        else:
            config = large.replace(**change)
        seconds = _vec_rate(
            make_vec_env(config, n_envs=n_envs, seed=0, monitor=False), max(5, work // n_envs), repeats
        )
        rows.append(
            dict(
                variant=label,
                n_envs=n_envs,
                ms_per_step=seconds * 1e3,
                env_steps_per_s=n_envs / seconds,
                agent_steps_per_s=n_envs * config.n_agents / seconds,
            )
        )
    paper = rows[0]["ms_per_step"]
    for row in rows:
        row["cost_vs_paper"] = row["ms_per_step"] / paper
    return rows


PLANNER_POLICIES = (
    ("baseline", None),
    ("model", None),
    ("orca", None),
    ("rrtstar", None),
    ("rrtstar", 5.0),
    ("rrtstar", 50.0),
    ("rrtconnect", None),
)


def section_planners(
    repeats: int,
    domains: Sequence[str] = ("simple", "dynamic", "large"),
    problems: int = 10,
    seed: int = 10,
    policies: Sequence[tuple[str, float | None]] = PLANNER_POLICIES,
) -> list[dict]:
    """Every policy on the same ``problems`` problems of ``seed`` in every domain.

    Rows: means per problem of the quality metrics, and the policy's wall time per
    agent-step in play (``decision_ms``, the eval column). The vectorized policies
    (baseline, MLP, ORCA) act for all problems' agents in one call, so their time per
    agent falls with the batch; RRT plans per agent. ``repeats`` is not used: one run.
    """
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.runner import evaluate

    rows = []
    for domain in domains:
        for kind, planning_ms in policies:
            try:
                policy, config, _ = make_policy(kind, None, domain, planning_ms=planning_ms)
            except Exception as exc:  # the classical extra missing: say so in the table
                rows.append(dict(domain=domain, policy=kind, planning_ms=planning_ms, note=str(exc)))
                continue
            start = time.perf_counter()
            episodes = evaluate(policy, config, seeds=(seed,), problems=problems)
            wall = time.perf_counter() - start
            row = dict(
                domain=domain,
                policy=policy.name,
                planning_ms=planning_ms,
                problems=problems,
                targets_reached=episodes.targets_reached.mean(),
                targets_assigned=int(episodes.targets_assigned.iloc[0]),
                collisions=episodes.collisions.mean(),
                score=episodes.score.mean(),
                success=episodes.success.mean(),
                decision_ms=float(episodes.decision_ms.iloc[0]),
                wall_s=wall,
            )
            if hasattr(policy, "plans"):
                decisions = max(policy.decisions, 1)
                row |= dict(
                    planned_share=policy.plans / decisions,
                    failed_share_of_plans=policy.failures / max(policy.plans, 1),
                    ms_per_plan=1e3 * policy.plan_seconds / max(policy.plans, 1),
                )
            rows.append(row)
    return rows


def section_headroom(
    repeats: int, out: str, domains: Sequence[str] | None = None, problems: int = 100
) -> list[dict]:
    """:mod:`sb3_robosoccer.experiments.headroom` on the test seeds 10-12; also writes the episodes,
    the PNG and the Markdown table into ``out``. ``repeats`` is not used: one run."""
    from sb3_robosoccer.common.fileio import atomic_path
    from sb3_robosoccer.evaluation.results import write_csv
    from sb3_robosoccer.experiments.headroom import (
        headroom_markdown,
        headroom_table,
        plot_headroom,
        run_headroom,
    )
    from sb3_robosoccer.sim.domains import BUILTIN_DOMAINS

    episodes = run_headroom(list(domains or BUILTIN_DOMAINS), problems=problems, progress=print)
    table = headroom_table(episodes)
    write_csv(episodes, Path(out) / "headroom_episodes.csv")
    plot_headroom(table, Path(out) / "headroom.png")
    with atomic_path(Path(out) / "headroom.md") as tmp:
        tmp.write_text(headroom_markdown(table), encoding="utf-8")
    return table.to_dict("records")


#: The configs of the ``training`` section: SB3 PPO and BatchMeanREINFORCE at 1024 worlds.
TRAINING_CONFIGS = ("ppo_scale", "reinforce_scale", "reinforce_scale_onestep")


def section_training(repeats: int, configs: Sequence[str] = TRAINING_CONFIGS, steps: int = 6) -> list[dict]:
    """End-to-end training throughput on every core: ``steps`` training steps of each
    config through :func:`~sb3_robosoccer.training.train` (rollouts, updates, logs and
    checkpoints), after one warm-up step (kernel compilation, torch's first calls);
    env-steps/s is the config's env steps over the wall time, median of ``repeats``."""
    import tempfile

    import numba
    import torch

    from sb3_robosoccer.training.config import builtin_train_config, load_train_config
    from sb3_robosoccer.training.run import train

    rows = []
    for name in configs:
        config = load_train_config(builtin_train_config(name))
        with tempfile.TemporaryDirectory() as tmp:
            warm = load_train_config(builtin_train_config(name), ["training_steps=1"])
            train(warm, Path(tmp) / "warm", force=True)
            walls = []
            for r in range(repeats):
                run = load_train_config(
                    builtin_train_config(name), [f"training_steps={steps}", f"checkpoint_every={steps}"]
                )
                start = time.perf_counter()
                train(run, Path(tmp) / f"run{r}", force=True)
                walls.append(time.perf_counter() - start)
        env_steps = steps * config.n_steps * config.n_slots
        wall = statistics.median(walls)
        rows.append(
            dict(
                config=name,
                algorithm=config.algorithm,
                n_envs=config.n_envs,
                env_steps=env_steps,
                wall_s=wall,
                env_steps_per_s=env_steps / wall,
                torch_threads=config.torch_threads,
                numba_threads=numba.get_num_threads(),
                torch_version=torch.__version__,
            )
        )
    return rows


def section_protocol(repeats: int) -> list[dict]:
    import tempfile

    from sb3_robosoccer.experiments.protocol import reproduce
    from sb3_robosoccer.training.config import builtin_train_config, load_train_config
    from sb3_robosoccer.training.run import train

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        train(load_train_config(builtin_train_config("paper")), Path(tmp) / "paper", force=True)
        rows.append(dict(what="train paper protocol (4000 updates)", wall_s=time.perf_counter() - start))
        start = time.perf_counter()
        reproduce(Path(tmp) / "reproduce", problems=100, force=True)
        rows.append(dict(what="robosoccer reproduce (3 seeds, 3 domains, 100 problems per seed)",
                         wall_s=time.perf_counter() - start))  # fmt: skip
    return rows


#: How the world's threads run in ``section_threads``: the environment of each child.
THREAD_SETTINGS: dict[str, dict[str, str]] = {
    "one thread": {"NUMBA_NUM_THREADS": "1"},
    "default": {},
    "passive": {"OMP_WAIT_POLICY": "PASSIVE"},
    "openmp default": {"OMP_WAIT_POLICY": ""},  # set but empty: GNU OpenMP's own default
    "spinning": {"OMP_WAIT_POLICY": "ACTIVE"},
}


def _vec_env_rate(domain: str, n_envs: int, steps: int, repeats: int) -> float:
    """Agent-steps/s of the native VecEnv, median of ``repeats`` runs of ``steps`` steps."""
    from sb3_robosoccer.envs import make_vec_env

    venv = make_vec_env(domain, n_envs=n_envs, seed=0, monitor=False)
    return n_envs * venv.config.n_agents / _vec_rate(venv, steps, repeats)


def _rate_in_child(setting: str, domain: str, n_envs: int, steps: int, repeats: int) -> float:
    """:func:`_vec_env_rate` in a fresh process on every CPU, with ``setting``'s environment
    (a thread count and wait policy take effect only before numba starts its threads)."""
    unset = ("NUMBA_NUM_THREADS", "OMP_WAIT_POLICY", "GOMP_SPINCOUNT")
    env = {k: v for k, v in os.environ.items() if k not in unset}
    env.update(THREAD_SETTINGS[setting])
    code = (
        "import os, sys; os.sched_setaffinity(0, range(os.cpu_count())) if hasattr(os, 'sched_setaffinity') "
        "else None; from sb3_robosoccer.experiments.bench import _vec_env_rate; "
        f"print(_vec_env_rate({domain!r}, {n_envs}, {steps}, {repeats}))"
    )
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


def section_threads(repeats: int, domain: str = "large", n_envs: int = 1024, rounds: int = 5) -> list[dict]:
    """The world's threads idle and beside a competing busy process: agent-steps/s of the
    large-domain VecEnv with one thread, the package's default (a short spin), passive,
    GNU OpenMP's own default and spinning threads (:data:`THREAD_SETTINGS`), each in a
    fresh process, the settings interleaved round by round; medians over ``rounds``."""
    rates: dict[tuple[str, str], list[float]] = {}
    for _ in range(rounds):
        for load in ("idle", "busy"):
            rival = None
            if load == "busy":  # one other process that keeps a core busy, as a user's machine
                rival = subprocess.Popen([sys.executable, "-c", "while True: pass"])
            try:
                for setting in THREAD_SETTINGS:
                    rate = _rate_in_child(setting, domain, n_envs, 20, repeats)
                    rates.setdefault((load, setting), []).append(rate)
            finally:
                if rival is not None:
                    rival.kill()
                    rival.wait()
    rows = []
    for (load, setting), values in rates.items():
        one = statistics.median(rates[(load, "one thread")])
        rows.append(dict(domain=domain, n_envs=n_envs, load=load, threads=setting,
                         agent_steps_per_s=statistics.median(values),
                         vs_one_thread=statistics.median(values) / one, rounds=len(values),
                         cpus=os.cpu_count()))  # fmt: skip
    return rows


SECTIONS: dict[str, Callable[..., list[dict]]] = {
    "env": section_env,
    "threads": section_threads,
    "scaling": section_scaling,
    "motions": section_motions,
    "planners": section_planners,
    "headroom": section_headroom,
    "training": section_training,
    "protocol": section_protocol,
}


#: Sections that use every core (the others run pinned to one).
ALL_CORES = ("headroom", "training", "threads")


def _child(name: str, kwargs: dict[str, Any]) -> tuple[list[dict], int]:
    if name not in ALL_CORES:
        _one_core()
    rows = SECTIONS[name](**kwargs)
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    return rows, peak_kib


def machine_line(how: str) -> str:
    """A benchmark's first output line: versions, the machine, the usable cores and ``how``
    it measured (``"median of 7 runs x 20 steps"``)."""
    from sb3_robosoccer.version import __version__

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (
        f"# sb3_robosoccer {__version__}, numpy {np.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()} {platform.processor() or ''}, {cores} core(s) usable; {how}"
    )


def machine_info() -> dict[str, Any]:
    from importlib.metadata import PackageNotFoundError, version

    import gymnasium
    import numba
    import stable_baselines3
    import torch

    from sb3_robosoccer.version import __version__

    try:
        ompl = version("ompl")
    except PackageNotFoundError:  # the classical extra is not installed
        ompl = ""
    return dict(
        sb3_robosoccer=__version__,
        python=platform.python_version(),
        numpy=np.__version__,
        numba=numba.__version__,
        ompl=ompl,
        torch=torch.__version__,
        stable_baselines3=stable_baselines3.__version__,
        gymnasium=gymnasium.__version__,
        machine=platform.machine(),
        processor=platform.processor() or "",
        cpus=os.cpu_count(),
        platform=platform.platform(),
    )


def run_bench(
    out: str | Path,
    sections: Sequence[str] = ("env", "scaling"),
    batch_sizes: Sequence[int] = (1, 8, 64, 1024, 4096),
    domains: Sequence[str] = ("simple", "dynamic", "large"),
    repeats: int = 5,
    work: int = 20000,
    planner_problems: int = 10,
    headroom_problems: int = 100,
    headroom_domains: Sequence[str] | None = None,
    command: str = "",
    progress: Callable[[str], None] | None = None,
) -> dict[str, Path]:
    """Run the sections, each in a child process; write CSVs, plots and ``bench_meta.json``."""
    from sb3_robosoccer.evaluation.results import write_csv
    from sb3_robosoccer.experiments.tasks import exit_with_parent

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    memory = []
    ctx = multiprocessing.get_context("spawn")
    for name in sections:
        kwargs: dict[str, Any] = {"repeats": repeats}
        if name == "env":
            kwargs |= {"batch_sizes": list(batch_sizes), "domains": list(domains), "work": work}
        if name == "motions":
            kwargs |= {"work": work}
        if name == "headroom":
            kwargs |= {"out": str(out), "problems": headroom_problems}
            if headroom_domains is not None:
                kwargs["domains"] = list(headroom_domains)
        if name == "planners":
            kwargs |= {"domains": list(domains), "problems": planner_problems}
        start = time.perf_counter()
        # A process pool's workers are not daemons: a section may start processes of its own.
        # The worker (and so the section's own workers) ends if this process is killed.
        with ProcessPoolExecutor(1, mp_context=ctx, initializer=exit_with_parent) as pool:
            rows, peak_kib = pool.submit(_child, name, kwargs).result()
        memory.append(dict(section=name, peak_rss_mib=peak_kib / 1024, wall_s=time.perf_counter() - start))
        files[name] = write_csv(pd.DataFrame(rows), out / f"bench_{name}.csv")
        if progress is not None:
            progress(f"{name}: {time.perf_counter() - start:.0f} s, peak {peak_kib / 1024:.0f} MiB")
    files["memory"] = write_csv(pd.DataFrame(memory), out / "bench_memory.csv")
    files.update(_plots(out, files))
    meta = dict(command=command, date=time.strftime("%Y-%m-%d"), repeats=repeats, work=work, **machine_info())
    from sb3_robosoccer.common.fileio import atomic_path

    with atomic_path(out / "bench_meta.json") as tmp:
        tmp.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    files["meta"] = out / "bench_meta.json"
    return files


def _plots(out: Path, files: dict[str, Path]) -> dict[str, Path]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from sb3_robosoccer.common.fileio import atomic_path

    written = {}
    if "env" in files:
        env = pd.read_csv(files["env"])
        fig = Figure(figsize=(7, 4.2), dpi=110, layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        for i, (domain, group) in enumerate(env.groupby("domain", sort=False)):
            color = f"C{i}"
            ax.loglog(
                group.n_envs, group.native_env_steps_per_s, "o-", color=color, label=f"{domain}: make_vec_env"
            )
            ax.loglog(group.n_envs, group.dummy_env_steps_per_s, "s--", color=color, alpha=0.6,
                      label=f"{domain}: DummyVecEnv")  # fmt: skip
        ax.set_xlabel("envs (worlds) per vector")
        ax.set_ylabel("env-steps / s (one core)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        with atomic_path(out / "bench_env.png") as tmp:
            fig.savefig(tmp, format="png")
        written["env_png"] = out / "bench_env.png"
    if "scaling" in files:
        scaling = pd.read_csv(files["scaling"])
        fig = Figure(figsize=(9, 3.6), dpi=110, layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, 2)
        for ax, (vary, column) in zip(
            axes, [("agents", "n_agents"), ("obstacles", "n_obstacles")], strict=True
        ):
            part = scaling[scaling.vary == vary]
            ax.plot(part[column], part.ms_per_step, "o-")
            ax.set_xlabel(column.replace("n_", "") + " per world")
            ax.set_ylabel(f"ms per step of {int(part.n_worlds.iloc[0])} worlds")
            ax.grid(alpha=0.3)
        with atomic_path(out / "bench_scaling.png") as tmp:
            fig.savefig(tmp, format="png")
        written["scaling_png"] = out / "bench_scaling.png"
    return written
