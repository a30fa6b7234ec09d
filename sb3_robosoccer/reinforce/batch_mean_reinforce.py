"""Batch-mean advantage REINFORCE, the paper's learner, as a Stable-Baselines3 algorithm."""

from __future__ import annotations

from collections import deque
from operator import itemgetter
from typing import Any, ClassVar, Literal, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import obs_as_tensor, safe_mean
from stable_baselines3.common.vec_env import VecEnv

from sb3_robosoccer.common.actor_only import ActorOnlyAlgorithm, radial_clip, radial_predict
from sb3_robosoccer.policies.choice import HeadingChoicePolicy
from sb3_robosoccer.reinforce.buffers import (
    BatchMeanSamples,
    BranchRolloutBuffer,
    EpisodeRolloutBuffer,
)
from sb3_robosoccer.reinforce.policies import BatchMeanPolicy, MlpPolicy

__all__ = ["BatchMeanREINFORCE", "batch_mean_loss", "radial_clip"]

SelfBatchMeanREINFORCE = TypeVar("SelfBatchMeanREINFORCE", bound="BatchMeanREINFORCE")

ADVANTAGES = ("branch", "episode")
ACTION_CLIPPINGS = ("component", "radial")
BRANCH_CONTINUATIONS = ("hold", "baseline", "policy")
#: What a policy of finite moves is scored on: every move, or K moves drawn from it.
MOVE_CANDIDATES = ("all", "sample")
#: How ``move_candidates="all"`` weighs the moves of a state (class docstring).
MOVE_WEIGHTS = ("policy", "uniform", "softmax", "regression")
#: K when not given and the policy is a Gaussian (or draws its moves): the paper's.
DEFAULT_SAMPLES = 8


def batch_mean_loss(log_prob: th.Tensor, advantages: th.Tensor) -> th.Tensor:
    """The policy-gradient loss ``-mean(A * log pi(a | s))`` over all samples of an update.

    :param log_prob: log-probabilities of the raw sampled actions, any shape
    :param advantages: their advantages, the same shape (constants: no gradient flows
        through them)
    """
    return -(advantages.detach() * log_prob).mean()


# An info's counts for the episode metrics.
_TARGETS, _COLLISIONS = itemgetter("targets_reached"), itemgetter("collisions")


