"""The one-step greedy planner and the heading policy that DAgger distils it into."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.agents.inference import FastPolicy
from sb3_robosoccer.agents.models import load_model
from sb3_robosoccer.dagger import DAgger, expert_labels
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.planners.greedy import GreedyPolicy, heading_choices
from sb3_robosoccer.planners.mpc import COLLISION_POINTS, TARGET_POINTS, remaining_route
from sb3_robosoccer.policies import HeadingChoicePolicy
from sb3_robosoccer.policies.choice import INFERENCE_ENTITIES, POOLINGS
from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.kernels import ENTITY_OWN, ENTITY_SLOT
from sb3_robosoccer.sim.world import transition
from sb3_robosoccer.training.config import parse_train_config
from sb3_robosoccer.training.run import train

ENTITIES = {"observation": {"mode": "entities"}}


def _inner(env):
    while hasattr(env, "venv"):
        env = env.venv
    return env


def _state(domain="agile", n_envs=4, seed=3, steps=5):
    env = make_vec_env(load_domain(domain).replace(**ENTITIES), n_envs=n_envs, seed=seed, monitor=False)
    env.reset()
    for _ in range(steps):  # off the start, so that some moves collide
        env.step(np.zeros((n_envs, 2)))
    return env, _inner(env).world.state


def _policy(slots=3, headings=8, **kwargs):
    space = spaces.Box(-np.inf, np.inf, (ENTITY_OWN + ENTITY_SLOT * slots,), np.float32)
    th.manual_seed(0)
    return HeadingChoicePolicy(space, spaces.Box(-1, 1, (2,)), lambda _: 1e-3, headings=headings, **kwargs)


def _obs(n, slots, seed=0, filled=None):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, ENTITY_OWN + ENTITY_SLOT * slots)).astype(np.float32)
    mask = obs[:, ENTITY_OWN + ENTITY_SLOT - 1 :: ENTITY_SLOT]
    mask[:] = 1.0 if filled is None else filled
    return obs


# -- the greedy planner -------------------------------------------------------------------
def test_greedy_scores_are_one_hand_stepped_move_of_any_agent():
    domain = load_domain("agile")
    _, state = _state()
    greedy = GreedyPolicy(domain, headings=6)
    scores = greedy.scores(state)
    moves = heading_choices(6)
    B, A = state.agent_radius.shape
    for b in range(B):
        for a in range(A):
            if state.done[b, a]:
                assert np.all(scores[b, a] == -np.inf)
                continue
            for k in range(7):
                joint = baseline_actions(state)
                if k:
                    joint[b, a] = moves[k - 1]
                after, events, _ = transition(domain, state, joint)
                expected = (
                    TARGET_POINTS * events.reached[b, a]
                    - COLLISION_POINTS * events.collided[b, a]
                    - remaining_route(after, np.full(B, a))[b] / state.agent_speed[b, a]
                )
                assert scores[b, a, k] == pytest.approx(expected, abs=1e-9)


def test_greedy_plays_its_best_move_and_only_for_the_given_agents():
    _, state = _state("crowd", steps=8)
    greedy = GreedyPolicy("crowd", headings=16)
    scores = greedy.scores(state)
    actions = greedy(None, state)
    best = scores.argmax(-1)
    headings = np.broadcast_to(heading_choices(16), (*best.shape, 16, 2))
    moves = np.concatenate([baseline_actions(state)[..., None, :], headings], -2)
    chosen = np.take_along_axis(moves, best[..., None, None], -2)[..., 0, :]
    live = ~state.done
    assert np.allclose(actions[live], chosen[live]) and np.all(actions[~live] == 0)
    assert (best[live] > 0).any()  # in a crowd some agent turns off the straight line
    mask = np.zeros_like(live)
    mask[:, 0] = True
    only = GreedyPolicy("crowd")(None, state, mask)
    assert np.array_equal(only[:, 0], actions[:, 0]) and np.all(only[:, 1:] == 0)


def test_greedy_ties_go_to_the_straight_line():
    _, state = _state("simple", steps=0)
    # One heading, +x; an agent with its target straight along +x has two equal moves.
    state.agent_pos[:, 0, 1] = state.current_target_pos[:, 0, 1]  # the same y as its target
    along = (state.current_target_pos[:, 0, 0] > state.agent_pos[:, 0, 0]) & ~state.done[:, 0]
    assert along.any()
    greedy = GreedyPolicy("simple", headings=1)
    scores = greedy.scores(state)
    assert np.all(scores[along, 0, 0] == scores[along, 0, 1])
    assert np.array_equal(greedy(None, state)[along, 0], baseline_actions(state)[along, 0])


@pytest.mark.parametrize(
    ("kwargs", "match"), [({"headings": 0}, "headings"), ({"terminal_weight": -1}, "terminal")]
)
def test_greedy_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GreedyPolicy("simple", **kwargs)


# -- the heading policy ---------------------------------------------------------------------
@pytest.mark.parametrize("pooling", ["max", "sum", "maxsum"])
def test_scores_ignore_the_order_of_the_entities_and_the_padding(pooling):
    policy = _policy(slots=4, pooling=pooling)
    obs = _obs(6, 4, filled=np.array([1, 1, 1, 0], dtype=np.float32))
    slots = obs[:, ENTITY_OWN:].reshape(6, 4, ENTITY_SLOT)
    shuffled = np.concatenate([obs[:, :ENTITY_OWN], slots[:, [2, 0, 1, 3]].reshape(6, -1)], 1)
    padded = obs.copy()
    padded[:, -ENTITY_SLOT:-1] = 99.0  # a masked slot's numbers never count
    fewer = obs[:, : ENTITY_OWN + 3 * ENTITY_SLOT]  # the same entities in 3 slots: any number of slots
    with th.no_grad():
        ref = policy.logits(th.as_tensor(obs))
        for other in (shuffled, padded, fewer):
            assert th.allclose(policy.logits(th.as_tensor(other)), ref, atol=1e-6)
        nothing = _obs(2, 4, filled=0.0)
        own_only = policy.psi(th.as_tensor(nothing[:, :ENTITY_OWN]))
        assert th.allclose(policy.logits(th.as_tensor(nothing)), own_only)


def test_actions_are_moves_and_labels_map_back_to_them():
    policy = _policy(headings=8)
    obs = _obs(50, 3, seed=1)
    tensor = th.as_tensor(obs)
    moves = policy.moves(tensor)
    straight = obs[:, [6, 7]] / np.linalg.norm(obs[:, [6, 7]], axis=1, keepdims=True)
    assert np.allclose(moves[:, 0].numpy(), straight, atol=1e-6)
    assert np.allclose(moves[:, 1:].numpy(), heading_choices(8), atol=1e-6)
    for k in range(9):
        assert th.equal(policy.label_choices(tensor, moves[:, k]), th.full((50,), k))
    actions, _ = policy.predict(obs, deterministic=True)
    best = policy.logits(tensor).argmax(-1)
    assert np.allclose(actions, moves[th.arange(50), best].detach().numpy(), atol=1e-6)
    sampled, _ = policy.predict(obs, deterministic=False)
    distance = np.linalg.norm(moves.detach().numpy() - sampled[:, None], axis=-1).min(1)
    assert np.all(distance < 1e-5)
    probabilities = policy.choice_probabilities(obs)
    assert probabilities.shape == (50, 9) and np.allclose(probabilities.sum(1), 1.0)


@pytest.mark.parametrize("pooling", ["max", "sum", "maxsum"])
def test_inference_in_place_gives_the_scores_of_the_graph(pooling):
    policy = _policy(slots=6, clearance=True, progress=True, pooling=pooling, shield=0.05, shield_penalty=3.0)
    obs = th.as_tensor(_obs(200, 6, seed=4))
    with th.no_grad():
        scored = policy.logits(obs, shielded=True)
    graph = policy.logits(obs, shielded=True)  # with a gradient: nothing in place that it reads
    assert graph.requires_grad and th.equal(scored, graph.detach())
    graph.square().mean().backward()
    assert all(p.grad is not None and th.isfinite(p.grad).all() for p in policy.parameters())


@pytest.mark.parametrize("pooling", ["max", "sum", "maxsum"])
def test_training_runs_phi_on_the_slots_in_view_with_the_scores_and_gradients_of_every_slot(pooling):
    policy = _policy(slots=5, clearance=True, progress=True, pooling=pooling)
    rng = np.random.default_rng(7)
    filled = (rng.random((40, 5)) < 0.5).astype(np.float32)
    filled[0] = 0.0  # no entity in view: psi alone
    obs = th.as_tensor(_obs(40, 5, seed=5, filled=filled))
    with th.no_grad():
        scored = policy.logits(obs)

    def gradients():
        policy.zero_grad()
        logits = policy.logits(obs)
        logits.logsumexp(-1).square().sum().backward()
        return logits.detach(), [p.grad.clone() for p in policy.parameters()]

    packed, packed_grads = gradients()
    policy._per_entity = lambda inputs, own, mask: policy._phi_every_slot(inputs, own)
    every, every_grads = gradients()
    assert th.allclose(packed, scored, atol=1e-5) and th.allclose(every, scored, atol=1e-5)
    assert all(th.allclose(a, b, atol=1e-5) for a, b in zip(packed_grads, every_grads, strict=True))
    assert any(g.abs().sum() > 0 for g in packed_grads)


def test_batched_inference_in_blocks_gives_the_same_scores():
    policy = _policy()
    obs = th.as_tensor(_obs(300, 30, seed=2))  # blocks of 2816 // 30 = 93 rows
    assert len(obs) > INFERENCE_ENTITIES // 30
    with th.no_grad():
        blocked = policy.logits(obs)
    assert th.allclose(blocked, policy._logits(obs), atol=1e-6)


def test_imitation_loss_fits_labels():
    policy = _policy()
    obs = th.as_tensor(_obs(64, 3, seed=3))
    target = th.as_tensor(np.random.default_rng(0).integers(0, 9, 64))
    labels = policy.moves(obs)[th.arange(64), target].detach()
    first = policy.imitation_loss(obs, labels).item()
    for _ in range(150):
        loss = policy.imitation_loss(obs, labels)
        policy.optimizer.zero_grad()
        loss.backward()
        policy.optimizer.step()
    assert loss.item() < 0.5 * first
    assert (policy.logits(obs).argmax(-1) == target).float().mean() > 0.9


@pytest.mark.parametrize(
    ("space", "kwargs", "match"),
    [
        (spaces.Box(-1, 1, (7,)), {}, "entities observation"),
        (None, {"headings": 0}, "headings"),
        (None, {"use_sde": True}, "use_sde"),
        (None, {"target_indices": (6, 40)}, "target_indices"),
        (None, {"pooling": "mean"}, "pooling must be one of max, sum, maxsum"),
        (None, {"lookahead": -1}, "lookahead must be an integer >= 0"),
        (None, {"lookahead": 1.5}, "lookahead must be an integer >= 0"),
        (None, {"lookahead": True}, "lookahead must be an integer >= 0"),
        (None, {"lookahead_hold": -1}, "lookahead_hold must be an integer >= 0"),
    ],
)
def test_policy_bad_arguments(space, kwargs, match):
    space = space or spaces.Box(-np.inf, np.inf, (ENTITY_OWN + ENTITY_SLOT * 2,), np.float32)
    with pytest.raises(ValueError, match=match):
        HeadingChoicePolicy(space, spaces.Box(-1, 1, (2,)), lambda _: 1e-3, **kwargs)


# -- DAgger with the greedy expert --------------------------------------------------------------
def _dagger(env, **kwargs):
    args = dict(n_steps=3, batch_size=16, gradient_steps=5, expert="greedy", seed=0, device="cpu")
    policy_kwargs = {"headings": 8, "net_arch": [16], "own_arch": [8]}
    return DAgger("HeadingChoicePolicy", env, policy_kwargs=policy_kwargs, **(args | kwargs))


def test_greedy_labels_are_the_policys_moves_and_learning_is_reproducible(tmp_path):
    env, _ = _state(n_envs=3)
    model = _dagger(env)
    model.learn(3 * 3 * 2)
    experts = model._experts
    assert experts is not None and experts[0].headings == 8  # the policy's headings
    obs, labels = model.dataset()
    moves = model.policy.moves(th.as_tensor(obs)).numpy()
    assert np.allclose(np.linalg.norm(moves - labels[:, None], axis=-1).min(1), 0.0, atol=1e-6)
    assert np.array_equal(expert_labels(env, experts), experts[0](None, _inner(env).world.state)[:, 0])
    again = _dagger(_state(n_envs=3)[0])
    again.learn(3 * 3 * 2)
    for a, b in zip(model.policy.parameters(), again.policy.parameters(), strict=True):
        assert th.equal(a, b)
    model.save(tmp_path / "m.zip")
    loaded = load_model(tmp_path / "m.zip")
    assert isinstance(loaded, DAgger) and isinstance(loaded.policy, HeadingChoicePolicy)
    x = env.reset()
    assert np.array_equal(model.predict(x, deterministic=True)[0], loaded.predict(x, deterministic=True)[0])
    with pytest.raises(ValueError):
        FastPolicy.from_model(loaded)  # not an MLP: team evaluation uses predict


TINY = {
    "algorithm": "dagger",
    "domain": "agile",
    "domain_overrides": ENTITIES,
    "n_envs": 2,
    "training_steps": 3,
    "seed": 4,
    "policy": "HeadingChoicePolicy",
    "hyperparams": {"n_steps": 2, "batch_size": 8, "gradient_steps": 3, "expert": "greedy"},
    "policy_kwargs": {"headings": 4, "net_arch": [8], "own_arch": [8]},
}


def test_train_config_trains_a_heading_policy_that_evaluates_in_a_team(tmp_path):
    run = train(parse_train_config(TINY, "tiny"), tmp_path / "run")
    policy, domain, _ = make_policy("model", str(run.model_path), "agile")
    assert domain.observation.mode == "entities"
    frame = evaluate(policy, domain, seeds=[0], problems=2)
    assert len(frame) == 2 and np.isfinite(frame.score).all()


def test_new_label_agreement_is_measured_on_the_last_rollout_before_fitting():
    env, _ = _state(n_envs=3)
    model = _dagger(env, gradient_steps=0)  # no fitting: the numbers are the policy's on those labels
    model.learn(3 * 3 * 2)
    obs, labels = model.dataset()
    newest = slice(len(obs) - 9, len(obs))  # the second rollout: 3 steps of 3 worlds, stored last
    actions = model.policy_actions(obs[newest])
    agreement = model.new_label_agreement()
    assert agreement["new_label_error"] == pytest.approx(((actions - labels[newest]) ** 2).sum(-1).mean())
    moves = model.policy.moves(th.as_tensor(obs[newest])).numpy()
    chose = np.linalg.norm(moves - actions[:, None], axis=-1).argmin(1)
    wanted = np.linalg.norm(moves - labels[newest][:, None], axis=-1).argmin(1)
    assert agreement["new_label_accuracy"] == pytest.approx((chose == wanted).mean())
    logged = model.logger.name_to_value["train/new_label_accuracy"]
    assert logged == pytest.approx(agreement["new_label_accuracy"])


def test_the_policy_alone_saves_and_loads(tmp_path):
    policy = _policy(slots=2, headings=5, net_arch=[8, 8], own_arch=[4])
    policy.save(tmp_path / "policy.pt")
    loaded = HeadingChoicePolicy.load(tmp_path / "policy.pt")
    obs = th.as_tensor(_obs(7, 2, seed=4))
    assert loaded.headings == 5 and loaded.net_arch == [8, 8] and loaded.own_arch == [4]
    with th.no_grad():
        assert th.equal(loaded.logits(obs), policy.logits(obs))


def test_sum_pooling_adds_up_every_entity():
    policy = _policy(slots=3, pooling="sum")
    obs = th.as_tensor(_obs(5, 3, seed=5, filled=np.array([1, 1, 0], dtype=np.float32)))
    with th.no_grad():
        own = obs[:, :ENTITY_OWN]
        slots = obs[:, ENTITY_OWN:].reshape(5, 3, ENTITY_SLOT)
        each = [policy.phi(policy.phi_own(own) + policy.phi_slot(slots[:, j])) for j in range(2)]
        assert th.allclose(policy.logits(obs), policy.psi(own) + each[0] + each[1], atol=1e-5)


# -- cost-sensitive imitation: the greedy planner's scores of every move ---------------------------
def test_regrets_are_clipped_losses_against_the_best_move():
    from sb3_robosoccer.policies.choice import REGRET_CLIP, regrets

    scores = th.tensor([[1.0, 0.5, -9.0], [2.0, 2.0, 1.75], [0.0, -np.inf, 1.0]])
    out = regrets(scores)
    assert th.allclose(out[0], th.tensor([0.0, 0.5, REGRET_CLIP]))
    assert th.allclose(out[1], th.tensor([0.0, 0.0, 0.25]))
    assert th.equal(out[2], th.zeros(3))  # an agent the expert did not plan for


def test_imitation_loss_adds_the_expected_regret():
    from sb3_robosoccer.policies.choice import regrets

    policy = _policy()
    obs = th.as_tensor(_obs(32, 3, seed=6))
    rng = np.random.default_rng(1)
    scores = th.as_tensor(rng.normal(size=(32, 9)), dtype=th.float32)
    labels = policy.moves(obs)[th.arange(32), scores.argmax(-1)].detach()
    plain = policy.imitation_loss(obs, labels)
    assert th.equal(policy.imitation_loss(obs, labels, scores, 0.0), plain)
    expected = (th.softmax(policy.logits(obs), -1) * regrets(scores)).sum(-1).mean()
    assert th.allclose(policy.imitation_loss(obs, labels, scores, 2.5), plain + 2.5 * expected)


def test_expert_labels_with_scores_are_the_greedy_choices():
    env, state = _state(n_envs=5)
    greedy = GreedyPolicy("agile", headings=8)
    labels, scores = expert_labels(env, [greedy], with_scores=True)
    assert scores.shape == (5, 9) and np.isfinite(scores).all()
    assert np.array_equal(labels, expert_labels(env, [greedy]))
    agents = np.zeros(state.agent_radius.shape, dtype=bool)
    agents[:, 0] = True
    assert np.array_equal(scores, greedy.scores(state, agents)[:, 0])


def test_dagger_with_regret_weight_keeps_scores_logs_regret_and_resumes():
    env, _ = _state(n_envs=3)
    model = _dagger(env, regret_weight=1.0)
    model.learn(3 * 3 * 2)
    assert model._data_scores is not None and np.isfinite(model._data_scores[: model.dataset_size]).all()
    obs, labels = model.dataset()
    newest = slice(len(obs) - 9, len(obs))
    agreement = model.new_label_agreement()
    chose = model.policy.label_choices(
        th.as_tensor(obs[newest]), th.as_tensor(model.policy_actions(obs[newest]))
    )
    scores = model._data_scores[newest].astype(np.float64)
    picked = scores[np.arange(9), chose.numpy()]
    assert agreement["new_label_regret"] == pytest.approx((scores.max(-1) - picked).mean())
    assert agreement["new_label_regret"] >= 0.0
    assert "train/new_label_regret" in model.logger.name_to_value
    state = model.checkpoint_state()
    other = _dagger(_state(n_envs=3)[0], regret_weight=1.0)
    other.restore_checkpoint_state(state)
    assert np.array_equal(other._data_scores[: other.dataset_size], model._data_scores[: model.dataset_size])
    plain = _dagger(_state(n_envs=3)[0])
    plain.learn(3 * 3 * 2)
    assert plain._data_scores is None and "new_label_regret" not in plain.new_label_agreement()
    differs = any(
        not th.equal(a, b) for a, b in zip(model.policy.parameters(), plain.policy.parameters(), strict=True)
    )
    assert differs  # the regret term changes the fit


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"regret_weight": -1.0}, "regret_weight must be a number >= 0"),
        ({"regret_weight": float("nan")}, "regret_weight must be a number >= 0"),
        ({"regret_weight": 1.0, "expert": "mpc"}, "expert greedy"),
    ],
)
def test_dagger_bad_regret_weight(kwargs, match):
    env, _ = _state(n_envs=2)
    with pytest.raises(ValueError, match=match):
        _dagger(env, **kwargs)


def test_regret_weight_needs_the_heading_policy():
    env, _ = _state(n_envs=2)
    with pytest.raises(ValueError, match="HeadingChoicePolicy"):
        DAgger("MlpPolicy", env, expert="greedy", regret_weight=1.0, device="cpu")


# -- the clearance inputs: every move's one-step gap to every entity -------------------------------
def test_clearance_is_the_true_gap_after_the_move_among_static_obstacles():
    from sb3_robosoccer.sim.observation import observe
    from sb3_robosoccer.sim.world import World

    config = load_domain("simple").replace(**ENTITIES)
    world = World(config)
    world.reset(0, np.arange(6))
    state = world.state
    obs = th.as_tensor(observe(config, state, world.entities())[:, 0])
    slots = (obs.shape[1] - ENTITY_OWN) // ENTITY_SLOT
    policy = _policy(slots=slots, headings=8, clearance=True)
    own = obs[:, :ENTITY_OWN]
    view = obs[:, ENTITY_OWN:].reshape(len(obs), slots, ENTITY_SLOT)
    clear = policy._clearances(obs, own, view).numpy()
    moves = policy.moves(obs).numpy()
    s = 2.0 / config.field.length
    checked = 0
    for k in (0, 2, 5):
        actions = np.zeros(state.agent_pos.shape)
        actions[:, 0] = moves[:, k]
        after = transition(config, state, actions)[0].agent_pos[:, 0]
        for b in range(len(obs)):
            for j in np.nonzero(view[b, :, 7].numpy() > 0.5)[0]:  # opponents
                offset = (state.obstacle_pos[b] - state.agent_pos[b, 0]) * s
                o = np.argmin(np.linalg.norm(offset - view[b, j, :2].numpy(), axis=-1))
                true = np.linalg.norm(state.obstacle_pos[b, o] - after[b]) - state.obstacle_radius[b, o]
                true = (true - state.agent_radius[b, 0]) * s
                assert clear[b, j, k] == pytest.approx(true, abs=1e-5)
                checked += 1
    assert checked > 50


def test_clearance_policy_saves_loads_and_scores_any_number_of_slots(tmp_path):
    policy = _policy(slots=4, headings=6, clearance=True, pooling="maxsum")
    assert policy.phi_slot.in_features == ENTITY_SLOT + 7
    policy.save(tmp_path / "policy.pt")
    loaded = HeadingChoicePolicy.load(tmp_path / "policy.pt")
    assert loaded.clearance
    obs = th.as_tensor(_obs(5, 4, seed=7, filled=np.array([1, 1, 0, 0], dtype=np.float32)))
    with th.no_grad():
        assert th.equal(loaded.logits(obs), policy.logits(obs))
        fewer = obs[:, : ENTITY_OWN + 2 * ENTITY_SLOT]  # the empty slots dropped: the same scores
        assert th.allclose(policy.logits(fewer), policy.logits(obs), atol=1e-6)


@pytest.mark.parametrize("hold", [0, 1, 2])
def test_lookahead_gaps_are_the_true_gaps_of_held_moves_to_chasers_and_static_obstacles(hold):
    """Holding a move for L steps in the world (or ``hold`` steps, then the straight line):
    an opponent chasing the agent (no delay, no noise, no turn limit: dynamic) and a
    static one end as the lookahead predicts."""
    from sb3_robosoccer.sim.baselines import baseline_actions
    from sb3_robosoccer.sim.kernels import MOTION_CHASE, MOTION_STATIC
    from sb3_robosoccer.sim.observation import observe
    from sb3_robosoccer.sim.world import World

    config = load_domain("dynamic").replace(**ENTITIES, obstacle_motion={"chase": 0.5, "static": 0.5})
    world = World(config)
    world.reset(0, np.arange(8))
    for _ in range(3):  # the chasers under way: their observed velocity is their step
        world.step(np.zeros(world.state.agent_pos.shape))
    state = world.state
    obs = th.as_tensor(observe(config, state, world.entities())[:, 0])
    slots = (obs.shape[1] - ENTITY_OWN) // ENTITY_SLOT
    L, headings = 3, 8
    policy = _policy(slots=slots, headings=headings, lookahead=L, lookahead_hold=hold)
    own = obs[:, :ENTITY_OWN]
    view = obs[:, ENTITY_OWN:].reshape(len(obs), slots, ENTITY_SLOT)
    gaps = policy._lookahead_gaps(obs, own, view).numpy()
    assert gaps.shape == (len(obs), slots, 2 * (headings + 1))
    moves = policy.moves(obs).numpy()
    s = 2.0 / config.field.length
    checked = {MOTION_CHASE: 0, MOTION_STATIC: 0}
    for k in (0, 1, 4):
        actions = np.zeros(state.agent_pos.shape)
        actions[:, 0] = moves[:, k]
        rolled, least = state, np.full(state.obstacle_pos.shape[:2], np.inf)
        for t in range(L):
            if hold and t >= hold:  # then straight at the target, as the branches continue
                actions[:, 0] = baseline_actions(rolled)[:, 0]
            rolled = transition(config, rolled, actions)[0]
            centres = np.linalg.norm(rolled.obstacle_pos - rolled.agent_pos[:, :1], axis=-1)
            gap = centres - rolled.obstacle_radius - rolled.agent_radius[:, :1]
            least = np.minimum(least, gap * s)
        for b in np.nonzero(rolled.agent_progress[:, 0] == state.agent_progress[:, 0])[0]:
            for j in np.nonzero(view[b, :, 7].numpy() > 0.5)[0]:  # opponents
                offset = (state.obstacle_pos[b] - state.agent_pos[b, 0]) * s
                o = np.argmin(np.linalg.norm(offset - view[b, j, :2].numpy(), axis=-1))
                kind = state.obstacle_kind[b, o]
                if kind == MOTION_CHASE and state.obstacle_chases[b, o] == 0:
                    assert gaps[b, j, headings + 1 + k] == pytest.approx(least[b, o], abs=1e-5)
                elif kind == MOTION_STATIC:
                    assert gaps[b, j, k] == pytest.approx(least[b, o], abs=1e-5)
                    assert gaps[b, j, headings + 1 + k] == pytest.approx(least[b, o], abs=1e-5)
                else:
                    continue
                checked[kind] += 1
    assert min(checked.values()) > 10


def test_lookahead_policy_saves_loads_and_scores_any_number_of_slots(tmp_path):
    policy = _policy(slots=4, headings=6, clearance=True, lookahead=4, pooling="maxsum")
    assert policy.phi_slot.in_features == ENTITY_SLOT + 7 + 14
    policy.save(tmp_path / "policy.pt")
    loaded = HeadingChoicePolicy.load(tmp_path / "policy.pt")
    assert loaded.lookahead == 4 and loaded.lookahead_hold == 0
    obs = th.as_tensor(_obs(5, 4, seed=7, filled=np.array([1, 1, 0, 0], dtype=np.float32)))
    with th.no_grad():
        assert th.equal(loaded.logits(obs), policy.logits(obs))
        fewer = obs[:, : ENTITY_OWN + 2 * ENTITY_SLOT]
        assert th.allclose(policy.logits(fewer), policy.logits(obs), atol=1e-6)
    obs.requires_grad_(False)
    loss = policy.logits(obs).logsumexp(-1).sum()  # trains through phi: the inputs need no gradient
    loss.backward()
    assert policy.phi_slot.weight.grad is not None


@pytest.mark.parametrize("pooling", POOLINGS)
def test_context_lets_each_entitys_scores_see_the_others_in_view(tmp_path, pooling):
    """With ``context`` an entity's per-entity scores change when another entity in view
    moves (without it they do not), padding never counts, the packed training path gives
    the inference path's scores and gradients, and the model saves and loads."""
    plain, policy = _policy(slots=4, pooling=pooling), _policy(slots=4, pooling=pooling, context=True)
    assert not hasattr(plain, "phi_context") and policy.phi_context.weight.shape == (64, 64)
    filled = np.array([[1, 1, 1, 0]] * 6 + [[0, 0, 0, 0]], dtype=np.float32)
    obs = th.as_tensor(_obs(7, 4, seed=3, filled=filled))
    moved = obs.clone()
    moved[:, ENTITY_OWN + ENTITY_SLOT : ENTITY_OWN + ENTITY_SLOT + 2] += 0.5  # slot 1's position
    padding = obs.clone()
    padding[:, ENTITY_OWN + 3 * ENTITY_SLOT : -1] += 5.0  # slot 3 is not in view
    with th.no_grad():
        for p in (plain, policy):
            own = obs[:, :ENTITY_OWN]
            first = p._phi_every_slot(obs[:, ENTITY_OWN:].reshape(7, 4, ENTITY_SLOT), own)[:6, 0]
            again = p._phi_every_slot(moved[:, ENTITY_OWN:].reshape(7, 4, ENTITY_SLOT), own)[:6, 0]
            assert th.equal(first, again) == (p is plain)  # slot 0's scores, slot 1 moved
            assert th.equal(p.logits(padding), p.logits(obs))
        scored = policy.logits(obs)
    policy.zero_grad()
    packed = policy.logits(obs)
    packed.logsumexp(-1).square().sum().backward()
    packed_grads = [p.grad.clone() for p in policy.parameters()]
    policy.zero_grad()
    policy._per_entity = lambda inputs, own, mask: policy._phi_every_slot(inputs, own)
    every = policy.logits(obs)
    every.logsumexp(-1).square().sum().backward()
    del policy._per_entity
    assert th.allclose(packed.detach(), scored, atol=1e-5) and th.allclose(every.detach(), scored, atol=1e-5)
    for a, b in zip(packed_grads, [p.grad for p in policy.parameters()], strict=True):
        assert th.allclose(a, b, rtol=1e-4, atol=1e-4)
    assert policy.phi_context.weight.grad.abs().sum() > 0
    policy.save(tmp_path / "policy.pt")
    loaded = HeadingChoicePolicy.load(tmp_path / "policy.pt")
    assert loaded.context
    with th.no_grad():
        assert th.equal(loaded.logits(obs), scored)


