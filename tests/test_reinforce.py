"""BatchMeanREINFORCE: sampling, advantages, the loss, the env's continuation, SB3 citizenship."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecEnvWrapper

from sb3_robosoccer import RoboSoccerEnv
from sb3_robosoccer.reinforce import (
    BatchMeanPolicy,
    BatchMeanREINFORCE,
    MlpPolicy,
    batch_mean_advantages,
    batch_mean_loss,
    episode_advantages,
    radial_clip,
)
from sb3_robosoccer.reinforce.buffers import BatchMeanSamples, BranchRolloutBuffer, EpisodeRolloutBuffer
from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.domains import load_domain

#: The simple domain with a short horizon, so that episodes end within tiny trainings.
SHORT = load_domain("simple").replace(horizon=20)


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    # Tiny tensors: torch's intra-op threads cost far more than they save on a small CPU.
    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)


def make_env(n_envs: int = 2, seed: int = 0, domain=SHORT):
    return make_vec_env(RoboSoccerEnv, n_envs=n_envs, seed=seed, env_kwargs=dict(domain=domain))


def make_model(env=None, **kwargs) -> BatchMeanREINFORCE:
    kwargs.setdefault("seed", 0)
    return BatchMeanREINFORCE("MlpPolicy", env if env is not None else make_env(), device="cpu", **kwargs)


def params(model: BatchMeanREINFORCE) -> dict[str, th.Tensor]:
    return {k: v.detach().clone() for k, v in model.policy.state_dict().items()}


class Recorder(BaseCallback):
    """Keeps the envs' states at every rollout start and the locals of every step."""

    def __init__(self) -> None:
        super().__init__()
        self.start_states: list = []
        self.episode_starts: list = []
        self.steps: list[dict] = []

    def _on_rollout_start(self) -> None:
        self.start_states.append(self.training_env.env_method("get_state"))

    def _on_step(self) -> bool:
        keep = ("samples", "candidates", "rewards", "chosen", "actions", "new_obs", "dones")
        self.steps.append({k: np.copy(self.locals[k]) for k in keep if k in self.locals})
        if "start_states" in self.locals:  # episode mode: the saved start of the K rollouts
            self.episode_starts.append(self.locals["start_states"])
        return True


# -- construction -------------------------------------------------------------------------
def test_defaults_are_the_papers():
    model = make_model()
    assert (model.n_action_samples, model.gamma, model.n_steps) == (8, 0.99, 1)
    assert (model.advantage, model.action_clipping) == ("branch", "component")
    assert model.normalize_advantage is False
    assert model.policy_aliases["MlpPolicy"] is MlpPolicy is BatchMeanPolicy
    optimizer = model.policy.optimizer
    assert isinstance(optimizer, th.optim.Adam)
    assert optimizer.param_groups[0]["lr"] == pytest.approx(8e-3)
    assert optimizer.param_groups[0]["weight_decay"] == pytest.approx(1e-4)
    assert model.policy.net_arch == dict(pi=[64, 64], vf=[])
    assert isinstance(model.policy.activation_fn(), th.nn.Tanh)
    np.testing.assert_allclose(model.policy.log_std.detach().numpy(), 0.0)
    # the unused value head is still there and PPO's forward still runs
    actions, values, log_prob = model.policy(th.as_tensor(model.env.reset()))
    assert actions.shape == (2, 2) and values.shape == (2, 1) and log_prob.shape == (2,)


def test_policy_kwargs_keep_the_paper_optimizer_unless_overridden():
    policy_kwargs = dict(net_arch=dict(pi=[16], vf=[]))
    model = make_model(policy_kwargs=policy_kwargs)
    assert model.policy.optimizer.param_groups[0]["weight_decay"] == pytest.approx(1e-4)
    assert policy_kwargs == dict(net_arch=dict(pi=[16], vf=[]))  # the caller's dict is left alone
    model = make_model(policy_kwargs=dict(optimizer_kwargs=dict(weight_decay=0.0)))
    assert model.policy.optimizer.param_groups[0]["weight_decay"] == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(advantage="td"), "advantage"),
        (dict(action_clipping="tanh"), "action_clipping"),
        (dict(n_action_samples=1), "at least 2"),
        (dict(n_steps=0), "n_steps"),
    ],
)
def test_bad_arguments_are_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_model(**kwargs)