class BatchMeanREINFORCE(ActorOnlyAlgorithm):
    """Batch-mean advantage REINFORCE: the paper's learner, an actor-only on-policy algorithm.

    Branch mode (``advantage="branch"``, the paper): in every state K actions are sampled
    from the policy's Gaussian and scored from that same state without stepping (the env's
    ``score_actions``); each sample's advantage is its reward minus the mean of the K
    rewards of its state, the loss ``-mean(A * log pi(a | s))`` over every sample of the
    ``n_steps x n_envs`` states of an update, one gradient step per update, and the env
    continues with one of the K at random. Episode mode (``advantage="episode"``): K
    rollouts from one saved start state (the env's ``get_state`` / ``set_state``), the
    advantage of a step its discounted return minus the mean of the K returns at that
    time step. ``num_timesteps`` counts env steps as in SB3 (the K scored samples are not
    counted), so an update in branch mode is ``n_steps * n_envs`` timesteps. A policy of
    finite moves (``"HeadingChoicePolicy"``: ``moves``, ``logits``, ``n_moves``) is
    trained in branch mode as a categorical policy: every move is a candidate
    (``move_candidates="all"``, the loss the expectation of the paper's estimator over the
    policy's draw of a move; ``move_weights`` can count every move once instead, or fit
    the softmax of the tempered advantages) or K are drawn from it (``"sample"``);
    ``n_epochs`` and ``batch_size`` take several gradient steps per update. The defaults are the
    paper's; the documentation's learners page describes the modes in full, with their
    equations, and the settings that learn.

    :param policy: the policy model (``"MlpPolicy"``: see
        :mod:`sb3_robosoccer.reinforce.policies`; its value head is unused)
    :param env: the environment to learn from; branch mode needs ``score_actions``,
        episode mode ``get_state`` and ``set_state`` (as
        :class:`~sb3_robosoccer.RoboSoccerEnv` has)
    :param learning_rate: Adam's learning rate, or a schedule of the progress remaining
        (from 1 to 0); the paper's 8e-3
    :param n_steps: branch mode, decisions of every env per gradient update (1: the
        paper's one update per decision)
    :param n_action_samples: K, the actions sampled per state (branch) or the rollouts
        per start state (episode); at least 2; ``None``: the paper's 8, or every move of a
        policy of finite moves (``move_candidates="all"``)
    :param gamma: discount factor of the returns (episode mode; branch mode uses one-step
        rewards)
    :param advantage: ``"branch"`` (one-step rewards of K actions from every state, the
        paper) or ``"episode"`` (K rollouts from one start state)
    :param normalize_advantage: divide the advantages by the standard deviation of the K
        rewards of the same state (branch) or of the K returns at the same time step
        (episode), plus 1e-8: per-state normalization, not over the whole batch
    :param action_clipping: what the env receives: ``"component"`` clips every sample
        per component to the Box, as SB3 does (the paper's literal setting);
        ``"radial"`` passes the raw sample and the world clips it radially to length 1.
        ``predict`` follows it: with ``"radial"`` it returns the radially clipped action
        (inside the Box, and the move the world makes of the raw one)
    :param branch_horizon: branch mode, the steps each of the K candidates is scored over
        (1: the paper's one-step reward). With h > 1 a candidate's score is the
        discounted (``gamma``) sum of the controlled agent's rewards over h steps from the
        same state: the candidate, then ``branch_continuation``, teammates on the
        baseline; a multi-step return without a value function, at the cost of h world
        steps of n_envs x K copies per decision (the env's ``score_actions(actions,
        horizon=h, gamma=..., continuation=...)``)
    :param branch_continuation: what the controlled agent does after the candidate's
        steps: ``"hold"`` repeats the candidate action, ``"baseline"`` goes straight at
        its current target, ``"policy"`` acts with the current policy (its actions drawn
        as in the rollout, on the env's own observations: no VecNormalize), so a
        candidate's score is its return under the policy's own future play
    :param move_candidates: a policy of finite moves only: ``"all"`` (every move, the
        default) or ``"sample"`` (K moves drawn from the policy); see above
    :param move_weights: with ``move_candidates="all"``: ``"policy"`` (the default) weighs
        each move's term by its probability, the exact gradient of the expected
        advantage, which fades for the moves a sharpened policy no longer plays;
        ``"uniform"`` counts every move once, the paper's ``-mean(A log pi)`` over the
        moves themselves: each logit's gradient is its move's advantage (over the moves'
        count), whatever the policy (for a tabular policy, the step of softmax policy
        mirror descent);
        ``"softmax"`` is not the paper's loss but the cross-entropy to
        ``softmax(A / move_temperature)``, the policy that maximises the expected
        advantage plus ``move_temperature`` times its entropy (the target of MPO and
        AWR, over every move): bounded, and it does not fade for moves the policy no
        longer plays (the learners page says why it exists);
        ``"regression"`` fits the logits, centred per state, to ``A / move_temperature`` by
        squared error: at its optimum the same policy as ``"softmax"``, but every move's
        advantage counts alike, not only the best moves' share
    :param move_temperature: ``move_weights="softmax"`` or ``"regression"``: the
        temperature, in the units of the advantages (per-state standard deviations with
        ``normalize_advantage``)
    :param rollout_temperature: a policy of finite moves with ``move_candidates="all"``:
        the env continues with a move drawn from ``softmax(logits / rollout_temperature)``
        (1: from the policy itself, the default; 0: its most likely move, the one
        ``predict(deterministic=True)`` plays, so that the states trained on are those the
        deterministic policy visits; every move is scored in every state either way)
    :param n_epochs: passes over an update's samples (1: the paper's one gradient step)
    :param batch_size: branch mode, states per gradient step within a pass, drawn in a
        random order from torch's generator (``None``: all of them, one step per pass)
    :param branch_hold: experimental (no shipped config uses it; a study config did):
        the steps the candidate is played before ``branch_continuation``
        (1 to ``branch_horizon``): with ``"baseline"``, a heading held for a few steps
        and then the straight line, the candidates of the MPC reference
        (:class:`~sb3_robosoccer.planners.MPCPolicy`, ``hold``)
    :param ent_coef: entropy bonus coefficient (0: the paper has none)
    :param max_grad_norm: clip the gradient to this norm; ``None`` (the paper) leaves it
    :param stats_window_size: episodes averaged by the ``rollout/`` logs
    :param tensorboard_log: the tensorboard log directory (``None``: no tensorboard)
    :param policy_kwargs: arguments of the policy; ``optimizer_class`` defaults to
        ``th.optim.Adam`` and ``optimizer_kwargs`` to ``dict(weight_decay=1e-4)`` (the
        paper), each only when not given
    :param verbose: 0 silent, 1 info (the logs), 2 debug
    :param seed: seeds Python, numpy, torch, the env and the choice of the continuing
        action, so a run repeats on the CPU
    :param device: ``"cpu"``, ``"cuda"`` or ``"auto"`` (the small MLP is fastest on the CPU)
    :param _init_setup_model: whether to build the network at construction
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MlpPolicy,
        "HeadingChoicePolicy": HeadingChoicePolicy,
    }
    policy: BatchMeanPolicy
    rollout_buffer: BranchRolloutBuffer | EpisodeRolloutBuffer  # type: ignore[assignment]

    def __init__(
        self,
        policy: str | type[BatchMeanPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 8e-3,
        n_steps: int = 1,
        n_action_samples: int | None = None,
        gamma: float = 0.99,
        advantage: Literal["branch", "episode"] = "branch",
        normalize_advantage: bool = False,
        action_clipping: Literal["component", "radial"] = "component",
        branch_horizon: int = 1,
        branch_continuation: Literal["hold", "baseline", "policy"] = "hold",
        branch_hold: int = 1,
        move_candidates: Literal["all", "sample"] | None = None,
        move_weights: Literal["policy", "uniform", "softmax", "regression"] = "policy",
        move_temperature: float = 1.0,
        rollout_temperature: float = 1.0,
        n_epochs: int = 1,
        batch_size: int | None = None,
        ent_coef: float = 0.0,
        max_grad_norm: float | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if advantage not in ADVANTAGES:
            raise ValueError(f"advantage must be one of {ADVANTAGES}, got {advantage!r}")
        if action_clipping not in ACTION_CLIPPINGS:
            raise ValueError(f"action_clipping must be one of {ACTION_CLIPPINGS}, got {action_clipping!r}")
        if n_action_samples is not None and int(n_action_samples) < 2:
            raise ValueError(f"n_action_samples (K) must be at least 2, got {n_action_samples}")
        if move_candidates is not None and move_candidates not in MOVE_CANDIDATES:
            raise ValueError(f"move_candidates must be one of {MOVE_CANDIDATES}, got {move_candidates!r}")
        if move_weights not in MOVE_WEIGHTS:
            raise ValueError(f"move_weights must be one of {MOVE_WEIGHTS}, got {move_weights!r}")
        if int(n_epochs) < 1:
            raise ValueError(f"n_epochs must be at least 1, got {n_epochs}")
        if batch_size is not None and (int(batch_size) < 1 or advantage != "branch"):
            raise ValueError(
                f"batch_size must be at least 1, and goes with advantage='branch', got {batch_size}"
            )
        if not float(move_temperature) > 0:
            raise ValueError(f"move_temperature must be positive, got {move_temperature}")
        if not float(rollout_temperature) >= 0:
            raise ValueError(f"rollout_temperature must be >= 0, got {rollout_temperature}")
        if move_weights != "policy" and move_candidates == "sample":
            raise ValueError("move_weights goes with move_candidates='all' (drawn moves weigh themselves)")
        if int(n_steps) < 1:
            raise ValueError(f"n_steps must be at least 1, got {n_steps}")
        if int(branch_horizon) < 1:
            raise ValueError(f"branch_horizon must be at least 1, got {branch_horizon}")
        if branch_continuation not in BRANCH_CONTINUATIONS:
            raise ValueError(
                f"branch_continuation must be one of {BRANCH_CONTINUATIONS}, got {branch_continuation!r}"
            )
        if not 1 <= int(branch_hold) <= int(branch_horizon):
            raise ValueError(
                f"branch_hold must be in [1, branch_horizon = {branch_horizon}], got {branch_hold}"
            )
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            ent_coef=ent_coef,
            max_grad_norm=max_grad_norm,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
        )
        # None is resolved in _setup_model, once the policy tells whether it chooses among moves.
        self.n_action_samples: int | None = None if n_action_samples is None else int(n_action_samples)
        self.move_candidates = move_candidates
        self.move_weights = move_weights
        self.move_temperature = float(move_temperature)
        self.rollout_temperature = float(rollout_temperature)
        self.n_epochs = int(n_epochs)
        self.batch_size = None if batch_size is None else int(batch_size)
        self.advantage = advantage
        self.normalize_advantage = normalize_advantage
        self.action_clipping = action_clipping
        self.branch_horizon = int(branch_horizon)
        self.branch_continuation = branch_continuation
        self.branch_hold = int(branch_hold)

        # The paper's optimizer, unless the user chose another (on a copy: not the caller's dict).
        self.policy_kwargs = dict(self.policy_kwargs)
        self.policy_kwargs.setdefault("optimizer_class", th.optim.Adam)
        self.policy_kwargs.setdefault("optimizer_kwargs", dict(weight_decay=1e-4))

        # Per env, the targets reached and collisions of the running episode, and of the
        # last finished episodes (for rollout/ep_targets_reached_mean, ep_collisions_mean).
        self._ep_targets: np.ndarray | None = None
        self._ep_collisions: np.ndarray | None = None
        self.ep_targets_buffer: deque[float] | None = None
        self.ep_collisions_buffer: deque[float] | None = None
        self._choice_rng = np.random.default_rng(seed)

        if _init_setup_model:
            self._setup_model()
            self._check_trainable()

    # -- setup --------------------------------------------------------------------------
    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if self.env is not None:
            self._check_env(self.env)
        self._build_policy()
        self._resolve_moves()
        if self.advantage == "branch":
            self.rollout_buffer = BranchRolloutBuffer(
                self.n_steps,
                self.n_envs,
                self.n_action_samples,
                self.observation_space,
                self.action_space,  # type: ignore[arg-type]
                device=self.device,
            )
        else:
            self.rollout_buffer = EpisodeRolloutBuffer(
                self.n_envs,
                self.n_action_samples,
                self.observation_space,
                self.action_space,  # type: ignore[arg-type]
                gamma=self.gamma,
                device=self.device,
            )
        self._maybe_recommend_cpu(mlp_class_name=BatchMeanPolicy.__name__)

    @property
    def finite_moves(self) -> bool:
        """Whether the policy chooses among a finite set of moves (``moves``, ``logits``, ``n_moves``)."""
        policy = getattr(self, "policy", None)
        return callable(getattr(policy, "moves", None)) and callable(getattr(policy, "logits", None))

    def _resolve_moves(self) -> None:
        """K and the candidates of the policy now built: every move of a policy of finite
        moves (``move_candidates="all"``, the default), or K drawn ones."""
        if not self.finite_moves:
            for name, value, default in (
                ("move_candidates", self.move_candidates, None),
                ("rollout_temperature", self.rollout_temperature, 1.0),
            ):
                if value != default:
                    raise ValueError(
                        f"{name} goes with a policy that chooses among a finite set of moves "
                        f"(HeadingChoicePolicy), not {type(self.policy).__name__}"
                    )
            self.n_action_samples = self.n_action_samples or DEFAULT_SAMPLES
            return
        if self.advantage != "branch":
            raise ValueError(
                f"{type(self.policy).__name__} is trained in branch mode (advantage='branch'): "
                "every move is scored from the same state"
            )
        self.move_candidates = self.move_candidates or "all"
        n_moves = int(self.policy.n_moves)  # type: ignore[union-attr]
        if self.move_candidates == "sample":
            if self.rollout_temperature != 1.0:
                raise ValueError("rollout_temperature goes with move_candidates='all'")
            self.n_action_samples = self.n_action_samples or DEFAULT_SAMPLES
            return
        if self.n_action_samples not in (None, n_moves):
            raise ValueError(
                f"move_candidates='all' scores every one of the policy's {n_moves} moves: leave "
                f"n_action_samples unset (or {n_moves}), got {self.n_action_samples}; or draw K moves "
                "with move_candidates='sample'"
            )
        self.n_action_samples = n_moves

    def _check_trainable(self) -> None:
        """Refuse to train a policy with a shield that forbids moves: it is trained as it
        acts, and a forbidden move has no gradient. Checked at construction and before
        learning, not at load: a saved model may act with such a shield
        (``robosoccer model act --shield M``)."""
        if (
            self.finite_moves
            and getattr(self.policy, "shield", None) is not None
            and getattr(self.policy, "shield_penalty", 0) is None
        ):
            raise ValueError(
                "a HeadingChoicePolicy is trained as it acts, through its shield: give the shield a "
                "shield_penalty (a shield that forbids moves leaves them no gradient)"
            )

    def set_random_seed(self, seed: int | None = None) -> None:
        """Seed Python, numpy, torch, the env, and the choice of the continuing action."""
        super().set_random_seed(seed)
        if seed is not None:
            self._choice_rng = np.random.default_rng(seed)

    def _check_env(self, env: VecEnv) -> None:
        """Fail early, with the reason, on an env this mode cannot learn from."""

        def offers(name: str) -> bool:  # a batched VecEnv method, or one of every sub-env
            return callable(getattr(env, name, None)) or env.has_attr(name)

        if self.advantage == "branch":
            if offers("score_actions"):
                return
            raise ValueError(
                "BatchMeanREINFORCE(advantage='branch') needs an env with score_actions(actions (K, "
                "act_dim)) -> (K,) rewards, to score K candidate actions from the same state without "
                f"stepping; {_describe_env(env)} is not one. Use an env that can score candidate "
                "actions (sb3_robosoccer.RoboSoccerEnv) or another algorithm."
            )
        missing = [name for name in ("get_state", "set_state") if not offers(name)]
        if missing:
            raise ValueError(
                "BatchMeanREINFORCE(advantage='episode') needs an env with get_state() and "
                "set_state(state), to run K rollouts from the same start state; "
                f"{_describe_env(env)} is not one (it lacks {', '.join(missing)})."
            )

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        assert self.env is not None, "BatchMeanREINFORCE needs an env to learn: pass one or call set_env()"
        self._check_env(self.env)
        fresh = reset_num_timesteps or self._last_obs is None
        total_timesteps, callback = super()._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        n_envs = self.env.num_envs
        if fresh or self._ep_targets is None or len(self._ep_targets) != n_envs:
            self._ep_targets = np.zeros(n_envs)
            self._ep_collisions = np.zeros(n_envs)
        if self.ep_targets_buffer is None or reset_num_timesteps:
            self.ep_targets_buffer = deque(maxlen=self._stats_window_size)
            self.ep_collisions_buffer = deque(maxlen=self._stats_window_size)
        return total_timesteps, callback

    # -- sampling, scoring and the loss (small pieces, each testable) --------------------
    def sample_actions(self, obs: th.Tensor) -> th.Tensor:
        """K raw samples of the policy in every state, drawn at once.

        :param obs: ``(n, *obs_shape)`` observations
        :return: (n, K, act_dim)
        """
        distribution = self.policy.get_distribution(obs).distribution  # torch Normal, batch (n, act_dim)
        return distribution.sample((self.n_action_samples,)).transpose(0, 1)

    def sample_moves(self, obs: th.Tensor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The K candidate moves of a policy of finite moves in every state.

        ``move_candidates="all"``: every move, in the policy's order; ``"sample"``: K moves
        drawn from ``softmax(logits)`` (with replacement).

        :param obs: ``(n, *obs_shape)`` observations
        :return: ``(actions (n, K, act_dim), choices (n, K), probabilities (n, M))``
        """
        logits = self._move_logits(obs)
        moves = self.policy.moves(obs)  # type: ignore[operator]
        n, K = logits.shape[0], self.n_action_samples
        if self.move_candidates == "all":
            choices = th.arange(K, device=logits.device).expand(n, K)
        else:
            choices = th.distributions.Categorical(logits=logits).sample((K,)).transpose(0, 1)
        actions = moves[th.arange(n, device=logits.device)[:, None], choices]
        probabilities = th.softmax(logits.double(), -1)
        return actions.cpu().numpy(), choices.cpu().numpy(), probabilities.cpu().numpy()

    def _move_logits(self, obs: th.Tensor) -> th.Tensor:
        """The scores of the moves as the policy acts: through its shield if it has one
        (``shield_penalty`` lowers the unsafe moves' scores by a constant, so the network
        learns what the shielded choice should be)."""
        if getattr(self.policy, "shield", None) is not None:
            return self.policy.logits(obs, shielded=True)  # type: ignore[operator]
        return self.policy.logits(obs)  # type: ignore[operator]

    def _choose_continuing(self, probabilities: np.ndarray | None, n_envs: int) -> np.ndarray:
        """Which of the K candidates every env plays on: one drawn from the policy (uniform
        over K samples of it; by its probabilities when every move is a candidate, sharpened
        by ``rollout_temperature``: 0, the most likely move)."""
        if probabilities is None or self.move_candidates != "all":
            return self._choice_rng.integers(self.n_action_samples, size=n_envs)
        temperature = self.rollout_temperature
        if temperature == 0:
            return probabilities.argmax(-1)
        if temperature != 1:
            log_p = np.log(np.maximum(probabilities, 1e-300)) / temperature
            probabilities = np.exp(log_p - log_p.max(-1, keepdims=True))
        cumulative = np.cumsum(probabilities, axis=-1)
        draws = self._choice_rng.random(n_envs)[:, None] * cumulative[:, -1:]
        return np.minimum((draws >= cumulative).sum(-1), probabilities.shape[-1] - 1)

    def log_prob_of_samples(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """``log pi(actions[s, k] | obs[s])`` of K samples per state.

        The policy runs once per state; the K samples of a state are scored against its
        one Gaussian (the (K, n, act_dim) samples broadcast over the (n, act_dim)
        distribution, the log-density summed over the action axis only).

        :param obs: ``(n, *obs_shape)``
        :param actions: (n, K, act_dim)
        :return: (n, K)
        """
        return self._grouped_log_prob(self.policy.get_distribution(obs), actions)

    @staticmethod
    def _grouped_log_prob(distribution: Distribution, actions: th.Tensor) -> th.Tensor:
        """(n, K) log-densities of (n, K, act_dim) samples under a batch-(n, act_dim) Gaussian."""
        return distribution.distribution.log_prob(actions.transpose(0, 1)).sum(dim=-1).transpose(0, 1)

    def compute_loss(self, samples: BatchMeanSamples) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """The loss of one update and what it is made of.

        :return: ``(loss, log_prob (S, G), entropy (S,))`` with ``loss =
            batch_mean_loss(log_prob, advantages) - ent_coef * mean(entropy)``; every
            state's G samples share one evaluation of the policy
        """
        if samples.choices is not None:
            return self._moves_loss(samples)
        distribution = self.policy.get_distribution(samples.observations)
        log_prob = self._grouped_log_prob(distribution, samples.actions)
        entropy = distribution.entropy()
        assert entropy is not None  # a Gaussian has one
        loss = batch_mean_loss(log_prob, samples.advantages) - self.ent_coef * entropy.mean()
        return loss, log_prob, entropy

    def _moves_loss(self, samples: BatchMeanSamples) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """The loss of a policy of finite moves (class docstring, "Policies of finite moves").

        K drawn moves: the paper's ``-mean(A log pi(k | s))``. Every move: the same
        estimator's expectation over the policy's draw, ``-(1/S) sum_s sum_k pi(k | s) A_sk
        log pi(k | s)``, with ``pi`` held constant (the exact gradient of the expected
        advantage of one decision); with ``move_weights="uniform"`` every move's term
        counts once, ``-(1/S) sum_s (1/K) sum_k A_sk log pi(k | s)``; with ``"softmax"``
        the cross-entropy to the tempered advantages' softmax, ``-(1/S) sum_s sum_k
        softmax(A_s / T)_k log pi(k | s)``; with ``"regression"`` the squared error of the
        centred logits, ``(1/S) sum_s (1/K) sum_k (z_sk - mean_j z_sj - A_sk / T)^2``.
        """
        assert samples.choices is not None
        log_pi = th.log_softmax(self._move_logits(samples.observations), -1)
        log_prob = log_pi.gather(1, samples.choices)
        entropy = -(log_pi.exp() * log_pi).sum(-1)
        advantages = samples.advantages
        if self.move_candidates == "all" and self.move_weights == "regression":
            centred = log_pi - log_pi.mean(-1, keepdim=True)  # the logits less their mean
            residual = centred - advantages / self.move_temperature
            return (residual**2).mean() - self.ent_coef * entropy.mean(), log_prob, entropy
        if self.move_candidates == "all" and self.move_weights == "policy":
            advantages = advantages * log_prob.detach().exp() * advantages.shape[1]
        elif self.move_candidates == "all" and self.move_weights == "softmax":
            advantages = th.softmax(advantages / self.move_temperature, 1) * advantages.shape[1]
        loss = batch_mean_loss(log_prob, advantages) - self.ent_coef * entropy.mean()
        return loss, log_prob, entropy

    def _env_actions(self, actions: np.ndarray) -> np.ndarray:
        """What the env receives for raw samples (``action_clipping``)."""
        if self.action_clipping == "component":
            return np.clip(actions, self.action_space.low, self.action_space.high)  # type: ignore[attr-defined]
        return actions

    def score_candidates(
        self, env: VecEnv, actions: np.ndarray, chosen: np.ndarray | None = None
    ) -> np.ndarray:
        """Rewards of K candidate actions per env from the envs' current states.

        Prefers the VecEnv's own batched ``score_actions`` (one call); otherwise calls
        each env's ``score_actions`` through ``env_method``. A VecEnv whose
        ``scores_with_chosen`` is true (the team VecEnv) also gets ``chosen``.

        :param actions: (n_envs, K, act_dim) the actions as the envs receive them
        :param chosen: (n_envs,) the index of the candidate each env will play
        :return: (n_envs, K)
        """
        batched = getattr(env, "score_actions", None)
        multi = {}
        team = getattr(env, "scores_with_chosen", False)
        if self.branch_horizon > 1:
            if not callable(batched):
                raise ValueError(
                    "branch_horizon > 1 needs a VecEnv whose score_actions takes horizon, gamma and "
                    "continuation (sb3_robosoccer.make_vec_env, make_team_vec_env)"
                )
            continuation: Any = self.branch_continuation
            if continuation == "policy":
                if team:
                    raise ValueError(
                        "branch_continuation='policy' is for the single-team VecEnv; the team VecEnv's "
                        "branches continue with hold or baseline"
                    )
                continuation = self._policy_continuation
            multi = dict(horizon=self.branch_horizon, gamma=self.gamma, continuation=continuation)
            if self.branch_hold > 1:  # only then: VecEnvs without the keyword keep working
                multi["hold"] = self.branch_hold
        if callable(batched) and chosen is not None and team:
            rewards = np.asarray(batched(actions, chosen=chosen, **multi), dtype=np.float64)
        elif callable(batched):
            rewards = np.asarray(batched(actions, **multi), dtype=np.float64)
        else:
            rewards = np.stack(
                [
                    np.asarray(env.env_method("score_actions", actions[i], indices=[i])[0], dtype=np.float64)
                    for i in range(env.num_envs)
                ]
            )
        if rewards.shape != actions.shape[:2]:
            raise ValueError(f"score_actions returned shape {rewards.shape}, expected {actions.shape[:2]}")
        return rewards

    def _policy_continuation(self, obs: np.ndarray) -> np.ndarray:
        """``branch_continuation="policy"``: the current policy's actions (drawn from it, as
        the env would be played on) for the controlled agent's observations in the branch
        copies; the env's own observations, unnormalized."""
        with th.no_grad():
            tensor = th.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
            actions = self.policy._predict(tensor, deterministic=False)
        return self._env_actions(actions.cpu().numpy())

    # -- rollouts ----------------------------------------------------------------------
    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: RolloutBuffer,  # type: ignore[override]
        n_rollout_steps: int,
    ) -> bool:
        """Fill the buffer for one update (branch: ``n_rollout_steps`` decisions; episode: K rollouts).

        :return: False if a callback stopped the training
        """
        assert self._last_obs is not None, "No previous observation was provided"
        self.policy.set_training_mode(False)
        if self.advantage == "branch":
            return self._collect_branch(env, callback, n_rollout_steps)
        return self._collect_episodes(env, callback)

    def _collect_branch(self, env: VecEnv, callback: BaseCallback, n_rollout_steps: int) -> bool:
        buffer = self.rollout_buffer
        assert isinstance(buffer, BranchRolloutBuffer)
        buffer.reset()
        callback.on_rollout_start()
        n_envs, K = env.num_envs, self.n_action_samples
        rows = np.arange(n_envs)
        n_steps = 0
        while n_steps < n_rollout_steps:
            choices = probabilities = None
            with th.no_grad():
                obs_tensor = obs_as_tensor(self._last_obs, self.device)  # type: ignore[arg-type]
                if self.finite_moves:
                    samples, choices, probabilities = self.sample_moves(obs_tensor)
                else:
                    samples = self.sample_actions(obs_tensor).cpu().numpy()  # (n_envs, K, act_dim)
            candidates = self._env_actions(samples)
            # Drawn before scoring, so that an env that scores with the teammates' actions
            # as they will be played (the team VecEnv) can be told which they are.
            chosen = self._choose_continuing(probabilities, n_envs)
            rewards = self.score_candidates(env, candidates, chosen)
            actions = candidates[rows, chosen]

            new_obs, _, dones, infos = env.step(actions)
            self.num_timesteps += n_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            self._update_episode_metrics(infos, dones, np.ones(n_envs, dtype=bool))
            buffer.add(self._last_obs, samples, rewards, choices)  # type: ignore[arg-type]
            n_steps += 1
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones

        buffer.compute_advantages(self.normalize_advantage)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _collect_episodes(self, env: VecEnv, callback: BaseCallback) -> bool:
        buffer = self.rollout_buffer
        assert isinstance(buffer, EpisodeRolloutBuffer)
        buffer.reset()
        # Before the reset: a rollout start is a clean boundary for checkpoints and resume.
        callback.on_rollout_start()
        n_envs = env.num_envs
        start_obs = env.reset()
        start_states = env.env_method("get_state")
        for k in range(self.n_action_samples):
            if k > 0:
                env.reset()  # wrappers (Monitor) start a clean episode; then back to the start state
                for i, state in enumerate(start_states):
                    env.env_method("set_state", state, indices=[i])
            assert self._ep_targets is not None and self._ep_collisions is not None
            self._ep_targets[:] = 0
            self._ep_collisions[:] = 0
            obs = np.array(start_obs, copy=True)
            active = np.ones(n_envs, dtype=bool)
            while active.any():
                with th.no_grad():
                    obs_tensor = obs_as_tensor(obs, self.device)
                    samples = self.policy.get_distribution(obs_tensor).sample().cpu().numpy()
                samples = samples.reshape(n_envs, -1)
                new_obs, rewards, dones, infos = env.step(self._env_actions(samples))
                self.num_timesteps += n_envs
                callback.update_locals(locals())
                if not callback.on_step():
                    return False
                live = np.flatnonzero(active)
                self._update_info_buffer([infos[i] for i in live], dones[live])
                self._update_episode_metrics(infos, dones, active)
                buffer.add(k, obs, samples, rewards, active)
                active &= ~dones
                obs = new_obs
            self._last_obs = obs  # type: ignore[assignment]
            self._last_episode_starts = dones

        buffer.compute_advantages(self.normalize_advantage)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _update_episode_metrics(
        self, infos: list[dict[str, Any]], dones: np.ndarray, live: np.ndarray
    ) -> None:
        """Accumulate ``targets_reached`` and ``collisions`` per env; file them at episode ends."""
        assert self._ep_targets is not None and self._ep_collisions is not None
        assert self.ep_targets_buffer is not None and self.ep_collisions_buffer is not None
        index = np.flatnonzero(live)
        try:  # every info has both counts (this package's envs): passes in C
            n = len(infos)
            targets = np.fromiter(map(_TARGETS, infos), np.float64, n)[index]
            collisions = np.fromiter(map(_COLLISIONS, infos), np.float64, n)[index]
            rows = index
        except KeyError:  # some have neither or one: those with neither are not counted
            counted = [
                (i, info.get("targets_reached", 0), info.get("collisions", 0))
                for i in index.tolist()
                if "targets_reached" in (info := infos[i]) or "collisions" in info
            ]
            if not counted:
                return
            rows, targets, collisions = (np.asarray(column) for column in zip(*counted, strict=True))
        self._ep_targets[rows] += targets
        self._ep_collisions[rows] += collisions
        for i in rows[dones[rows]].tolist():
            self.ep_targets_buffer.append(float(self._ep_targets[i]))
            self.ep_collisions_buffer.append(float(self._ep_collisions[i]))
            self._ep_targets[i] = 0
            self._ep_collisions[i] = 0

    # -- training ----------------------------------------------------------------------
    def train(self) -> None:
        """Gradient steps on the buffer's K x states rows (branch) or K rollouts (episode):
        one per pass (``n_epochs``), or one per ``batch_size`` states of each pass."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        samples = self.rollout_buffer.get()
        losses = []
        for _ in range(self.n_epochs):
            for batch in self._batches(samples):
                loss, _, entropy = self.compute_loss(batch)
                losses.append(self._gradient_step(loss))
        self._n_updates += 1

        self.logger.record("train/loss", float(np.mean(losses)))
        self.logger.record("train/advantage_std", samples.advantages.std(unbiased=False).item())
        self.logger.record("train/entropy", entropy.mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if isinstance(self.rollout_buffer, BranchRolloutBuffer):
            self.logger.record("train/reward_mean", float(self.rollout_buffer.rewards.mean()))
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())

    def _batches(self, samples: BatchMeanSamples) -> list[BatchMeanSamples]:
        """The samples whole, or their states in ``batch_size`` groups in a random order."""
        n = samples.observations.shape[0]
        if self.batch_size is None or self.batch_size >= n:
            return [samples]
        order = th.randperm(n)
        return [
            BatchMeanSamples(*(None if t is None else t[order[i : i + self.batch_size]] for t in samples))
            for i in range(0, n, self.batch_size)
        ]

    def dump_logs(self, iteration: int = 0) -> None:
        """SB3's logs plus the mean targets reached and collisions of the last episodes."""
        if self.ep_targets_buffer:
            self.logger.record("rollout/ep_targets_reached_mean", safe_mean(list(self.ep_targets_buffer)))
            self.logger.record("rollout/ep_collisions_mean", safe_mean(list(self.ep_collisions_buffer or [])))
        super().dump_logs(iteration)

    def learn(
        self: SelfBatchMeanREINFORCE,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 100,
        tb_log_name: str = "BatchMeanREINFORCE",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfBatchMeanREINFORCE:
        """Train for ``total_timesteps`` env steps (see the class docstring for the update count).

        :param log_interval: updates between two dumps of the logs
        """
        self._check_trainable()
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """The policy's action, clipped as in training (``action_clipping``).

        ``"component"``: SB3's own ``predict`` (clipped to the Box per component).
        ``"radial"``: the action scaled to length at most 1 (:func:`radial_clip`), which
        is in the Box and moves the agent as the raw sample would have in training.
        """
        if self.action_clipping == "component":
            return super().predict(observation, state, episode_start, deterministic)
        return radial_predict(self.policy, observation, deterministic), state

    def _excluded_save_params(self) -> list[str]:
        # The per-env running sums belong to the episodes in progress in the current env.
        return [*super()._excluded_save_params(), "_ep_targets", "_ep_collisions"]


def _describe_env(env: VecEnv) -> str:
    """The env's id (``'Pendulum-v1'``) or, without a spec, its class name."""
    try:
        spec = env.get_attr("spec", indices=[0])[0]
    except AttributeError:
        spec = None
    if spec is not None and getattr(spec, "id", None):
        return repr(spec.id)
    try:
        return type(env.get_attr("unwrapped", indices=[0])[0]).__name__
    except AttributeError:
        return type(env).__name__