def test_progress_inputs_are_each_moves_change_of_the_distance_to_the_target():
    policy = _policy(slots=2, headings=4, progress=True)
    assert policy.psi[0].in_features == ENTITY_OWN + 5
    obs = th.as_tensor(_obs(3, 2, seed=8))
    obs[:, 2] = 0.1  # step length
    obs[:, 6:8] = th.tensor([[1.0, 0.0], [0.0, -0.05], [-0.3, 0.4]])  # target offsets
    got = policy._progress(obs, obs[:, :ENTITY_OWN])
    # straight: a full step closer, or past a target nearer than a step
    assert th.allclose(got[:, 0], th.tensor([-1.0, 0.0, -1.0]), atol=1e-5)
    # heading 0 (+x) toward the first target, heading 2 (-x) away from it
    assert got[0, 1].item() == pytest.approx(-1.0, abs=1e-5) and got[0, 3].item() == pytest.approx(
        1.0, abs=1e-5
    )
    d = np.hypot(-0.3, 0.4)
    assert got[2, 2].item() == pytest.approx((np.hypot(-0.3, 0.3) - d) / 0.1, abs=1e-4)  # heading 1: +y
    policy_kwargs = policy._get_constructor_parameters()
    assert policy_kwargs["progress"] is True


# -- every entity at evaluation ------------------------------------------------------------
def test_predict_takes_any_number_of_slots_and_rejects_other_widths():
    policy = _policy(slots=4, pooling="maxsum", clearance=True)
    assert policy.any_entity_slots
    obs = _obs(5, 4, seed=2, filled=np.array([1, 1, 1, 0], dtype=np.float32))
    actions, _ = policy.predict(obs, deterministic=True)
    fewer, _ = policy.predict(obs[:, : ENTITY_OWN + 3 * ENTITY_SLOT], deterministic=True)
    more = np.concatenate([obs, _obs(5, 3, seed=4, filled=0.0)[:, ENTITY_OWN:]], 1)  # 7 slots, 3 empty
    assert more.shape[1] == ENTITY_OWN + 7 * ENTITY_SLOT
    padded, _ = policy.predict(more, deterministic=True)
    np.testing.assert_allclose(fewer, actions, atol=1e-6)
    np.testing.assert_allclose(padded, actions, atol=1e-6)
    with pytest.raises(ValueError):
        policy.predict(obs[:, :-1])  # not 13 own numbers and whole slots


