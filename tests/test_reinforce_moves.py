"""BatchMeanREINFORCE on a policy of finite moves (HeadingChoicePolicy): every move, or K
drawn ones, scored from the same state; the paper's batch-mean advantage over them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th
import yaml
from stable_baselines3.common.utils import obs_as_tensor

from sb3_robosoccer.envs.vec_env import make_vec_env
from sb3_robosoccer.policies import HeadingChoicePolicy
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.reinforce.buffers import BatchMeanSamples, batch_mean_advantages
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.training.config import parse_train_config
from sb3_robosoccer.training.run import train

SMALL = {"headings": 4, "net_arch": [16], "own_arch": [8]}


def _env(n_envs=4, domain="agile", seed=0):
    config = load_domain(domain).replace(observation={"mode": "entities"}, reward={"mode": "score"})
    return make_vec_env(config, n_envs=n_envs, seed=seed, monitor=False)


def _model(env=None, **kwargs):
    args = dict(n_steps=2, seed=0, device="cpu", learning_rate=1e-3, policy_kwargs=SMALL)
    return BatchMeanREINFORCE("HeadingChoicePolicy", env or _env(), **(args | kwargs))


def test_every_move_is_a_candidate_by_default_and_k_is_their_count():
    model = _model()
    assert isinstance(model.policy, HeadingChoicePolicy) and model.finite_moves
    assert model.move_candidates == "all" and model.n_action_samples == model.policy.n_moves == 5
    obs = obs_as_tensor(model.env.reset(), "cpu")
    with th.no_grad():
        actions, choices, probabilities = model.sample_moves(obs)
        moves = model.policy.moves(obs).numpy()
    assert np.array_equal(choices, np.tile(np.arange(5), (4, 1)))
    assert np.array_equal(actions, moves)  # the policy's own moves, in order
    np.testing.assert_allclose(probabilities.sum(-1), 1.0)


def test_drawn_moves_come_from_the_policy_and_their_log_prob_is_its_softmax():
    model = _model(move_candidates="sample", n_action_samples=3)
    assert model.n_action_samples == 3
    obs = obs_as_tensor(model.env.reset(), "cpu")
    with th.no_grad():
        actions, choices, _ = model.sample_moves(obs)
        moves = model.policy.moves(obs).numpy()
        log_pi = th.log_softmax(model.policy.logits(obs), -1)
    assert choices.shape == (4, 3) and choices.min() >= 0 and choices.max() < 5
    assert np.array_equal(actions, moves[np.arange(4)[:, None], choices])
    advantages = th.as_tensor(np.random.default_rng(0).normal(size=(4, 3)), dtype=th.float32)
    samples = BatchMeanSamples(obs, th.as_tensor(actions), advantages, th.as_tensor(choices))
    loss, log_prob, _ = model.compute_loss(samples)
    expected = log_pi.gather(1, th.as_tensor(choices))
    th.testing.assert_close(log_prob, expected)
    th.testing.assert_close(loss, -(advantages * expected).mean())


def test_the_all_moves_loss_is_the_exact_gradient_of_the_expected_advantage():
    model = _model()
    obs = obs_as_tensor(model.env.reset(), "cpu")
    advantages = th.as_tensor(np.random.default_rng(1).normal(size=(4, 5)), dtype=th.float32)
    choices = th.arange(5).expand(4, 5)
    samples = BatchMeanSamples(obs, th.zeros(4, 5, 2), advantages, choices)
    model.policy.zero_grad()
    model.compute_loss(samples)[0].backward()
    ours = [p.grad.clone() for p in model.policy.parameters() if p.grad is not None]
    # d/dtheta of -(1/S) sum_s sum_k pi(k | s) A_sk: the expectation of the paper's
    # estimator over the policy's own draw of a move
    model.policy.zero_grad()
    pi = th.softmax(model.policy.logits(obs), -1)
    (-(pi * advantages).sum(-1).mean()).backward()
    exact = [p.grad.clone() for p in model.policy.parameters() if p.grad is not None]
    assert len(ours) == len(exact) > 0
    for a, b in zip(ours, exact, strict=True):
        th.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)


def test_uniform_move_weights_give_every_logit_its_moves_advantage():
    """move_weights="uniform": the paper's -mean(A log pi) over the moves themselves; the
    gradient on logit k of state s is -A_sk / (S K) however sharp the policy is."""
    model = _model(move_weights="uniform")
    obs = obs_as_tensor(model.env.reset(), "cpu")
    advantages = th.as_tensor(batch_mean_advantages(np.random.default_rng(2).normal(size=(4, 5))))
    advantages = advantages.float()
    samples = BatchMeanSamples(obs, th.zeros(4, 5, 2), advantages, th.arange(5).expand(4, 5))
    logits = model.policy.logits(obs).detach().requires_grad_(True)
    model.policy.logits = lambda _obs: logits * 1e3  # a policy sharpened to one move per state
    loss, _, _ = model.compute_loss(samples)
    loss.backward()
    th.testing.assert_close(logits.grad, -1e3 * advantages / 20, rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="move_weights must be one of"):
        _model(move_weights="even")
    with pytest.raises(ValueError, match="move_weights goes with move_candidates='all'"):
        _model(move_weights="uniform", move_candidates="sample", n_action_samples=3)


def _every_move_scored(model):
    """The 4 envs' first observations, batch-mean advantages of their 5 moves, and the
    samples of an update holding them."""
    obs = obs_as_tensor(model.env.reset(), "cpu")
    advantages = th.as_tensor(batch_mean_advantages(np.random.default_rng(3).normal(size=(4, 5)))).float()
    return obs, advantages, BatchMeanSamples(obs, th.zeros(4, 5, 2), advantages, th.arange(5).expand(4, 5))


def test_softmax_move_weights_are_the_cross_entropy_to_the_tempered_advantages():
    model = _model(move_weights="softmax", move_temperature=0.5)
    obs, advantages, samples = _every_move_scored(model)
    loss, _, _ = model.compute_loss(samples)
    with th.no_grad():
        log_pi = th.log_softmax(model.policy.logits(obs), -1)
    target = th.softmax(advantages / 0.5, 1)
    th.testing.assert_close(loss, -(target * log_pi).sum(1).mean())
    # a policy sharpened onto the worst move still gets the full pull toward the target
    logits = model.policy.logits(obs).detach()
    worst = advantages.argmin(1)
    sharp = th.full_like(logits, -30.0).scatter(1, worst[:, None], 30.0).requires_grad_(True)
    model.policy.logits = lambda _obs: sharp
    model.compute_loss(samples)[0].backward()
    th.testing.assert_close(sharp.grad, (th.softmax(sharp, 1) - target).detach() / 4, rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="move_temperature must be positive"):
        _model(move_weights="softmax", move_temperature=0.0)


def test_regression_move_weights_fit_the_centred_logits_to_the_tempered_advantages():
    """move_weights="regression": the squared error of the logits, centred per state, to
    A / T; the gradient on every logit is its residual (the advantages of a state sum to
    0, so the centring takes nothing off), and logits that already are A / T plus a
    constant per state have no loss."""
    model = _model(move_weights="regression", move_temperature=0.5)
    obs, advantages, samples = _every_move_scored(model)
    loss, _, _ = model.compute_loss(samples)
    with th.no_grad():
        logits = model.policy.logits(obs)
    residual = logits - logits.mean(1, keepdim=True) - advantages / 0.5
    th.testing.assert_close(loss, (residual**2).mean())
    free = (logits + 7.0).requires_grad_(True)
    model.policy.logits = lambda _obs: free
    model.compute_loss(samples)[0].backward()
    th.testing.assert_close(free.grad, 2 * residual / residual.numel(), rtol=1e-4, atol=1e-6)
    fitted = (advantages / 0.5 + th.arange(4.0)[:, None]).requires_grad_(True)
    model.policy.logits = lambda _obs: fitted
    assert model.compute_loss(samples)[0].item() < 1e-10
    with pytest.raises(ValueError, match="move_weights goes with move_candidates='all'"):
        _model(move_weights="regression", move_candidates="sample", n_action_samples=3)


def test_epochs_and_minibatches_take_one_step_per_batch_of_each_pass(monkeypatch):
    model = _model(n_epochs=3, batch_size=3)  # 4 envs x 2 steps = 8 states: batches of 3, 3, 2
    sizes = []
    compute = model.compute_loss
    monkeypatch.setattr(model, "compute_loss", lambda b: sizes.append(len(b.observations)) or compute(b))
    steps = []
    step = model.policy.optimizer.step
    monkeypatch.setattr(model.policy.optimizer, "step", lambda *a, **k: steps.append(1) or step(*a, **k))
    model.learn(8)
    assert sizes == [3, 3, 2] * 3 and len(steps) == 9 and model._n_updates == 1
    with pytest.raises(ValueError, match="n_epochs must be at least 1"):
        _model(n_epochs=0)
    with pytest.raises(ValueError, match="batch_size must be at least 1"):
        _model(batch_size=0)


def test_a_gradient_step_raises_the_expected_advantage_of_its_batch():
    model = _model(learning_rate=1e-2)
    obs = obs_as_tensor(model.env.reset(), "cpu")
    with th.no_grad():
        actions, choices, _ = model.sample_moves(obs)
    rewards = model.score_candidates(model.env, actions)
    advantages = th.as_tensor(batch_mean_advantages(rewards, normalize=True), dtype=th.float32)
    assert rewards.std(-1).max() > 0  # the moves do score differently in these states
    samples = BatchMeanSamples(obs, th.as_tensor(actions), advantages, th.as_tensor(choices))

    def expected() -> float:
        with th.no_grad():
            return float((th.softmax(model.policy.logits(obs), -1) * advantages).sum(-1).mean())

    before = expected()
    loss = model.compute_loss(samples)[0]
    model.policy.optimizer.zero_grad()
    loss.backward()
    model.policy.optimizer.step()
    assert expected() > before


def test_the_env_continues_with_a_move_drawn_by_the_policys_probabilities():
    model = _model()
    probabilities = np.tile([0.7, 0.0, 0.2, 0.1, 0.0], (20000, 1))
    chosen = model._choose_continuing(probabilities, 20000)
    frequency = np.bincount(chosen, minlength=5) / 20000
    np.testing.assert_allclose(frequency, probabilities[0], atol=0.015)
    assert frequency[1] == frequency[4] == 0.0


def test_the_rollout_temperature_sharpens_the_draw_and_at_zero_plays_the_deterministic_move():
    model = _model(rollout_temperature=0.5)
    probabilities = np.tile([0.6, 0.0, 0.3, 0.1, 0.0], (20000, 1))
    frequency = np.bincount(model._choose_continuing(probabilities, 20000), minlength=5) / 20000
    sharpened = probabilities[0] ** 2 / (probabilities[0] ** 2).sum()  # p^(1/T), renormalised
    np.testing.assert_allclose(frequency, sharpened, atol=0.015)
    # At 0 the env plays predict(deterministic=True)'s move in every state of the rollout.
    greedy = _model(rollout_temperature=0.0, branch_horizon=2, branch_continuation="baseline")
    step, played = greedy.env.step, []

    def record(actions):
        deterministic = greedy.predict(greedy._last_obs, deterministic=True)[0]
        played.append(np.array_equal(np.asarray(actions, dtype=np.float32), deterministic))
        return step(actions)

    greedy.env.step = record
    greedy.learn(4 * 2 * 2)
    assert played == [True] * 4


def test_training_is_reproducible_and_saves_loads_and_predicts(tmp_path):
    model = _model(branch_horizon=3, branch_continuation="baseline", normalize_advantage=True)
    model.learn(4 * 2 * 3)
    again = _model(branch_horizon=3, branch_continuation="baseline", normalize_advantage=True)
    again.learn(4 * 2 * 3)
    for a, b in zip(model.policy.parameters(), again.policy.parameters(), strict=True):
        assert th.equal(a, b)
    fresh = _model()
    pairs = zip(model.policy.parameters(), fresh.policy.parameters(), strict=True)
    assert any(not th.equal(a, b) for a, b in pairs)
    model.save(tmp_path / "m.zip")
    loaded = BatchMeanREINFORCE.load(tmp_path / "m.zip", device="cpu")
    assert isinstance(loaded.policy, HeadingChoicePolicy)
    assert (loaded.move_candidates, loaded.n_action_samples, loaded.branch_horizon) == ("all", 5, 3)
    obs = model.env.reset()
    ours, theirs = model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    assert np.array_equal(ours, theirs)


@pytest.mark.parametrize(
    "extra",
    [{}, {"move_weights": "softmax", "move_temperature": 0.2, "n_epochs": 2, "batch_size": 2}],
    ids=["paper", "softmax-minibatches"],
)
def test_a_train_config_trains_it_and_resumes_bit_exactly(tmp_path, extra):
    config = {
        "algorithm": "batch_mean_reinforce",
        "domain": "agile",
        "domain_overrides": {"observation": {"mode": "entities"}, "reward": {"mode": "score"}},
        "n_envs": 3,
        "training_steps": 4,
        "checkpoint_every": 2,
        "seed": 5,
        "torch_threads": 1,
        "policy": "HeadingChoicePolicy",
        "hyperparams": {"n_steps": 2, "branch_horizon": 2, "learning_rate": 1e-3} | extra,
        "policy_kwargs": SMALL,
    }
    full = train(parse_train_config(config, "moves"), tmp_path / "full")
    assert full.training_steps == 4
    part = tmp_path / "part"
    train(parse_train_config(config, "moves"), part)
    for p in [part / "model.zip", *part.glob("checkpoints/step_000004*")]:
        p.unlink()
    train(None, part, resume=True)
    a = BatchMeanREINFORCE.load(tmp_path / "full" / "model.zip", device="cpu")
    b = BatchMeanREINFORCE.load(part / "model.zip", device="cpu")
    for x, y in zip(a.policy.parameters(), b.policy.parameters(), strict=True):
        assert th.equal(x, y)


def test_the_shipped_config_is_valid():
    path = Path(__file__).parents[1] / "configs" / "train" / "heading_reinforce.yaml"
    config = parse_train_config(yaml.safe_load(path.read_text()), "heading_reinforce")
    assert config.policy == "HeadingChoicePolicy" and config.hyperparams["move_candidates"] == "all"


@pytest.mark.parametrize(
    "kwargs, policy, match",
    [
        ({"move_candidates": "sample"}, "MlpPolicy", "move_candidates goes with a policy"),
        ({"n_action_samples": 3}, "HeadingChoicePolicy", "leave n_action_samples unset"),
        ({"move_candidates": "every"}, "HeadingChoicePolicy", "move_candidates must be one of"),
        ({"advantage": "episode"}, "HeadingChoicePolicy", "branch mode"),
        ({"rollout_temperature": -1}, "HeadingChoicePolicy", "rollout_temperature must be >= 0"),
        ({"rollout_temperature": 0}, "MlpPolicy", "rollout_temperature goes with a policy"),
        (
            {"rollout_temperature": 0, "move_candidates": "sample"},
            "HeadingChoicePolicy",
            "goes with move_candidates='all'",
        ),
    ],
)
def test_bad_arguments_are_one_clear_error(kwargs, policy, match):
    env = _env() if policy != "MlpPolicy" else make_vec_env("simple", n_envs=2, seed=0, monitor=False)
    policy_kwargs = SMALL if policy == "HeadingChoicePolicy" else None
    with pytest.raises(ValueError, match=match):
        BatchMeanREINFORCE(policy, env, device="cpu", policy_kwargs=policy_kwargs, **kwargs)


def test_a_policy_continuation_scores_the_return_under_the_policys_own_play():
    """h steps of branch copies continued by a policy: the candidate, then the policy's
    actions on the copies' observations; equal to stepping a copy of the world by hand."""
    from sb3_robosoccer.envs.core import observe_controlled, score_controlled, step_controlled
    from sb3_robosoccer.sim.world import World

    env = _env(n_envs=3)
    env.reset()
    world = env.world
    actions = np.random.default_rng(0).uniform(-1, 1, (3, 2, 2))

    def turn(obs):  # a deterministic policy of the observation: the target's direction, rotated
        return (
            np.stack([-obs[:, 1], obs[:, 0]], -1) / np.maximum(1e-9, np.hypot(obs[:, 0], obs[:, 1]))[:, None]
        )

    scores = score_controlled(world, actions, horizon=3, gamma=0.9, continuation=turn)
    for k in range(2):
        copy = World(world.config)
        copy.set_state(world.get_state())
        total, live, discount = np.zeros(3), np.ones(3, dtype=bool), 1.0
        for i in range(3):
            act = actions[:, k] if i == 0 else turn(observe_controlled(copy))
            events, terminated, truncated = step_controlled(copy, act)
            total += np.where(live, discount * events.reward[:, 0], 0.0)
            live &= ~(terminated | truncated)
            discount *= 0.9
        np.testing.assert_allclose(scores[:, k], total)