def test_an_env_that_cannot_score_actions_is_a_clear_error():
    env = make_vec_env("Pendulum-v1", n_envs=1)
    with pytest.raises(ValueError, match=r"advantage='branch'.*score_actions.*'Pendulum-v1' is not one"):
        BatchMeanREINFORCE("MlpPolicy", env)
    with pytest.raises(ValueError, match=r"advantage='episode'.*get_state.*'Pendulum-v1' is not one"):
        BatchMeanREINFORCE("MlpPolicy", env, advantage="episode")


# -- sampling and log-probabilities --------------------------------------------------------
def test_k_samples_have_shape_n_k_and_their_log_prob_is_the_gaussians():
    model = make_model(n_action_samples=5)
    obs = th.as_tensor(model.env.reset())
    samples = model.sample_actions(obs)
    assert samples.shape == (2, 5, 2)
    log_prob = model.log_prob_of_samples(obs, samples)
    assert log_prob.shape == (2, 5)

    # By hand: the policy's mean and state-independent std, a product of two Normals.
    with th.no_grad():
        mean = model.policy.action_net(model.policy.mlp_extractor.forward_actor(obs))  # (2, 2)
        std = model.policy.log_std.exp()
        expected = th.distributions.Normal(mean[:, None, :], std).log_prob(samples).sum(-1)
    th.testing.assert_close(log_prob.detach(), expected)
    # Without flattening, SB3's Gaussian sums the (K, n, 2) log-densities over axis 1: the envs.
    with th.no_grad():
        unflattened = model.policy.get_distribution(obs).log_prob(samples.transpose(0, 1))
    assert unflattened.shape == (5, 2) and not th.allclose(unflattened, expected.T)


def test_k_samples_follow_the_policy_distribution():
    model = make_model(n_action_samples=4000)
    obs = th.as_tensor(model.env.reset())
    samples = model.sample_actions(obs)
    distribution = model.policy.get_distribution(obs).distribution
    th.testing.assert_close(samples.mean(1), distribution.mean.detach(), atol=0.1, rtol=0)
    th.testing.assert_close(samples.std(1), distribution.stddev.detach(), atol=0.1, rtol=0)
    # different samples per env and per k
    assert not th.allclose(samples[0], samples[1])


# -- advantages and the loss ---------------------------------------------------------------
def test_batch_mean_advantages_sum_to_zero_per_state(rng):
    rewards = rng.normal(size=(3, 4, 8)) * 50
    advantages = batch_mean_advantages(rewards)
    np.testing.assert_allclose(advantages.sum(-1), 0.0, atol=1e-9)
    np.testing.assert_allclose(advantages, rewards - rewards.mean(-1, keepdims=True))
    normalized = batch_mean_advantages(rewards, normalize=True)
    np.testing.assert_allclose(normalized.sum(-1), 0.0, atol=1e-9)
    np.testing.assert_allclose(normalized.std(-1), 1.0, rtol=1e-6)
    # K equal rewards (every sample clipped to the same corner): no signal, and no NaN
    np.testing.assert_array_equal(batch_mean_advantages(np.full((2, 8), -3.0), normalize=True), 0.0)


def test_loss_on_a_fixed_case_equals_the_hand_computation():
    advantages = th.as_tensor(batch_mean_advantages(np.array([1.0, 2.0, 3.0, 6.0])))  # [-2, -1, 0, 3]
    log_prob = th.tensor([-1.0, -2.0, -0.5, -3.0], dtype=th.float64, requires_grad=True)
    loss = batch_mean_loss(log_prob, advantages)
    # -mean([2, 2, 0, -9]) = 5 / 4
    assert loss.item() == pytest.approx(1.25)
    loss.backward()
    th.testing.assert_close(log_prob.grad, -advantages / 4)  # no gradient flows into the advantages