def _mlp_model():
    return load_model("tests/data/mlp_relative_simple.zip")


def test_domain_for_model_shows_an_any_slot_model_every_entity():
    from sb3_robosoccer.agents.adapters import any_entity_slots, domain_for_model
    from sb3_robosoccer.agents.models import load_default_model

    model = load_default_model()
    if not any_entity_slots(model):
        pytest.skip("the embedded model has a fixed observation size")
    trained = model.robosoccer_observation["max_entities"]
    crowd = load_domain("crowd")
    big = crowd.replace(n_obstacles=trained)  # more entities than the model trained with
    assert domain_for_model(big, model).entity_slots == big.n_entities > trained
    assert domain_for_model(big, model, "all").entity_slots == big.n_entities
    assert domain_for_model(big, model, "model").entity_slots == trained
    asked = big.replace(observation={"mode": "entities", "max_entities": trained - 1})
    assert domain_for_model(asked, model).entity_slots == trained - 1  # the domain's own request
    with pytest.raises(ValueError, match="trained with"):
        domain_for_model(asked, model, "model")
    with pytest.raises(ValueError, match="entity_slots must be one of"):
        domain_for_model("crowd", model, "every")
    # the same scores as the model's own slots where the domain has fewer entities
    simple_all = make_policy("model", None, "simple")
    simple_model = make_policy("model", None, "simple", entity_slots="model")
    assert simple_all[1].entity_slots == load_domain("simple").n_entities < trained
    a = evaluate(simple_all[0], simple_all[1], seeds=[0], problems=3)
    b = evaluate(simple_model[0], simple_model[1], seeds=[0], problems=3)
    assert a.score.tolist() == b.score.tolist()