def test_branch_continuation_policy_trains():
    model = _model(branch_horizon=3, branch_continuation="policy")
    before = [p.clone() for p in model.policy.parameters()]
    model.learn(4 * 2 * 2)
    assert any(not th.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=True))


def test_a_shielded_policy_is_trained_as_it_acts_through_its_shield():
    model = _model(move_weights="softmax", policy_kwargs=SMALL | {"shield": 0.1, "shield_penalty": 3.0})
    obs = obs_as_tensor(model.env.reset(), "cpu")
    with th.no_grad():
        plain, shielded = model.policy.logits(obs), model.policy.logits(obs, shielded=True)
        _, _, probabilities = model.sample_moves(obs)
    assert not th.equal(plain, shielded)  # a move of the first state is unsafe at margin 0.1
    np.testing.assert_allclose(probabilities, th.softmax(shielded.double(), -1).numpy())
    advantages = th.as_tensor(batch_mean_advantages(np.random.default_rng(4).normal(size=(4, 5)))).float()
    samples = BatchMeanSamples(obs, th.zeros(4, 5, 2), advantages, th.arange(5).expand(4, 5))
    loss, _, _ = model.compute_loss(samples)
    target = th.softmax(advantages / model.move_temperature, 1)
    th.testing.assert_close(loss, -(target * th.log_softmax(shielded, -1)).sum(1).mean())
    with pytest.raises(ValueError, match="give the shield a shield_penalty"):
        _model(policy_kwargs=SMALL | {"shield": 0.5})


def test_a_model_acting_with_a_hard_shield_loads_and_acts_but_does_not_train(tmp_path):
    from sb3_robosoccer.agents.acting import act_with
    from sb3_robosoccer.agents.models import load_model

    model = _model()
    act_with(model, shield=0.5, shield_penalty=None).save(tmp_path / "hard.zip")  # robosoccer model act
    loaded = load_model(tmp_path / "hard.zip")
    assert loaded.policy.shield == 0.5 and loaded.policy.shield_penalty is None
    actions, _ = loaded.predict(model.env.reset(), deterministic=True)
    assert np.isfinite(actions).all()
    loaded.set_env(model.env)
    with pytest.raises(ValueError, match="give the shield a shield_penalty"):
        loaded.learn(4)