def test_compute_loss_uses_the_raw_samples_log_prob():
    model = make_model()
    obs = th.as_tensor(model.env.reset())  # 2 states, 2 samples each
    actions = th.tensor([[[0.3, -0.2], [1.7, 0.4]], [[-2.0, -2.0], [0.0, 0.5]]])
    advantages = th.tensor([[1.0, -1.0], [0.5, -0.5]])
    loss, log_prob, entropy = model.compute_loss(BatchMeanSamples(obs, actions, advantages))
    with th.no_grad():  # every sample scored against its own state's Gaussian, row by row
        rows = obs.repeat_interleave(2, dim=0)
        mean = model.policy.action_net(model.policy.mlp_extractor.forward_actor(rows))
        gaussian = th.distributions.Normal(mean, model.policy.log_std.exp())
        expected = gaussian.log_prob(actions.reshape(4, 2)).sum(-1)
    assert log_prob.shape == (2, 2)
    th.testing.assert_close(log_prob.detach().reshape(4), expected)
    assert loss.item() == pytest.approx(-(advantages.reshape(4) * expected).mean().item(), rel=1e-6)
    assert entropy.shape == (2,)


def test_grouped_update_has_the_gradient_of_the_repeated_rows():
    """One evaluation per state gives the gradient of the paper's K x states rows."""
    model = make_model()
    obs = th.as_tensor(model.env.reset())
    samples = model.sample_actions(obs)  # (2, K, 2)
    K = samples.shape[1]
    rewards = np.arange(2 * K, dtype=float).reshape(2, K) ** 2
    advantages = th.as_tensor(batch_mean_advantages(rewards), dtype=th.float32)
    loss, _, _ = model.compute_loss(BatchMeanSamples(obs, samples, advantages))
    grads = th.autograd.grad(loss, list(model.policy.parameters()), allow_unused=True)
    rows = model.policy.get_distribution(obs.repeat_interleave(K, dim=0))
    flat_loss = batch_mean_loss(rows.log_prob(samples.reshape(2 * K, 2)), advantages.reshape(-1))
    flat_loss = flat_loss - model.ent_coef * rows.entropy().mean()
    flat_grads = th.autograd.grad(flat_loss, list(model.policy.parameters()), allow_unused=True)
    assert loss.item() == pytest.approx(flat_loss.item(), rel=1e-5)
    for grad, flat in zip(grads, flat_grads, strict=True):
        assert (grad is None) == (flat is None)
        if grad is not None:
            th.testing.assert_close(grad, flat, rtol=1e-4, atol=1e-6)