def test_every_entity_needs_a_policy_that_takes_any_number_of_slots():
    from sb3_robosoccer.agents.adapters import any_entity_slots, domain_for_model

    model = _mlp_model()
    assert not any_entity_slots(model)
    assert domain_for_model("crowd", model).observation.n_closest == 10  # auto: its own N closest
    with pytest.raises(ValueError, match="fixed size"):
        domain_for_model("crowd", model, "all")


def test_cli_entity_slots_flag(tmp_path):
    from typer.testing import CliRunner

    from sb3_robosoccer.cli.app import app

    runner = CliRunner()
    common = ["--domain", "crowd", "--seeds", "0", "--problems", "1", "--no-progress", "--out", str(tmp_path)]
    bad = runner.invoke(
        app, ["eval", *common, "--model", "tests/data/mlp_relative_simple.zip", "--entity-slots", "all"]
    )
    assert bad.exit_code != 0 and "fixed size" in bad.output and "Traceback" not in bad.output
    wrong = runner.invoke(app, ["eval", *common, "--policy", "baseline", "--entity-slots", "model"])
    assert wrong.exit_code != 0 and "--entity-slots goes with --policy model" in wrong.output
    typo = runner.invoke(app, ["compare-baseline", *common, "--entity-slots", "every"])
    assert typo.exit_code == 2


