"""A policy that picks one of H + 1 moves, scored per entity: the student of the greedy planner.

:class:`HeadingChoicePolicy` acts with a ``Box`` action, as every policy of the project,
but chooses it among H + 1 moves (:func:`~sb3_robosoccer.planners.greedy.heading_choices`):
choice 0 is the straight line (the unit vector to the current target, read from the
observation's ``dx_t, dy_t``), choices 1..H full-speed headings at the fixed angles
``2 pi (k - 1) / H``. Its scores (logits) of the choices, over the ``entities``
observation (:mod:`sb3_robosoccer.sim.observation`), are

    s(o) = psi(own) + max_e phi(own, slot_e),

``psi`` and ``phi`` two MLPs with H + 1 outputs, the max over the entities in view
(masked slots never count; no entity: ``psi`` alone). Every entity scores every move
with the same network, so the policy runs on any number of slots (``predict`` takes
observations of any slot count: :attr:`HeadingChoicePolicy.any_entity_slots`; evaluation
shows it every entity of the domain), and the max lets the
most threatening entity veto a move: the form of the one-step planner it imitates, whose
score of a move is its progress minus the collisions it causes. ``pooling="sum"`` adds
the entities' scores up instead (the form of a collision count), ``"maxsum"`` does both
with two sets of per-entity scores. Deterministic actions
are the best-scored move; stochastic ones are drawn from ``softmax(s)``.

It is trained by :class:`~sb3_robosoccer.dagger.DAgger` (``policy: HeadingChoicePolicy``),
by cross-entropy onto the move nearest the expert's label
(:meth:`HeadingChoicePolicy.imitation_loss`); with ``expert: greedy``
(:class:`~sb3_robosoccer.planners.greedy.GreedyPolicy` over the same headings) every
label is exactly one of the moves. :class:`~sb3_robosoccer.reinforce.BatchMeanREINFORCE`
trains it from reward alone, as a categorical policy over its moves (every move scored
from the same state). It has no value function and no Gaussian, so PPO does not train it.
``save``/``load``/``predict`` are SB3's; the fast
numpy path (:class:`~sb3_robosoccer.agents.inference.FastPolicy`) does not cover it, and team
evaluation uses ``predict``, which runs in blocks of :data:`INFERENCE_ENTITIES` entity slots.

``clearance=True`` adds, per entity, the one-step geometry the planner scores: for every
move k the predicted gap ``|p_e + v_e - s_a u_k| - r_e - r_a`` between the agent after
the move (its step length ``s_a`` along the move's unit vector ``u_k``) and the entity
after one step at its observed velocity (constant-velocity prediction, what the
observation allows), H + 1 more inputs of ``phi``, computed from the slot's own numbers.
``progress=True`` adds the other half of the planner's score to ``psi``'s inputs: every
move's change of the distance to the current target, in step lengths
(``(|t - s_a u_k| - |t|) / s_a``, -1 straight at a target farther than a step).
``lookahead=L`` (L > 0) adds, per entity, two more sets of H + 1 inputs of ``phi``: for
every move held for L steps, the least predicted gap over those steps with the entity at
its observed velocity, and with the entity chasing the agent (each step, at its observed
speed, toward where the agent is at the step's start: the chase rule of
:mod:`sb3_robosoccer.sim.world` without a delay, a turn limit or heading noise). The
second is right for a chaser of this agent and the first, roughly, for everything else;
the slot's velocity tells the network which. ``lookahead_hold=h`` (0 < h < L) follows the
path of the learner's branches instead (``branch_hold: h``, ``branch_continuation:
baseline``): every move held for h steps, then straight at the current target at the
agent's step length.

``context=True`` lets each entity's scores depend on the others: after ``phi``'s first
layer (and its ``ReLU``), every slot's features ``h_e`` become ``h_e + W max_e' h_e'``,
the max over the entities in view (one round of pooled context, as in PointNet's
segmentation head or a deep set's equivariant layer; ``W`` is ``phi_context``). Without
it an entity scores a move alone, and the pooling cannot represent a dodge away from one
chaser that runs into another.

The weights of the first layer of ``phi`` are split into the own and the slot part (the
same function as one layer over the concatenation), so the agent's own part is computed
once, not once per slot. With a gradient (training) ``phi`` runs on the slots in view
only, not on the padding (the same scores and gradients); acting, on every slot.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_robosoccer.planners.greedy import heading_choices
from sb3_robosoccer.policies.extractors import _slots_of
from sb3_robosoccer.policies.residual import TARGET_INDICES
from sb3_robosoccer.sim.kernels import ENTITY_OWN, ENTITY_SLOT, lookahead_gaps
from sb3_robosoccer.sim.observation import STEPS_PER_SECOND

__all__ = ["POOLINGS", "REGRET_CLIP", "HeadingChoicePolicy", "regrets"]

#: How the per-entity scores are pooled: the most threatening entity (``max``), every
#: entity's share added up (``sum``, the form of a collision count), or both (``maxsum``,
#: two sets of per-entity scores).
POOLINGS = ("max", "sum", "maxsum")


#: The most a move's regret counts (points): one step can lose at most two step lengths of
#: route and one collision (3 points) unless the best move reaches a target (10 points),
#: which the cross-entropy already teaches; the clip keeps those rare rows from dominating.
REGRET_CLIP = 3.0


def regrets(expert_scores: th.Tensor, clip: float = REGRET_CLIP) -> th.Tensor:
    """(n, K) ``min(clip, max_j s_j - s_k)`` of (n, K) expert scores; rows that are not all
    finite (an agent the expert did not plan for) regret nothing."""
    scores = expert_scores.float()
    finite = th.isfinite(scores).all(-1, keepdim=True)
    safe = th.where(finite, scores, th.zeros_like(scores))
    out = (safe.amax(-1, keepdim=True) - safe).clamp(0.0, float(clip))
    return th.where(finite, out, th.zeros_like(out))


def _layers(sizes: list[int], activation: type[nn.Module]) -> list[nn.Module]:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers += [nn.Linear(sizes[i], sizes[i + 1]), activation()]
    return layers


#: Entity slots per block in inference (96 agents of crowd's 44 slots, 192 of 22): the
#: (rows, slots, width) intermediates of a block stay in the cache. Measured on crowd
#: (``studies/heading_blocks.py``, docs/performance.md).
INFERENCE_ENTITIES = 4224

#: Indices in an ``entities`` slot: the mask, and the kinds the shield keeps clear of:
#: opponents and teammates, what collisions count (targets never collide).
SLOT_MASK = ENTITY_SLOT - 1
OBSTACLE_KINDS = (7, 8)


class HeadingChoicePolicy(BasePolicy):
    """The best of the straight line and H headings, scored per entity (module docstring).

    :param observation_space: an ``entities`` observation space (13 own numbers, then
        slots of 13)
    :param action_space: a 2-D ``Box`` action space
    :param lr_schedule: learning rate schedule (the optimizer starts at ``lr_schedule(1)``)
    :param headings: H, the headings besides the straight line
    :param net_arch: hidden widths of ``phi``, the per-entity scorer (default [64, 64]:
        batched inference within 20 us per agent at 1024 agents of the crowd domain on
        one core, ``benchmarks/bench_extractors.py``)
    :param own_arch: hidden widths of ``psi``, the scorer of the agent's own features
    :param activation_fn: the activation of both
    :param target_indices: the observation's indices of ``dx_t, dy_t``
    :param pooling: over the entities, one of :data:`POOLINGS`
    :param clearance: add every move's predicted one-step gap to each entity to the
        inputs of ``phi`` (module docstring)
    :param progress: add every move's one-step change of the distance to the current
        target to the inputs of ``psi`` (module docstring)
    :param lookahead: 0 (default), or L: add every move's least predicted gap to each
        entity over L steps, constant velocity and chasing (module docstring), to the
        inputs of ``phi``
    :param lookahead_hold: 0 (default: the move held all L steps), or h: the lookahead's
        move held h steps, then straight at the current target (module docstring)
    :param context: add, after ``phi``'s first layer, a linear map of the max over the
        row's entities in view of that layer's features to every entity's (module
        docstring): each entity's scores then see the others
    :param shield: ``None`` (default), or a margin: acting (not the scores), skip every
        move whose predicted one-step gap to an opponent or a teammate (the observed
        ones, moved by their observed velocity: the clearance inputs' geometry) is below
        it, unless every move is (:meth:`shielded`); an attribute that can be set on a
        trained policy
    :param shield_penalty: ``None`` (default): the shield forbids those moves; a number:
        it lowers their scores by that much instead, so that the policy still takes an
        unsafe move it prefers by more (a chaser it cannot outrun, where dodging only
        loses progress)
    :param use_sde: must be False (what the project's algorithms pass)
    :param optimizer_class: the optimizer
    :param optimizer_kwargs: its arguments besides the learning rate
    :raises ValueError: another observation or action space, headings < 1, ``use_sde``
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        headings: int = 16,
        net_arch: list[int] | None = None,
        own_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        target_indices: tuple[int, int] | list[int] = TARGET_INDICES["entities"],
        pooling: str = "max",
        clearance: bool = False,
        progress: bool = False,
        lookahead: int = 0,
        lookahead_hold: int = 0,
        context: bool = False,
        shield: float | None = None,
        shield_penalty: float | None = None,
        use_sde: bool = False,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            normalize_images=False,
        )
        if use_sde:
            raise ValueError("HeadingChoicePolicy has no Gaussian: use_sde must be False")
        if not isinstance(action_space, spaces.Box) or action_space.shape != (2,):
            raise ValueError(f"HeadingChoicePolicy needs a 2-D Box action space, got {action_space}")
        if not isinstance(observation_space, spaces.Box):
            raise ValueError(f"HeadingChoicePolicy needs the entities observation, got {observation_space}")
        _slots_of(observation_space)
        if isinstance(headings, bool) or int(headings) < 1:
            raise ValueError(f"headings must be >= 1, got {headings}")
        for name, value in (("lookahead", lookahead), ("lookahead_hold", lookahead_hold)):
            if isinstance(value, bool) or int(value) != value or int(value) < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value}")
        if pooling not in POOLINGS:
            raise ValueError(f"pooling must be one of {', '.join(POOLINGS)}, got {pooling!r}")
        ix, iy = (int(i) for i in target_indices)
        if not (0 <= ix < ENTITY_OWN and 0 <= iy < ENTITY_OWN):
            raise ValueError(f"target_indices {tuple(target_indices)} outside the agent's own features")
        self.headings = int(headings)
        self.net_arch = [int(w) for w in (net_arch if net_arch is not None else [64, 64])]
        self.own_arch = [int(w) for w in (own_arch if own_arch is not None else [64])]
        if not self.net_arch or min(self.net_arch + self.own_arch, default=1) < 1:
            raise ValueError(f"net_arch needs at least one layer and positive widths, got {self.net_arch}")
        self.activation_fn = activation_fn
        self.target_indices = (ix, iy)
        self.pooling = pooling
        self.clearance = bool(clearance)
        self.progress = bool(progress)
        self.lookahead = int(lookahead)
        self.lookahead_hold = int(lookahead_hold)
        self.context = bool(context)
        self.shield = None if shield is None else float(shield)
        self.shield_penalty = None if shield_penalty is None else float(shield_penalty)
        choices = self.headings + 1
        pools = 2 if pooling == "maxsum" else 1
        width = self.net_arch[0]
        self.phi_own = nn.Linear(ENTITY_OWN, width)
        extra = (choices if self.clearance else 0) + (2 * choices if self.lookahead else 0)
        self.phi_slot = nn.Linear(ENTITY_SLOT + extra, width, bias=False)
        self.phi = nn.Sequential(
            activation_fn(),
            *_layers(self.net_arch, activation_fn),
            nn.Linear(self.net_arch[-1], choices * pools),
        )
        if self.context:  # only then: a model saved without it loads as it was
            self.phi_context = nn.Linear(width, width, bias=False)
        own_sizes = [ENTITY_OWN + (choices if self.progress else 0), *self.own_arch]
        self.psi = nn.Sequential(*_layers(own_sizes, activation_fn), nn.Linear(own_sizes[-1], choices))
        self.register_buffer("choices", th.as_tensor(heading_choices(self.headings), dtype=th.float32))
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)

    #: The policy scores observations of any number of entity slots (13 own numbers, then
    #: slots of 13), not only its observation space's: evaluation shows it every entity of
    #: the domain it runs on (:func:`~sb3_robosoccer.agents.adapters.domain_for_model`).
    any_entity_slots = True

    @property
    def n_moves(self) -> int:
        """How many moves it chooses among: the straight line and the H headings."""
        return self.headings + 1

    def obs_to_tensor(self, observation: Any) -> tuple[PyTorchObs, bool]:
        """SB3's, and also ``(n, 13 + 13 S)`` batches of any slot count ``S >= 1`` (the
        network is the same for every entity); anything else goes to SB3's shape check."""
        if isinstance(observation, np.ndarray) and observation.ndim == 2:
            width = observation.shape[1]
            if (
                width != self.observation_space.shape[0]
                and width > ENTITY_OWN
                and ((width - ENTITY_OWN) % ENTITY_SLOT == 0)
            ):
                return th.as_tensor(observation, dtype=th.float32, device=self.device), True
        return super().obs_to_tensor(observation)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.pop("normalize_images", None)  # no images: always False
        data.update(
            lr_schedule=self._dummy_schedule,
            headings=self.headings,
            net_arch=self.net_arch,
            own_arch=self.own_arch,
            activation_fn=self.activation_fn,
            target_indices=self.target_indices,
            pooling=self.pooling,
            clearance=self.clearance,
            progress=self.progress,
            lookahead=self.lookahead,
            lookahead_hold=self.lookahead_hold,
            context=self.context,
            shield=self.shield,
            shield_penalty=self.shield_penalty,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    # -- scores and moves -------------------------------------------------------------
    def _logits(self, obs: th.Tensor, shielded: bool = False) -> th.Tensor:
        obs = obs.float()
        own = obs[:, :ENTITY_OWN]
        slots = obs[:, ENTITY_OWN:].reshape(obs.shape[0], -1, ENTITY_SLOT)
        mask = slots[..., -1] > 0.5
        gaps = self._clearances(obs, own, slots) if self.clearance or shielded else None
        inputs = th.cat([slots, gaps], -1) if self.clearance else slots
        if self.lookahead:
            inputs = th.cat([inputs, self._lookahead_gaps(obs, own, slots)], -1)
        per_entity = self._per_entity(inputs, own, mask)
        K = self.headings + 1
        out = self.psi(th.cat([own, self._progress(obs, own)], -1) if self.progress else own)
        scoring = not th.is_grad_enabled()  # amax keeps its input for the gradient
        if self.pooling in ("max", "maxsum"):
            top = per_entity[..., :K]
            top = (top.masked_fill_ if scoring else top.masked_fill)(~mask[..., None], float("-inf"))
            top = top.amax(1)
            out = out + th.where(mask.any(1, keepdim=True), top, th.zeros_like(top))
        if self.pooling in ("sum", "maxsum"):
            part = per_entity[..., -K:]
            out = out + (part.mul_(mask[..., None]) if scoring else part * mask[..., None]).sum(1)
        return self._shield(out, slots, gaps) if shielded else out

    def _per_entity(self, inputs: th.Tensor, own: th.Tensor, mask: th.Tensor) -> th.Tensor:
        """(n, S, outputs) ``phi`` of every slot. With a gradient (training) only the slots
        in view go through it, and the others are 0, which no pooling reads: a batch of
        several domains is padded to the largest one's slot count, about half of it empty
        in the learner's mix (docs/performance.md, "The learner's updates")."""
        if not th.is_grad_enabled():
            return self._phi_every_slot(inputs, own)
        rows, cols = mask.nonzero(as_tuple=True)

        def context(hidden: th.Tensor) -> th.Tensor:  # every slot's row's max over its slots in view
            index = rows[:, None].expand(-1, hidden.shape[-1])
            pooled = hidden.new_zeros(mask.shape[0], hidden.shape[-1])
            return self.phi_context(pooled.scatter_reduce(0, index, hidden, "amax", include_self=True))[rows]

        first = self.phi_slot(inputs[rows, cols]).add_(self.phi_own(own)[rows])
        hidden = self._phi_layers(first, context if self.context else None)
        return hidden.new_zeros(*mask.shape, hidden.shape[-1]).index_put((rows, cols), hidden)

    def _phi_every_slot(self, inputs: th.Tensor, own: th.Tensor) -> th.Tensor:
        """(n, S, outputs) ``phi`` of every slot, masked or not, in place where the graph
        keeps no value it would overwrite (the same numbers): inference is bound by passes
        over (rows, slots, width) intermediates."""

        def context(hidden: th.Tensor) -> th.Tensor:  # every row's max over its slots in view
            in_view = (inputs[..., SLOT_MASK] > 0.5)[..., None]
            return self.phi_context((hidden * in_view).amax(1, keepdim=True))

        first = self.phi_slot(inputs).add_(self.phi_own(own)[:, None])
        return self._phi_layers(first, context if self.context else None)

    def _phi_layers(
        self, hidden: th.Tensor, context: Callable[[th.Tensor], th.Tensor] | None = None
    ) -> th.Tensor:
        """``phi`` after its first layer's sum, its ``ReLU`` in place (the graph keeps the
        output of a ``ReLU``, not its input). ``context``: the function that gives every
        slot ``phi_context`` of its row's pooled first-layer features (:attr:`context`),
        added after the first ``ReLU`` (``phi_context`` runs once per row, not per slot)."""
        for i, layer in enumerate(self.phi):
            hidden = hidden.relu_() if isinstance(layer, nn.ReLU) else layer(hidden)
            if i == 0 and context is not None:
                hidden = hidden + context(hidden)
        return hidden

    def _progress(self, obs: th.Tensor, own: th.Tensor) -> th.Tensor:
        """(n, H + 1) every move's change of the distance to the current target, in steps."""
        step = own[:, 2, None].clamp(min=1e-8)
        target = own[:, list(self.target_indices)]  # (n, 2)
        after = th.linalg.vector_norm(target[:, None] - step[..., None] * self.moves(obs), dim=-1)
        return (after - th.linalg.vector_norm(target, dim=-1, keepdim=True)) / step

    def _clearances(self, obs: th.Tensor, own: th.Tensor, slots: th.Tensor) -> th.Tensor:
        """(n, S, H + 1) every move's predicted gap to every slot's entity after one step."""
        after = slots[..., :2] + slots[..., 5:7] / STEPS_PER_SECOND  # the entity, one step on
        agent = own[:, 2, None, None] * self.moves(obs)  # (n, K, 2) the agent's displacement
        # |a - m|^2 = |a|^2 - 2 a.m + |m|^2, without the (n, S, K, 2) differences; in place
        square = th.bmm(after, agent.transpose(1, 2)).mul_(-2.0).add_((after**2).sum(-1, keepdim=True))
        square = square.add_((agent**2).sum(-1)[:, None])
        if th.is_grad_enabled():  # clamp's gradient reads its input
            return th.sqrt(square.clamp(min=0.0)) - slots[..., 4:5] - own[:, 3, None, None]
        return square.clamp_(min=0.0).sqrt_().sub_(slots[..., 4:5]).sub_(own[:, 3, None, None])

    @th.no_grad()
    def _lookahead_gaps(self, obs: th.Tensor, own: th.Tensor, slots: th.Tensor) -> th.Tensor:
        """(n, S, 2 (H + 1)) every move's least predicted gap to every slot's entity over
        :attr:`lookahead` steps of the move (held, or :attr:`lookahead_hold` steps and then
        straight at the target), the entity at its observed velocity, then chasing the agent
        at its observed speed (:func:`~sb3_robosoccer.sim.kernels.lookahead_gaps`; 0 in empty
        slots, which no pooling reads; no parameter is involved: no gradient)."""
        step = (own[:, 2, None, None] * self.moves(obs)).cpu().numpy()
        gaps = lookahead_gaps(
            slots[..., :2].cpu().numpy(),
            (slots[..., 5:7] / STEPS_PER_SECOND).cpu().numpy(),
            (slots[..., 4] + own[:, 3, None]).cpu().numpy(),
            (slots[..., SLOT_MASK] > 0.5).cpu().numpy(),
            step,
            self.lookahead,
            obs[:, list(self.target_indices)].cpu().numpy(),
            own[:, 2].cpu().numpy(),
            self.lookahead_hold,
        )
        return th.from_numpy(gaps).to(obs.device)

    def logits(self, obs: PyTorchObs, shielded: bool = False) -> th.Tensor:
        """(n, H + 1) the scores of the moves (blocks of :data:`INFERENCE_ENTITIES` entity
        slots when no gradient is recorded: every row is scored on its own, the same numbers
        up to the rounding of matrix products, which can depend on how many rows they hold);
        ``shielded``: as :meth:`shielded` leaves them, from the same one-step gaps."""
        assert isinstance(obs, th.Tensor)
        rows = max(1, INFERENCE_ENTITIES // max(1, (obs.shape[1] - ENTITY_OWN) // ENTITY_SLOT))
        if th.is_grad_enabled() or obs.shape[0] <= rows:
            return self._logits(obs, shielded)
        return th.cat([self._logits(block, shielded) for block in obs.split(rows)])

    def moves(self, obs: PyTorchObs) -> th.Tensor:
        """(n, H + 1, 2) the actions of the moves: the straight line (0 on a target), the headings."""
        assert isinstance(obs, th.Tensor)
        offset = obs[:, list(self.target_indices)].float()
        straight = offset / th.clamp(th.linalg.vector_norm(offset, dim=-1, keepdim=True), min=1e-8)
        return th.cat([straight[:, None], self.choices.expand(obs.shape[0], -1, -1)], 1)

    def shielded(self, obs: th.Tensor, logits: th.Tensor) -> th.Tensor:
        """``logits`` with the moves that the observation predicts to end within ``shield``
        of an obstacle set to ``-inf`` (or lowered by ``shield_penalty``): every move whose
        one-step gap (the clearance inputs' constant-velocity geometry) to an opponent or
        a teammate is below the margin, unless every move is (then the scores are left as
        they are: the least bad move is the policy's to choose)."""
        obs = obs.float()
        own = obs[:, :ENTITY_OWN]
        slots = obs[:, ENTITY_OWN:].reshape(obs.shape[0], -1, ENTITY_SLOT)
        return self._shield(logits, slots, self._clearances(obs, own, slots))

    def _shield(self, logits: th.Tensor, slots: th.Tensor, gaps: th.Tensor) -> th.Tensor:
        kind = slots[..., OBSTACLE_KINDS[0]] + slots[..., OBSTACLE_KINDS[1]]
        obstacle = (slots[..., SLOT_MASK] > 0.5) & (kind > 0.5)
        unsafe = th.lt(gaps, float(self.shield)).logical_and_(obstacle[..., None]).any(1)
        unsafe &= ~unsafe.all(-1, keepdim=True)
        if self.shield_penalty is None:
            return logits.masked_fill(unsafe, float("-inf"))
        return logits - self.shield_penalty * unsafe.to(logits.dtype)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        logits = self.logits(observation, shielded=self.shield is not None)
        if deterministic:
            choice = logits.argmax(-1)
        else:
            choice = th.distributions.Categorical(logits=logits).sample()
        moves = self.moves(observation)
        return moves[th.arange(len(choice), device=moves.device), choice]

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)

    def label_choices(self, obs: th.Tensor, labels: th.Tensor) -> th.Tensor:
        """(n,) the move nearest each label action (ties: the lower, the straight line first)."""
        return th.linalg.vector_norm(self.moves(obs) - labels[:, None].float(), dim=-1).argmin(-1)

    def imitation_loss(
        self,
        obs: th.Tensor,
        labels: th.Tensor,
        expert_scores: th.Tensor | None = None,
        regret_weight: float = 0.0,
    ) -> th.Tensor:
        """What DAgger fits: the cross-entropy of the scores onto the move nearest each label,
        plus, with the expert's own scores of the moves (``expert_scores``, (n, H + 1), the
        greedy planner's), ``regret_weight`` times the expected regret of the policy's
        softmax, ``sum_k p_k regret_k`` (:func:`regrets`): the cost-sensitive part, which
        weighs a mistake by what it costs (a missed turn into a collision against a
        neighbouring heading) instead of counting every mistake the same. The regret term
        is experimental (DAgger's ``regret_weight``)."""
        logits = self.logits(obs)
        loss = nn.functional.cross_entropy(logits, self.label_choices(obs, labels))
        if expert_scores is not None and regret_weight:
            expected = (th.softmax(logits, -1) * regrets(expert_scores)).sum(-1).mean()
            loss = loss + float(regret_weight) * expected
        return loss

    def choice_probabilities(self, obs: np.ndarray) -> np.ndarray:
        """(n, H + 1) ``softmax`` of the scores, for (n, D) observations (numpy)."""
        with th.no_grad():
            tensor = th.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
            return th.softmax(self.logits(tensor), -1).cpu().numpy()