def test_episode_advantages_hand_computation():
    # gamma 0.5: G_a = [1.75, 1.5, 1], G_b = [1, 2]; means [1.375, 1.75]; step 2 only in a
    a, b = episode_advantages([np.array([1.0, 1.0, 1.0]), np.array([0.0, 2.0])], gamma=0.5)
    np.testing.assert_allclose(a, [0.375, -0.25, 0.0])
    np.testing.assert_allclose(b, [-0.375, 0.25])
    a, b = episode_advantages([np.array([1.0, 1.0, 1.0]), np.array([0.0, 2.0])], gamma=0.5, normalize=True)
    np.testing.assert_allclose(a, [1.0, -1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(b, [-1.0, 1.0], atol=1e-6)


# -- branch mode: what the env receives and where it continues -----------------------------
@pytest.mark.parametrize("clipping", ["component", "radial"])
def test_env_continues_with_one_of_the_k_candidates(clipping):
    env = make_env(n_envs=2, domain="simple")
    model = make_model(env, action_clipping=clipping)
    recorder = Recorder()
    model.learn(total_timesteps=2, callback=recorder)  # one decision of both envs
    (step,) = recorder.steps
    samples, candidates, rewards = step["samples"], step["candidates"], step["rewards"]
    assert samples.shape == (2, 8, 2) and rewards.shape == (2, 8)
    if clipping == "component":
        np.testing.assert_array_equal(candidates, np.clip(samples, -1, 1))
    else:
        np.testing.assert_array_equal(candidates, samples)
        assert (np.abs(samples) > 1).any()  # std 1: some samples leave the Box, and pass through
    now = env.env_method("get_state")
    for i, start in enumerate(recorder.start_states[0]):
        reference = RoboSoccerEnv("simple")
        reference.reset(seed=0)
        reached = []
        for k in range(8):
            reference.set_state(start)
            _, reward, *_ = reference.step(candidates[i, k])
            assert reward == pytest.approx(rewards[i, k])  # score_actions is what step would give
            reached.append(np.array_equal(reference.get_state().agent_pos, now[i].agent_pos))
        assert reached[step["chosen"][i]] and any(reached)
        np.testing.assert_array_equal(step["actions"][i], candidates[i, step["chosen"][i]])
    # the buffer holds the raw samples and their batch-mean advantages
    buffer = model.rollout_buffer
    assert isinstance(buffer, BranchRolloutBuffer)
    np.testing.assert_array_equal(buffer.actions[0], samples)
    np.testing.assert_allclose(buffer.advantages[0].sum(-1), 0.0, atol=1e-9)


def test_a_batched_vecenv_score_actions_is_preferred():
    class BatchedScoring(VecEnvWrapper):
        calls = 0

        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

        def score_actions(self, actions):
            BatchedScoring.calls += 1
            assert actions.shape == (self.num_envs, 8, 2)
            score = self.venv.env_method
            return np.stack([score("score_actions", a, indices=[i])[0] for i, a in enumerate(actions)])

    model = make_model(BatchedScoring(make_env()))
    model.learn(total_timesteps=6)
    assert BatchedScoring.calls == 3


def test_the_native_vecenv_trains_exactly_as_a_dummyvecenv_of_envs():
    vec_env = pytest.importorskip("sb3_robosoccer.envs.vec_env")

    def train(env, **kwargs):
        model = make_model(env, action_clipping="radial", normalize_advantage=True, **kwargs)
        model.learn(total_timesteps=2 * 30)  # horizon 20: auto-resets included
        return model

    dummy = train(make_env())
    native = train(vec_env.make_vec_env(SHORT, n_envs=2, seed=0))
    for name, value in params(dummy).items():
        assert th.equal(value, native.policy.state_dict()[name]), name
    assert list(native.ep_targets_buffer) == list(dummy.ep_targets_buffer)
    episode = train(vec_env.make_vec_env(SHORT, n_envs=2, seed=0), advantage="episode", n_action_samples=2)
    assert episode._n_updates == 1 and (episode.rollout_buffer.lengths() == 20).all()


# -- training ------------------------------------------------------------------------------
@pytest.mark.parametrize("clipping", ["component", "radial"])
def test_a_tiny_training_changes_the_policy_but_not_the_unused_value_head(clipping):
    model = make_model(action_clipping=clipping, normalize_advantage=True, learning_rate=1e-3)
    before = params(model)
    model.learn(total_timesteps=2 * 100)
    after = params(model)
    assert model._n_updates == 100
    for name in ("mlp_extractor.policy_net.0.weight", "action_net.weight", "log_std"):
        assert not th.equal(before[name], after[name]), name
    for name in ("value_net.weight", "value_net.bias"):
        assert th.equal(before[name], after[name]), name


def test_n_steps_batches_decisions_into_one_update():
    model = make_model(n_steps=5)
    model.learn(total_timesteps=2 * 5 * 3)
    assert model._n_updates == 3
    samples = model.rollout_buffer.get()  # 5 decisions x 2 envs, each state with its 8 samples
    assert samples.observations.shape[0] == 5 * 2
    assert samples.actions.shape == (5 * 2, 8, 2) and samples.advantages.shape == (5 * 2, 8)


def test_same_seed_same_weights():
    def train(seed):
        model = make_model(make_env(seed=seed), seed=seed, action_clipping="radial", normalize_advantage=True)
        model.learn(total_timesteps=2 * 60)
        return params(model)

    first, second, other = train(3), train(3), train(4)
    for name in first:
        assert th.equal(first[name], second[name]), name
    assert not all(th.equal(first[n], other[n]) for n in first)


def test_a_callback_can_stop_the_training():
    class StopAfter(BaseCallback):
        def _on_step(self) -> bool:
            return self.n_calls < 3

    model = make_model()
    model.learn(total_timesteps=2 * 10, callback=StopAfter())
    assert model.num_timesteps == 2 * 3 and model._n_updates == 2


def test_progress_bar():
    pytest.importorskip("tqdm")
    make_model().learn(total_timesteps=2 * 3, progress_bar=True)


def test_logs_train_and_episode_metrics(tmp_path):
    model = make_model(action_clipping="radial")
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(total_timesteps=2 * 50, log_interval=10)
    with open(tmp_path / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    last = rows[-1]
    for key in (
        "train/loss",
        "train/advantage_std",
        "train/entropy",
        "train/n_updates",
        "train/learning_rate",
        "rollout/ep_rew_mean",
        "rollout/ep_targets_reached_mean",
        "rollout/ep_collisions_mean",
    ):
        assert last.get(key) not in (None, ""), key
    # horizon 20, 100 steps of 2 envs: every finished episode is counted once
    assert len(model.ep_targets_buffer) == len(model.ep_info_buffer) == 4
    assert all(0 <= c <= 20 for c in model.ep_collisions_buffer)


def test_save_load_predict_round_trip(tmp_path):
    model = make_model(action_clipping="radial", normalize_advantage=True, n_action_samples=4)
    model.learn(total_timesteps=2 * 20)
    obs = model.env.reset()
    expected, _ = model.predict(obs, deterministic=True)
    assert np.all(np.linalg.norm(expected, axis=-1) <= 1 + 1e-6)  # radially clipped: inside the Box
    model.save(tmp_path / "model.zip")

    loaded = BatchMeanREINFORCE.load(tmp_path / "model.zip", device="cpu")
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], expected)
    assert (loaded.n_action_samples, loaded.action_clipping) == (4, "radial")
    assert loaded.normalize_advantage is True
    assert loaded.policy.optimizer.param_groups[0]["weight_decay"] == pytest.approx(1e-4)
    for name, value in params(model).items():
        assert th.equal(value, loaded.policy.state_dict()[name]), name
    # single observation, and training goes on with a new env
    single, _ = loaded.predict(obs[0], deterministic=True)
    np.testing.assert_allclose(single, expected[0], rtol=1e-6)
    loaded = BatchMeanREINFORCE.load(tmp_path / "model.zip", env=make_env(), device="cpu")
    loaded.learn(total_timesteps=2 * 5)
    assert loaded._n_updates == 25


# -- episode mode ---------------------------------------------------------------------------
def test_episode_mode_runs_k_rollouts_from_one_start_and_updates_once():
    model = make_model(advantage="episode", n_action_samples=3, normalize_advantage=True)
    before = params(model)
    model.learn(total_timesteps=1)  # one batch: 3 rollouts of every env
    assert model._n_updates == 1
    assert not th.equal(before["action_net.weight"], params(model)["action_net.weight"])
    buffer = model.rollout_buffer
    assert isinstance(buffer, EpisodeRolloutBuffer)
    lengths = buffer.lengths()
    assert lengths.shape == (2, 3) and (lengths == 20).all()  # untrained: every rollout hits the horizon
    for env_obs, env_actions in zip(buffer.observations, buffer.actions, strict=True):
        for k in range(1, 3):  # every rollout starts from the same state, then its own actions
            np.testing.assert_array_equal(env_obs[k][0], env_obs[0][0])
            assert not np.array_equal(env_actions[k][0], env_actions[0][0])
        assert not np.array_equal(env_obs[1][1], env_obs[0][1])
    for env_advantages in buffer.advantages:  # per env and time step, the K advantages sum to 0
        np.testing.assert_allclose(env_advantages.reshape(3, 20).sum(0), 0.0, atol=1e-5)
    assert model.num_timesteps == 2 * 3 * 20
    assert len(model.ep_info_buffer) == len(model.ep_targets_buffer) == 6


def test_episode_mode_rollouts_really_restart_from_the_saved_state():
    env = make_env(n_envs=1)
    model = make_model(env, advantage="episode", n_action_samples=2)
    recorder = Recorder()
    model.learn(total_timesteps=1, callback=recorder)
    (start,) = recorder.episode_starts[0]
    # the env's start state (saved after the batch's reset) is the one the buffer's
    # rollouts start from
    reference = RoboSoccerEnv(SHORT)
    reference.reset(seed=0)
    reference.set_state(start)
    first_action = model.rollout_buffer.actions[0][1][0]
    obs, *_ = reference.step(np.clip(first_action, -1, 1))  # component clipping, as the env got it
    np.testing.assert_allclose(obs, model.rollout_buffer.observations[0][1][1], rtol=1e-6)


def test_radial_clip():
    actions = np.array([[3.0, 4.0], [0.3, -0.4], [0.0, 0.0]], dtype=np.float32)
    np.testing.assert_allclose(radial_clip(actions), [[0.6, 0.8], [0.3, -0.4], [0.0, 0.0]], rtol=1e-6)
    assert radial_clip(actions).dtype == np.float32


@pytest.mark.parametrize(("continuation", "hold"), [("hold", 1), ("baseline", 1), ("baseline", 3)])
def test_multi_step_branch_scores_are_discounted_sums_of_the_rollout(continuation, hold):
    """score_actions over h steps equals stepping a copy h times by hand: the candidate
    for ``hold`` steps, then the continuation."""
    from sb3_robosoccer import make_vec_env as make_native

    venv = make_native("dynamic", n_envs=3, seed=4)
    venv.reset()
    cand = np.array([[[1.0, 0.0], [0.0, 1.0]]] * 3)
    scores = venv.score_actions(cand, horizon=4, gamma=0.9, continuation=continuation, hold=hold)
    one = venv.score_actions(cand)
    start = venv.get_state()
    for k in range(2):
        venv.set_state(start)
        total = np.zeros(3)
        for i in range(4):
            joint = baseline_actions(venv.world.state)
            if i < hold or continuation == "hold":
                joint[:, 0] = cand[:, k]
            events = venv.world.step(joint, observed=slice(0, 1))
            total += 0.9**i * events.reward[:, 0]
            if i == 0:
                np.testing.assert_allclose(events.reward[:, 0], one[:, k])
        np.testing.assert_allclose(scores[:, k], total)
    venv.set_state(start)


def test_batch_mean_reinforce_learns_with_multi_step_branch_returns():
    from sb3_robosoccer import make_vec_env as make_native

    env = make_native(load_domain("simple").replace(observation={"mode": "relative"}), n_envs=8, seed=3)
    model = BatchMeanREINFORCE(
        "MlpPolicy", env, n_steps=4, branch_horizon=3, branch_continuation="baseline",
        action_clipping="radial", normalize_advantage=True, seed=3,
    )  # fmt: skip
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=8 * 4 * 2)
    assert any(not th.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=True))
    with pytest.raises(ValueError, match="branch_horizon must be at least 1"):
        BatchMeanREINFORCE("MlpPolicy", env, branch_horizon=0)
    with pytest.raises(ValueError, match="branch_hold must be in"):
        BatchMeanREINFORCE("MlpPolicy", env, branch_horizon=3, branch_hold=4)
    with pytest.raises(ValueError, match="hold in"):
        env.score_actions(np.zeros((8, 2, 2)), horizon=3, hold=0)