# -- the one-step shield --------------------------------------------------------------------
def _kinds_obs(n, slots, kind, seed=5):
    obs = _obs(n, slots, seed=seed)
    view = obs[:, ENTITY_OWN:].reshape(n, slots, ENTITY_SLOT)
    view[..., 7:12] = 0.0
    view[..., 7 + kind] = 1.0  # 0 opponent, 1 teammate, 2 current, 3 next, 4 other target
    view[..., 5:7] *= 0.1
    return obs


def test_shield_skips_moves_that_end_near_an_opponent_unless_all_do():
    policy = _policy(slots=3, headings=8, clearance=True, pooling="maxsum", shield=0.05)
    obs = th.as_tensor(_kinds_obs(200, 3, kind=0))
    with th.no_grad():
        logits = policy.logits(obs)
        own = obs[:, :ENTITY_OWN]
        slots = obs[:, ENTITY_OWN:].reshape(200, 3, ENTITY_SLOT)
        gap = policy._clearances(obs, own, slots).amin(1)
        shielded = policy.shielded(obs, logits)
    unsafe = gap < 0.05
    some_safe = ~unsafe.all(-1)
    assert some_safe.any() and (~some_safe).any()  # both cases occur
    assert th.isneginf(shielded[unsafe & some_safe[:, None]]).all()
    assert th.equal(shielded[~unsafe], logits[~unsafe])
    assert th.equal(shielded[~some_safe], logits[~some_safe])  # every move unsafe: left alone
    actions, _ = policy.predict(obs.numpy(), deterministic=True)
    choice = policy.label_choices(obs, th.as_tensor(actions))
    picked_unsafe = unsafe[th.arange(200), choice]
    assert not picked_unsafe[some_safe].any()


