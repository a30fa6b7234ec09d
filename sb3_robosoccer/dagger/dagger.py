"""DAgger (Ross, Gordon and Bagnell, 2011) with a state planner as the expert.

The expert is a planner over the world's true state, by default the MPC reference
(:class:`~sb3_robosoccer.planners.mpc.MPCPolicy`, which knows the opponents' rules):
what a learned policy can only infer from its observations, the expert computes. DAgger
turns it into a policy over observations that runs in microseconds per agent.

Per update (``n_steps`` decisions of every sub-environment):

1. **Labels.** Before every step, the expert plans for the controlled agent of every
   sub-environment (agent 0; its teammates follow the env's rule, the baseline) from
   the true world state, and its action is stored with the observation.
2. **Acting.** Each sub-environment plays the expert's action with probability
   ``beta`` and the policy's mean action otherwise, where
   ``beta = beta_start * beta_decay ** update``: the first update follows the expert
   (behaviour cloning), later ones visit the states the policy itself reaches, which is
   what DAgger adds to behaviour cloning. Which sub-environment follows whom is drawn
   from the algorithm's seeded generator.
3. **Fitting.** The (observation, label) pairs are aggregated in a dataset of at most
   ``buffer_size`` pairs (the oldest dropped first), and the policy's mean action,
   clipped radially as the env clips it (``v a / max(1, |a|)``), is fitted to the labels
   by ``gradient_steps`` steps of the policy's optimizer on minibatches of
   ``batch_size`` pairs drawn uniformly from the whole dataset (squared error). A
   policy with its own ``imitation_loss`` is fitted by that instead:
   :class:`~sb3_robosoccer.policies.HeadingChoicePolicy` (``policy:
   HeadingChoicePolicy``), which picks one of the straight line and H headings, by
   cross-entropy onto the move nearest the label. Its natural expert is ``greedy``
   (:class:`~sb3_robosoccer.planners.greedy.GreedyPolicy`, the one-step planner over
   the same moves), whose every label is one of them. Experimental: with ``regret_weight > 0`` the
   dataset also keeps the greedy planner's scores of all the moves, and the loss adds
   that weight times the expected regret of the policy's choice (cost-sensitive
   imitation, as in AggreVaTe: a mistake counts by the points it loses).

Envs: the project's batched VecEnvs (:func:`~sb3_robosoccer.make_vec_env`, and
:func:`~sb3_robosoccer.make_multi_vec_env`, one expert per domain), possibly under SB3
wrappers that keep the order of the sub-environments (``VecMonitor``,
``VecNormalize``: the dataset holds the observations the policy sees).

Checkpoints: :meth:`DAgger.checkpoint_state` holds the dataset, the experts' memories
and the generator, so that a run resumed by :func:`~sb3_robosoccer.training.train`
continues to the same weights. ``save`` writes the policy, not the dataset.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv

from sb3_robosoccer.common.actor_only import ActorOnlyAlgorithm, radial_clip, radial_predict
from sb3_robosoccer.dagger.policies import MlpPolicy
from sb3_robosoccer.envs.multi_vec_env import MultiDomainVecEnv
from sb3_robosoccer.envs.vec_env import RoboSoccerVecEnv
from sb3_robosoccer.planners.greedy import GreedyPolicy
from sb3_robosoccer.planners.mpc import MPCPolicy
from sb3_robosoccer.policies.choice import HeadingChoicePolicy

__all__ = ["EXPERTS", "DAgger", "expert_labels"]

#: Expert planners by name: ``factory(domain_config, **expert_kwargs)`` returns a
#: callable ``(obs, state, agents) -> (B, A, 2)`` actions. ``greedy``'s ``headings``
#: defaults to those of a :class:`~sb3_robosoccer.policies.HeadingChoicePolicy`.
EXPERTS: dict[str, Callable[..., Any]] = {"mpc": MPCPolicy, "greedy": GreedyPolicy}


def _batched_parts(env: VecEnv) -> list[tuple[slice, RoboSoccerVecEnv]]:
    """The batched worlds behind ``env`` and the sub-environments each one holds."""
    inner = env
    while hasattr(inner, "venv"):
        inner = inner.venv
    if isinstance(inner, MultiDomainVecEnv) and not inner.team:
        return list(zip(inner._slices(), inner.parts, strict=True))
    if isinstance(inner, RoboSoccerVecEnv):
        return [(slice(0, inner.num_envs), inner)]
    raise ValueError(
        f"DAgger needs the expert to see the true world state, so it takes the project's batched "
        f"VecEnvs (make_vec_env, make_multi_vec_env), possibly wrapped; got {type(inner).__name__}"
    )


def expert_labels(
    env: VecEnv, experts: list[Any], with_scores: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """(n_envs, 2) the experts' actions for the controlled agent (agent 0) of every
    sub-environment of ``env``, one expert per batched world (:func:`_batched_parts`).

    ``with_scores``: also (n_envs, K) the experts' scores of their K choices (experts with
    ``scores`` and ``choose``, the greedy planner; -inf where agent 0 is done)."""
    labels = np.zeros((env.num_envs, 2))
    scores: np.ndarray | None = None
    for (part, vec), expert in zip(_batched_parts(env), experts, strict=True):
        state = vec.world.state
        if state is None:
            raise RuntimeError("call reset() before asking the expert")
        agents = np.zeros(state.agent_radius.shape, dtype=bool)
        agents[:, 0] = True
        if with_scores:
            part_scores = expert.scores(state, agents)
            labels[part] = expert.choose(state, part_scores)[:, 0]
            if scores is None:
                scores = np.full((env.num_envs, part_scores.shape[-1]), -np.inf)
            scores[part] = part_scores[:, 0]
        else:
            labels[part] = expert(None, state, agents)[:, 0]
    return (labels, scores) if with_scores else labels


class DAgger(ActorOnlyAlgorithm):
    """DAgger with a state planner as the expert (see the module docstring).

    :param policy: the policy (``"MlpPolicy"``: SB3's ``ActorCriticPolicy``;
        ``"HeadingChoicePolicy"``: :class:`~sb3_robosoccer.policies.HeadingChoicePolicy`)
    :param env: a batched robosoccer VecEnv (:func:`~sb3_robosoccer.make_vec_env`,
        :func:`~sb3_robosoccer.make_multi_vec_env`), possibly wrapped
    :param learning_rate: the optimizer's learning rate, or a schedule of progress
    :param n_steps: decisions of every sub-environment per update
    :param batch_size: pairs per gradient step
    :param gradient_steps: gradient steps per update
    :param buffer_size: the most (observation, label) pairs the dataset keeps
    :param beta_start: share of sub-environments that follow the expert in the first update
    :param beta_decay: factor on that share after every update (DAgger's ``beta_i = p^i``)
    :param expert: the expert's name in :data:`EXPERTS` (``"mpc"``, ``"greedy"``)
    :param expert_kwargs: the expert's constructor arguments (for the MPC: ``candidates``,
        ``horizon``, ...; for the greedy planner: ``headings``, by default the heading
        policy's)
    :param regret_weight: experimental (no shipped config uses it; a study config did):
        weight of the expected regret in the loss (0: cross-entropy only); above 0 it needs
        ``expert: greedy`` and the HeadingChoicePolicy
    :param max_grad_norm: clip the gradient norm (``None``: no clipping)
    :param stats_window_size: episodes averaged in the ``rollout/`` logs
    :param tensorboard_log: tensorboard folder (``None``: none)
    :param policy_kwargs: arguments of the policy (``net_arch``, ``features_extractor_class``, ...)
    :param verbose: 0 none, 1 info
    :param seed: seeds Python, numpy, torch, the env and who follows the expert
    :param device: torch device
    :param _init_setup_model: build the network (False: ``load`` does it)
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MlpPolicy,
        "HeadingChoicePolicy": HeadingChoicePolicy,
    }
    policy: ActorCriticPolicy | HeadingChoicePolicy

    def __init__(
        self,
        policy: str | type[ActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        n_steps: int = 50,
        batch_size: int = 1024,
        gradient_steps: int = 100,
        buffer_size: int = 500_000,
        beta_start: float = 1.0,
        beta_decay: float = 0.5,
        expert: str = "mpc",
        expert_kwargs: dict[str, Any] | None = None,
        regret_weight: float = 0.0,
        max_grad_norm: float | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if expert not in EXPERTS:
            raise ValueError(f"expert must be one of {sorted(EXPERTS)}, got {expert!r}")
        for name, value in (("n_steps", n_steps), ("batch_size", batch_size), ("buffer_size", buffer_size)):
            if int(value) < 1:
                raise ValueError(f"{name} must be at least 1, got {value}")
        if int(gradient_steps) < 0:
            raise ValueError(f"gradient_steps must be at least 0, got {gradient_steps}")
        if not 0.0 <= beta_start <= 1.0:
            raise ValueError(f"beta_start must be in [0, 1], got {beta_start}")
        if not 0.0 <= beta_decay <= 1.0:
            raise ValueError(f"beta_decay must be in [0, 1], got {beta_decay}")
        if not np.isfinite(regret_weight) or regret_weight < 0.0:
            raise ValueError(f"regret_weight must be a number >= 0, got {regret_weight}")
        if regret_weight > 0.0 and expert != "greedy":
            raise ValueError(
                f"regret_weight needs the expert's scores of the moves: expert greedy, got {expert!r}"
            )
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            max_grad_norm=max_grad_norm,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
        )
        self.batch_size = int(batch_size)
        self.gradient_steps = int(gradient_steps)
        self.buffer_size = int(buffer_size)
        self.beta_start = float(beta_start)
        self.beta_decay = float(beta_decay)
        self.expert = expert
        self.expert_kwargs = dict(expert_kwargs or {})
        self.regret_weight = float(regret_weight)
        self.updates = 0
        self._mix_rng = np.random.default_rng(seed)
        self._experts: list[Any] | None = None
        self._data_obs: np.ndarray | None = None
        self._data_labels: np.ndarray | None = None
        self._data_scores: np.ndarray | None = None  # the expert's scores (regret_weight > 0)
        self._data_size = 0
        self._data_next = 0
        self._rollout_pairs = 0  # pairs stored by the last collect_rollouts
        if _init_setup_model:
            self._setup_model()

    # -- setup ------------------------------------------------------------------------------
    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if self.env is not None:
            _batched_parts(self.env)  # fail early on an env the expert cannot read
        # SB3's buffer, for the API only (OnPolicyAlgorithm.learn hands it to collect_rollouts).
        self.rollout_buffer = RolloutBuffer(
            1, self.observation_space, self.action_space, device=self.device, n_envs=self.n_envs
        )
        self._build_policy()
        if self.regret_weight > 0.0 and not isinstance(self.policy, HeadingChoicePolicy):
            raise ValueError(
                f"regret_weight needs a policy that picks the expert's moves (HeadingChoicePolicy), "
                f"got {type(self.policy).__name__}"
            )

    def set_random_seed(self, seed: int | None = None) -> None:
        """Seed Python, numpy, torch, the env, and who follows the expert."""
        super().set_random_seed(seed)
        if seed is not None:
            self._mix_rng = np.random.default_rng(seed)

    def _build_experts(self, env: VecEnv) -> list[Any]:
        factory = EXPERTS[self.expert]
        kwargs = dict(self.expert_kwargs)
        if self.expert == "greedy" and isinstance(self.policy, HeadingChoicePolicy):
            kwargs.setdefault("headings", self.policy.headings)
        return [factory(vec.config, **kwargs) for _, vec in _batched_parts(env)]

    @property
    def beta(self) -> float:
        """The share of sub-environments that follow the expert in the coming update."""
        return self.beta_start * self.beta_decay**self.updates

    @property
    def dataset_size(self) -> int:
        return self._data_size

    def dataset(self) -> tuple[np.ndarray, np.ndarray]:
        """The aggregated (observations, labels), in no particular order."""
        if self._data_obs is None:
            shape = self.observation_space.shape or ()
            return np.zeros((0, *shape), dtype=np.float32), np.zeros((0, 2), dtype=np.float32)
        return self._data_obs[: self._data_size], self._data_labels[: self._data_size]  # type: ignore[index]

    def _store(self, obs: np.ndarray, labels: np.ndarray, scores: np.ndarray | None = None) -> None:
        n = len(obs)
        if self._data_obs is None:
            self._data_obs = np.zeros((self.buffer_size, *obs.shape[1:]), dtype=np.float32)
            self._data_labels = np.zeros((self.buffer_size, 2), dtype=np.float32)
        if scores is not None and self._data_scores is None:
            self._data_scores = np.full((self.buffer_size, scores.shape[-1]), -np.inf, dtype=np.float32)
        assert self._data_labels is not None
        index = (self._data_next + np.arange(n)) % self.buffer_size
        self._data_obs[index] = obs
        self._data_labels[index] = labels
        if self._data_scores is not None:
            self._data_scores[index] = -np.inf if scores is None else scores
        self._data_next = int((self._data_next + n) % self.buffer_size)
        self._data_size = min(self.buffer_size, self._data_size + n)

    # -- rollouts ---------------------------------------------------------------------------
    def policy_actions(self, obs: np.ndarray) -> np.ndarray:
        """The policy's deterministic actions (what deterministic evaluation plays)."""
        with th.no_grad():
            obs_tensor = obs_as_tensor(obs, self.device)  # type: ignore[arg-type]
            return self.policy._predict(obs_tensor, deterministic=True).cpu().numpy()

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: RolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        """Step every sub-environment ``n_rollout_steps`` times, storing the expert's labels.

        :return: False if a callback stopped the training
        """
        assert self._last_obs is not None, "No previous observation was provided"
        if self._experts is None:
            self._experts = self._build_experts(env)
        self.policy.set_training_mode(False)
        callback.on_rollout_start()
        beta = self.beta
        self._rollout_pairs = 0
        with_scores = self.regret_weight > 0.0
        for _ in range(n_rollout_steps):
            scores = None
            if with_scores:
                labels, scores = expert_labels(env, self._experts, with_scores=True)
            else:
                labels = expert_labels(env, self._experts)
            obs = np.asarray(self._last_obs, dtype=np.float32)
            follow = self._mix_rng.random(env.num_envs) < beta
            actions = labels if follow.all() else np.where(follow[:, None], labels, self.policy_actions(obs))
            new_obs, _, dones, infos = env.step(actions)
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            self._store(obs, labels, scores)
            self._rollout_pairs += len(obs)
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    # -- fitting ----------------------------------------------------------------------------
    def imitation_loss(
        self, obs: th.Tensor, labels: th.Tensor, expert_scores: th.Tensor | None = None
    ) -> th.Tensor:
        """The policy's own ``imitation_loss`` where it has one (:class:`HeadingChoicePolicy`:
        cross-entropy onto the move nearest the label, plus ``regret_weight`` times the
        expected regret under ``expert_scores``); otherwise the mean squared distance
        between the policy's radially clipped mean and the labels."""
        own_loss = getattr(self.policy, "imitation_loss", None)
        if own_loss is not None:
            if expert_scores is None:
                return own_loss(obs, labels)
            return own_loss(obs, labels, expert_scores, self.regret_weight)
        mean = self.policy.get_distribution(obs).mode()
        clipped = mean / th.clamp(th.linalg.vector_norm(mean, dim=-1, keepdim=True), min=1.0)
        return ((clipped - labels) ** 2).sum(-1).mean()

    def new_label_agreement(self) -> dict[str, float]:
        """How the policy, before this update's fitting, does on the labels of the last
        rollout (states it has not been fitted to yet: DAgger's on-policy imitation error):
        ``new_label_error``, the mean squared distance between its radially clipped
        deterministic action and the label; for a policy with ``label_choices`` (the heading
        policy) also ``new_label_accuracy``, the share of labels whose move it chose, and,
        where the expert's scores are kept, ``new_label_regret``, the mean points its
        chosen move loses in one step against the expert's (unclipped)."""
        n = min(self._rollout_pairs, self._data_size)
        if n == 0 or self._data_obs is None or self._data_labels is None:
            return {}
        index = (self._data_next - n + np.arange(n)) % self.buffer_size
        obs, labels = self._data_obs[index], self._data_labels[index]
        self.policy.set_training_mode(False)
        actions = radial_clip(self.policy_actions(obs))
        out = {"new_label_error": float(((actions - labels) ** 2).sum(-1).mean())}
        label_choices = getattr(self.policy, "label_choices", None)
        if label_choices is not None:
            with th.no_grad():
                tensor = th.as_tensor(obs, device=self.device)
                wanted = label_choices(tensor, th.as_tensor(labels, device=self.device))
                chosen = label_choices(tensor, th.as_tensor(actions, device=self.device))
            out["new_label_accuracy"] = float((wanted == chosen).float().mean())
            if self._data_scores is not None:
                scores = self._data_scores[index].astype(np.float64)
                finite = np.isfinite(scores).all(-1)
                if finite.any():
                    picked = np.take_along_axis(scores, chosen.cpu().numpy()[:, None], -1)[:, 0]
                    out["new_label_regret"] = float((scores.max(-1) - picked)[finite].mean())
        return out

    def train(self) -> None:
        """``gradient_steps`` minibatch steps on the aggregated dataset."""
        for key, value in self.new_label_agreement().items():
            self.logger.record(f"train/{key}", value)
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        obs, labels = self.dataset()
        scores = None if self._data_scores is None else self._data_scores[: self._data_size]
        losses = []
        for _ in range(self.gradient_steps if len(obs) else 0):
            index = self._mix_rng.integers(len(obs), size=min(self.batch_size, len(obs)))
            loss = self.imitation_loss(
                th.as_tensor(obs[index], device=self.device),
                th.as_tensor(labels[index], device=self.device),
                None if scores is None else th.as_tensor(scores[index], device=self.device),
            )
            losses.append(self._gradient_step(loss))
        self.logger.record("train/beta", self.beta)
        self.updates += 1
        self._n_updates += self.gradient_steps
        self.logger.record("train/imitation_loss", float(np.mean(losses)) if losses else float("nan"))
        self.logger.record("train/dataset_size", self._data_size)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """The policy's action scaled to length at most 1 (:func:`~sb3_robosoccer.reinforce.radial_clip`):
        the clipping it was fitted with and the env applies, not SB3's per component."""
        return radial_predict(self.policy, observation, deterministic), state

    # -- checkpoints ------------------------------------------------------------------------
    def checkpoint_state(self) -> dict[str, Any]:
        """What ``save`` leaves out and a resumed run needs: dataset, experts, counters."""
        obs, labels = self.dataset()
        return {
            "obs": obs.copy(),
            "labels": labels.copy(),
            "scores": None if self._data_scores is None else self._data_scores[: self._data_size].copy(),
            "next": self._data_next,
            "experts": self._experts,
            "mix_rng": self._mix_rng,
        }

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Put back what :meth:`checkpoint_state` returned."""
        self._data_obs = self._data_labels = self._data_scores = None
        self._data_size = self._data_next = 0
        if len(state["obs"]):
            self._store(state["obs"], state["labels"], state.get("scores"))
        self._data_next = int(state["next"])
        self._experts = state["experts"]
        self._mix_rng = state["mix_rng"]

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "_experts",
            "_data_obs",
            "_data_labels",
            "_data_scores",
            "_data_size",
            "_data_next",
            "_rollout_pairs",
            "_mix_rng",
        ]