def test_branch_hold_reaches_the_env():
    """branch_hold > 1 is passed to score_actions as ``hold`` (1 is left out, so VecEnvs
    without the keyword keep working)."""
    from sb3_robosoccer import make_vec_env as make_native

    env = make_native(load_domain("simple").replace(observation={"mode": "relative"}), n_envs=2, seed=3)
    calls = []
    real = env.score_actions
    env.score_actions = lambda actions, **kw: calls.append(kw) or real(actions, **kw)
    for hold in (1, 3):
        model = BatchMeanREINFORCE(
            "MlpPolicy", env, n_steps=2, branch_horizon=4, branch_hold=hold,
            branch_continuation="baseline", action_clipping="radial", seed=3,
        )  # fmt: skip
        model.learn(total_timesteps=4)
        expected = dict(horizon=4, gamma=model.gamma, continuation="baseline")
        assert calls[-1] == (expected | {"hold": 3} if hold > 1 else expected)


def test_episode_counts_are_filed_from_infos_with_and_without_them():
    """Targets and collisions per episode from the step infos: all of them carrying both
    counts (the package's envs), or some carrying one or none (a wrapper's), where an
    info with neither is not counted."""
    model = make_model()
    model._setup_learn(1)
    n = model.n_envs
    live, none = np.ones(n, dtype=bool), np.zeros(n, dtype=bool)
    full = [{"targets_reached": 1, "collisions": i % 2} for i in range(n)]
    model._update_episode_metrics(full, none, live)
    model._update_episode_metrics(full, np.arange(n) == 0, live)
    assert list(model.ep_targets_buffer) == [2.0] and list(model.ep_collisions_buffer) == [0.0]
    partial = [{"collisions": 1}] + [{}] * (n - 1)
    model._update_episode_metrics(partial, np.ones(n, dtype=bool), live)
    assert list(model.ep_targets_buffer) == [2.0, 0.0] and list(model.ep_collisions_buffer) == [0.0, 1.0]
    np.testing.assert_array_equal(model._ep_targets[1:], 2.0)  # no counts: not filed, not reset