def test_shield_ignores_targets_and_is_saved(tmp_path):
    policy = _policy(slots=3, headings=8, clearance=True, shield=10.0)  # every move "unsafe"
    targets = th.as_tensor(_kinds_obs(50, 3, kind=4))  # only other targets: nothing to avoid
    with th.no_grad():
        logits = policy.logits(targets)
        assert th.equal(policy.shielded(targets, logits), logits)
    policy.save(tmp_path / "policy.pt")
    assert HeadingChoicePolicy.load(tmp_path / "policy.pt").shield == 10.0
    assert _policy(slots=3).shield is None


def test_a_shield_penalty_lowers_unsafe_scores_instead_of_forbidding_them(tmp_path):
    hard = _policy(slots=3, headings=8, clearance=True, shield=0.05)
    soft = _policy(slots=3, headings=8, clearance=True, shield=0.05, shield_penalty=2.5)
    obs = th.as_tensor(_kinds_obs(200, 3, kind=1))  # teammates count as obstacles too
    with th.no_grad():
        logits = soft.logits(obs)
        forbidden = th.isneginf(hard.shielded(obs, logits))
        lowered = soft.shielded(obs, logits)
    assert forbidden.any()
    assert th.allclose(lowered[forbidden], logits[forbidden] - 2.5)
    assert th.equal(lowered[~forbidden], logits[~forbidden])
    soft.save(tmp_path / "policy.pt")
    assert HeadingChoicePolicy.load(tmp_path / "policy.pt").shield_penalty == 2.5
