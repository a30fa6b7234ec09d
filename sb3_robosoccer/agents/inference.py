"""A fast inference path: the deterministic action of an SB3 MLP policy, in plain numpy.

SB3's ``model.predict(obs, deterministic=True)`` converts the observation to a torch
tensor, runs the policy's modules and builds a distribution object only to take its
mean, then converts back: a few hundred microseconds per call on a slow core, nearly all
of it overhead, for a network of a few thousand weights. :class:`FastPolicy` holds the same network as float32
numpy matrices and computes the same action with a handful of numpy calls:

>>> from sb3_robosoccer.agents.inference import FastPolicy
>>> fast = FastPolicy.from_model(model)  # doctest: +SKIP
>>> fast(obs)  # (D,) -> (2,), or (N, D) -> (N, 2), or (..., D) -> (..., 2)  # doctest: +SKIP

What it reproduces, from ``ActorCriticPolicy`` (SB3's on-policy policies: PPO's, A2C's,
and :class:`~sb3_robosoccer.reinforce.BatchMeanREINFORCE`'s ``MlpPolicy``) on a ``Box``
observation and action space:

* the observation cast to float32 (SB3's ``preprocess_obs`` for a non-image ``Box``),
  flattened (``FlattenExtractor``, the only features extractor supported);
* the policy latent MLP ``mlp_extractor.policy_net`` (``Linear`` layers and the
  activations SB3 builds them with: ``Tanh``, ``ReLU``, ``ELU``, ``LeakyReLU``, ``SELU``,
  ``Sigmoid``, ``SiLU``, ``Identity``);
* ``action_net``, the mean of the Gaussian (gSDE's too: with ``squash_output`` its tanh);
* the post-processing of ``predict``: BatchMeanREINFORCE with
  ``action_clipping="radial"`` scales the action to length at most 1 (``a / max(1,
  |a|)``); otherwise SB3's clip per component to ``[low, high]`` of the action space
  (or, with ``squash_output``, the rescaling from ``[-1, 1]`` to ``[low, high]``).

Anything else (a ``Dict`` or image observation, another features extractor, an
overridden ``predict``/``_predict``/``forward_actor``, an activation not listed) is a
``ValueError`` from :meth:`FastPolicy.from_model`; callers fall back to ``predict`` (as
:class:`~sb3_robosoccer.agents.adapters.ModelPolicy` does). The actions agree with
``predict`` to float32 rounding (the sums run in another order), not bit for bit. One
difference: ``predict`` refuses an observation with a NaN (torch's distribution checks),
the fast path returns NaN actions for it. A batch's products run on one BLAS thread, so
its actions do not depend on how many CPUs the process may use.

The weights are a copy: a model trained further (or loaded with new parameters) needs a
new ``FastPolicy``; :func:`parameters_version` tells when.

Speed. A single observation (a 1-D array) goes through preallocated buffers in which
every layer's bias is folded into its matrix (a constant 1 appended to every layer's
input), so a two-hidden-layer tanh network costs six numpy calls (a copy-and-cast, three
``np.dot``, two ``np.tanh``) and a little Python for the clipping: about 1 us of call
overhead each, which is what limits it. Batches run in blocks of ``block_rows`` rows
through preallocated buffers (contiguous, as numpy's tanh is twice as fast on contiguous
arrays), keeping the intermediates in the cache; there the three matrix products
dominate. The buffers are guarded by a lock taken without waiting: a call made while
another thread uses them gets fresh ones, so a ``FastPolicy`` is safe to share between
threads. ``benchmarks/bench_inference.py`` measures it.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["ACTIVATIONS", "FastPolicy", "parameters_version"]

#: The activation modules the fast path knows (by ``torch.nn`` class name), with the
#: parameters it reads from them.
ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "SELU", "Sigmoid", "SiLU", "Identity")

_SELU_ALPHA = 1.6732632423543772848170429916717
_SELU_SCALE = 1.0507009873554804934193349852946

_SUPPORTED = (
    "the fast path supports flat Box observations and MLP policies (SB3's ActorCriticPolicy with "
    "the FlattenExtractor, Linear layers and elementwise activations, a Gaussian over a Box action)"
)

Activation = tuple[str, float]  # (name, parameter: ELU's alpha, LeakyReLU's slope, else 0)


def _activation_fn(spec: Activation) -> Callable[..., Any] | None:
    """The activation as ``act(x, out=x)``, in place on a float32 array (None: the identity).

    Tanh is numpy's ufunc itself (no Python frame on the fast path).
    """
    name, param = spec
    p = np.float32(param)
    half = np.float32(0.5)
    zero = np.float32(0.0)
    tanh, maximum, minimum, expm1 = np.tanh, np.maximum, np.minimum, np.expm1

    if name == "Tanh":
        return tanh
    if name == "ReLU":

        def relu(x: np.ndarray, out: np.ndarray) -> None:
            maximum(x, zero, out=out)

        return relu
    if name == "LeakyReLU":
        # x if x >= 0 else slope * x: the larger of the two for slope <= 1, the smaller above
        pick = maximum if param <= 1.0 else minimum

        def leaky_relu(x: np.ndarray, out: np.ndarray) -> None:
            pick(x, x * p, out=out)

        return leaky_relu
    if name in ("ELU", "SELU"):
        alpha = p if name == "ELU" else np.float32(_SELU_ALPHA)
        scale = np.float32(_SELU_SCALE) if name == "SELU" else None

        def elu(x: np.ndarray, out: np.ndarray) -> None:  # max(x, 0) + alpha * expm1(min(x, 0))
            neg = minimum(x, zero)
            expm1(neg, out=neg)
            neg *= alpha
            maximum(x, zero, out=out)
            out += neg
            if scale is not None:
                out *= scale

        return elu
    if name == "Sigmoid":

        def sigmoid(x: np.ndarray, out: np.ndarray) -> None:  # 0.5 * tanh(x / 2) + 0.5: no overflow
            np.multiply(x, half, out=out)
            tanh(out, out=out)
            out *= half
            out += half

        return sigmoid
    if name == "SiLU":

        def silu(x: np.ndarray, out: np.ndarray) -> None:  # x * sigmoid(x)
            s = x * half
            tanh(s, out=s)
            s *= half
            s += half
            np.multiply(x, s, out=out)

        return silu
    if name == "Identity":
        return None
    raise ValueError(f"unknown activation {name!r}: the fast path knows {', '.join(ACTIVATIONS)}")


class _OneBlasThread:
    """numpy's BLAS on one thread while any thread is inside (a context manager).

    OpenBLAS splits a large matrix product among its threads, and the split changes the
    last bits of the result, so a batch's actions (and, in time, an episode) would depend
    on how many CPUs the process may use (``taskset``, the machine). On one thread they
    do not, and at these networks' sizes it is also the faster (900 rows of a 64 x 64
    MLP: 614 against 821 us on a 2-core machine).
    The limit is taken by the first thread in and given back by the last one out
    (:mod:`threadpoolctl`), so concurrent calls do not undo each other's.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._depth = 0
        self._controller: Any = None
        self._limiter: Any = None

    def __enter__(self) -> None:
        with self._lock:
            if self._depth == 0:
                if self._controller is None:
                    from threadpoolctl import ThreadpoolController

                    self._controller = ThreadpoolController()
                self._limiter = self._controller.limit(limits=1, user_api="blas")
            self._depth += 1

    def __exit__(self, *exc: object) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self._limiter.restore_original_limits()
                self._limiter = None


_ONE_BLAS_THREAD = _OneBlasThread()


class _Buffers:
    """Per-layer float32 buffers of one observation, each with a trailing 1 (the bias's input)."""

    def __init__(self, widths: Sequence[int]) -> None:
        self.arrays = [np.ones(w + 1, dtype=np.float32) for w in widths]
        # the part a layer writes: all but the trailing 1
        self.views = [a[:w] for a, w in zip(self.arrays, widths, strict=True)]


class _BlockBuffers:
    """Buffers of a block of ``rows`` observations: the input with a column of ones (the
    first layer's bias folded into its matrix), the hidden layers contiguous (numpy's
    tanh is twice as fast on contiguous arrays as on row-padded ones)."""

    def __init__(self, rows: int, widths: Sequence[int]) -> None:
        self.rows = rows
        self.input = np.ones((rows, widths[0] + 1), dtype=np.float32)
        self.hidden = [np.empty((rows, w), dtype=np.float32) for w in widths[1:]]


class FastPolicy:
    """The deterministic action of an MLP policy, computed with numpy alone.

    Build it with :meth:`from_model`; the constructor takes the network itself.

    :param weights: the matrices of the layers, each (in, out): the hidden layers', then
        the action layer's
    :param biases: their biases, each (out,)
    :param activations: one per hidden layer, ``(name, parameter)`` with a name of
        :data:`ACTIVATIONS` (the parameter: ELU's alpha, LeakyReLU's negative slope)
    :param observation_shape: the observation space's shape (flattened to ``weights[0]``'s
        inputs)
    :param action_low: the action space's lower bounds (its shape is the action's)
    :param action_high: its upper bounds
    :param postprocess: ``"clip"`` (per component to [low, high], SB3), ``"radial"``
        (``a / max(1, |a|)``, BatchMeanREINFORCE's radial clipping), ``"unscale"`` (from
        [-1, 1] to [low, high], SB3 with ``squash_output``) or ``"none"``
    :param squash: apply tanh to the action layer's output first (gSDE's squashing)
    :param block_rows: rows per block of a batch
    """

    def __init__(
        self,
        weights: Sequence[np.ndarray],
        biases: Sequence[np.ndarray],
        activations: Sequence[Activation],
        observation_shape: Sequence[int],
        action_low: np.ndarray,
        action_high: np.ndarray,
        postprocess: str = "clip",
        squash: bool = False,
        block_rows: int = 1024,
    ) -> None:
        if postprocess not in ("clip", "radial", "unscale", "none"):
            raise ValueError(f"postprocess must be clip, radial, unscale or none, got {postprocess!r}")
        if len(weights) != len(biases) or len(weights) != len(activations) + 1 or not weights:
            raise ValueError("need one bias per layer and one activation per hidden layer")
        self.observation_shape = tuple(int(d) for d in observation_shape)
        self.obs_dim = math.prod(self.observation_shape)
        low = np.asarray(action_low, dtype=np.float32)
        high = np.asarray(action_high, dtype=np.float32)
        self.action_shape = low.shape
        self.act_dim = math.prod(self.action_shape)
        widths = [self.obs_dim]
        augmented = []
        for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
            w = np.asarray(w, dtype=np.float32)
            b = np.asarray(b, dtype=np.float32).reshape(-1)
            if w.ndim != 2 or w.shape[0] != widths[-1] or b.shape != (w.shape[1],):
                raise ValueError(f"layer {i}: weight {w.shape} and bias {b.shape} do not chain")
            widths.append(w.shape[1])
            # [W; b]: x @ W + b == [x, 1] @ [W; b]
            augmented.append(np.ascontiguousarray(np.vstack([w, b[None, :]])))
        if widths[-1] != self.act_dim:
            raise ValueError(f"the action layer gives {widths[-1]} numbers, the action space {self.act_dim}")
        self.weights = [a[:-1] for a in augmented]
        self.biases = [a[-1] for a in augmented]
        self.activations = [(str(n), float(p)) for n, p in activations]
        self.postprocess = postprocess
        self.squash = bool(squash)
        self.block_rows = int(block_rows)
        self.action_low, self.action_high = low, high
        self._flat_low, self._flat_high = low.reshape(-1), high.reshape(-1)
        self._bounds = list(zip(self._flat_low.tolist(), self._flat_high.tolist(), strict=True))
        self._hidden_widths = widths[:-1]  # every layer's input: the observation, the hidden layers
        self._acts = [_activation_fn(a) for a in self.activations]
        self._layers = list(zip(augmented[:-1], self._acts, strict=True))
        self._out_layer = augmented[-1]
        self._lock = threading.Lock()
        self._acquire, self._release = self._lock.acquire, self._lock.release
        self._single_shape = (self.obs_dim,)
        self._one_row_shape, self._one_action_shape = (1, self.obs_dim), (1, *self.action_shape)
        self._single = self._make_single()
        self._block: _BlockBuffers | None = None
        # a block: the first layer with its bias folded in, the others' biases added after
        self._block_layers = [
            (w if i == 0 else w[:-1], None if i == 0 else w[-1], act)
            for i, (w, act) in enumerate(self._layers)
        ]
        self._block_out = augmented[-1] if not self._layers else self.weights[-1]
        self._block_out_bias = None if not self._layers else self.biases[-1]

    # -- building it from a model ---------------------------------------------------------
    @classmethod
    def from_model(cls, model: Any, block_rows: int = 1024) -> FastPolicy:
        """The deterministic actor of an SB3 on-policy model (or of its policy).

        :param model: a BatchMeanREINFORCE, PPO or A2C model (or an ``ActorCriticPolicy``)
        :raises ValueError: the model is not one the fast path reproduces exactly (the
            message says why); use its ``predict``
        """
        return cls(**_extract(model), block_rows=block_rows)

    # -- inference --------------------------------------------------------------------------
    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The actions of observations (..., D) (any float or int dtype): (..., *action_shape).

        One observation of shape (D,) gives one action of shape (2,) (the action space's).
        """
        if type(obs) is np.ndarray:
            shape = obs.shape
            if shape == self._single_shape and self._acquire(False):
                try:
                    return self._single(obs)
                finally:
                    self._release()
            if shape == self._one_row_shape and self._acquire(False):  # a batch of one
                try:
                    return self._single(obs[0]).reshape(self._one_action_shape)
                finally:
                    self._release()
        return self._batch(obs)

    def _make_single(self) -> Callable[[np.ndarray], np.ndarray]:
        """The function of one observation (D,), through the 1-D buffers (under the lock)."""
        buffers = _Buffers(self._hidden_widths)
        first = buffers.views[0]
        # per hidden layer: (its input with the trailing 1, [W; b], where it writes, activation)
        steps = tuple(
            (buffers.arrays[i], w, buffers.views[i + 1], act) for i, (w, act) in enumerate(self._layers)
        )
        last, out_layer = buffers.arrays[-1], self._out_layer
        copyto, dot, hypot = np.copyto, np.dot, math.hypot
        low, high, bounds = self._flat_low, self._flat_high, self._bounds
        post, squash = self.postprocess, self.squash
        shape = self.action_shape if self.action_shape != (self.act_dim,) else None

        def single(obs: np.ndarray) -> np.ndarray:
            copyto(first, obs, casting="unsafe")
            for x, w, out, act in steps:
                dot(x, w, out)
                if act is not None:
                    act(out, out)
            a = dot(last, out_layer)  # a fresh (act_dim,) array
            if squash:
                np.tanh(a, out=a)
            if post == "radial":
                n = hypot(*a.tolist())
                if n > 1.0:  # NaN stays NaN, as with a / max(1, NaN)
                    a /= n
            elif post == "clip":  # as np.clip: a NaN stays NaN
                i = 0
                for v, (lo, hi) in zip(a.tolist(), bounds, strict=True):
                    if v < lo:
                        a[i] = lo
                    elif v > hi:
                        a[i] = hi
                    i += 1
            elif post == "unscale":
                a = low + (0.5 * (a + 1.0) * (high - low))
            return a if shape is None else a.reshape(shape)

        return single

    def _batch(self, obs: Any) -> np.ndarray:
        obs = np.asarray(obs)
        k = len(self.observation_shape)
        if obs.ndim >= k and obs.shape[obs.ndim - k :] == self.observation_shape:
            lead = obs.shape[: obs.ndim - k]
        elif obs.ndim >= 1 and obs.shape[-1] == self.obs_dim:  # already flattened
            lead = obs.shape[:-1]
        else:
            raise ValueError(
                f"observations of shape {obs.shape} do not end with the observation shape "
                f"{self.observation_shape} (or its {self.obs_dim} numbers)"
            )
        flat = obs.reshape(-1, self.obs_dim)
        n_rows = flat.shape[0]
        out = np.empty((n_rows, self.act_dim), dtype=np.float32)
        if n_rows == 1 and self._acquire(False):  # one row: the 1-D path
            try:
                out[0] = self._single(flat[0]).reshape(-1)
            finally:
                self._release()
        elif n_rows:
            rows = min(n_rows, self.block_rows)
            with _ONE_BLAS_THREAD:  # the same numbers on any number of CPUs
                if self._acquire(False):
                    try:
                        if self._block is None or self._block.rows < rows:
                            self._block = _BlockBuffers(rows, self._hidden_widths)
                        self._forward(flat, out, self._block)
                    finally:
                        self._release()
                else:  # another thread is using the buffers
                    self._forward(flat, out, _BlockBuffers(rows, self._hidden_widths))
            if self._block_out_bias is not None:
                out += self._block_out_bias
            self._post_batch(out)
        return out.reshape(*lead, *self.action_shape)

    def _forward(self, flat: np.ndarray, out: np.ndarray, buffers: _BlockBuffers) -> None:
        """The action layer's output, less its bias, of every row of ``flat`` into ``out``."""
        matmul, copyto = np.matmul, np.copyto
        step, d = buffers.rows, self.obs_dim
        for start in range(0, flat.shape[0], step):
            stop = min(start + step, flat.shape[0])
            n = stop - start
            x = buffers.input[:n]
            copyto(x[:, :d], flat[start:stop], casting="unsafe")
            for (w, b, act), h in zip(self._block_layers, buffers.hidden, strict=True):
                h = h[:n]
                matmul(x, w, out=h)
                if b is not None:
                    h += b
                if act is not None:
                    act(h, h)
                x = h
            matmul(x, self._block_out, out=out[start:stop])

    def _post_batch(self, a: np.ndarray) -> None:
        if self.squash:
            np.tanh(a, out=a)
        if self.postprocess == "clip":
            np.minimum(np.maximum(a, self._flat_low, out=a), self._flat_high, out=a)
        elif self.postprocess == "radial":
            norm = np.hypot(a[:, 0], a[:, 1]) if self.act_dim == 2 else np.sqrt(np.einsum("ij,ij->i", a, a))
            np.maximum(norm, np.float32(1.0), out=norm)
            a /= norm[:, None]
        elif self.postprocess == "unscale":
            a[...] = self._flat_low + (0.5 * (a + 1.0) * (self._flat_high - self._flat_low))

    # a lock and buffers do not pickle: a copy is rebuilt from the network
    def __getstate__(self) -> dict[str, Any]:
        return dict(
            weights=self.weights,
            biases=self.biases,
            activations=self.activations,
            observation_shape=self.observation_shape,
            action_low=self.action_low,
            action_high=self.action_high,
            postprocess=self.postprocess,
            squash=self.squash,
            block_rows=self.block_rows,
        )

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state)  # type: ignore[misc]

    def __repr__(self) -> str:
        sizes = " -> ".join(str(w) for w in [self.obs_dim, *(w.shape[1] for w in self.weights)])
        acts = ", ".join(sorted({n for n, _ in self.activations})) or "none"
        return f"FastPolicy({sizes}, activations: {acts}, postprocess={self.postprocess!r})"


# -- extraction from SB3 ------------------------------------------------------------------
def _policy_of(model: Any) -> Any:
    from stable_baselines3.common.policies import ActorCriticPolicy

    if isinstance(model, ActorCriticPolicy):
        return model
    policy = getattr(model, "policy", None)
    if not isinstance(policy, ActorCriticPolicy):
        raise ValueError(
            f"{type(model).__name__} has no ActorCriticPolicy (its policy is {type(policy).__name__}): "
            f"{_SUPPORTED}"
        )
    return policy


def _check_not_overridden(obj: Any, base: type, names: Sequence[str], what: str) -> None:
    for name in names:
        if getattr(type(obj), name, None) is not getattr(base, name):
            raise ValueError(
                f"{what} {type(obj).__name__} overrides {name}, which the fast path cannot reproduce: "
                f"{_SUPPORTED}"
            )


def _extract(model: Any) -> dict[str, Any]:
    import torch as th
    from gymnasium import spaces
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.distributions import (
        DiagGaussianDistribution,
        StateDependentNoiseDistribution,
    )
    from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel, BasePolicy
    from stable_baselines3.common.preprocessing import is_image_space
    from stable_baselines3.common.torch_layers import FlattenExtractor, MlpExtractor

    from sb3_robosoccer.dagger import DAgger
    from sb3_robosoccer.reinforce import BatchMeanREINFORCE

    policy = _policy_of(model)
    postprocess = None
    if policy is not model:  # an algorithm: its predict decides the post-processing
        predict = getattr(type(model), "predict", None)
        if predict is BatchMeanREINFORCE.predict:
            if getattr(model, "action_clipping", "component") == "radial":
                postprocess = "radial"
        elif predict is DAgger.predict:
            postprocess = "radial"
        elif predict is not BaseAlgorithm.predict:
            raise ValueError(
                f"{type(model).__name__} overrides predict, which the fast path cannot reproduce: "
                f"{_SUPPORTED}"
            )
    _check_not_overridden(policy, BasePolicy, ["predict"], "the policy")
    _check_not_overridden(policy, BaseModel, ["obs_to_tensor"], "the policy")
    _check_not_overridden(
        policy,
        ActorCriticPolicy,
        ["_predict", "get_distribution", "_get_action_dist_from_latent", "extract_features"],
        "the policy",
    )

    obs_space, act_space = policy.observation_space, policy.action_space
    if not isinstance(obs_space, spaces.Box) or is_image_space(obs_space):
        raise ValueError(f"observation space {obs_space}: {_SUPPORTED}")
    if not isinstance(act_space, spaces.Box):
        raise ValueError(f"action space {act_space}: {_SUPPORTED}")
    extractor = policy.pi_features_extractor
    if type(extractor) is not FlattenExtractor:
        raise ValueError(f"features extractor {type(extractor).__name__}: {_SUPPORTED}")
    extractor_modules = list(extractor.modules())[1:]
    if len(extractor_modules) != 1 or type(extractor_modules[0]) is not th.nn.Flatten:
        raise ValueError(f"features extractor {extractor}: {_SUPPORTED}")
    mlp = policy.mlp_extractor
    if type(mlp) is not MlpExtractor or type(mlp.policy_net) is not th.nn.Sequential:
        raise ValueError(f"latent network {type(mlp).__name__}: {_SUPPORTED}")

    dist = policy.action_dist
    if type(dist) is DiagGaussianDistribution:
        squash = False
    elif type(dist) is StateDependentNoiseDistribution:
        squash = dist.bijector is not None
    else:
        raise ValueError(f"action distribution {type(dist).__name__}: {_SUPPORTED}")

    def numpy(t: th.Tensor) -> np.ndarray:
        return t.detach().cpu().to(th.float32).numpy().copy()

    def bias(linear: th.nn.Linear) -> np.ndarray:
        return np.zeros(linear.out_features, np.float32) if linear.bias is None else numpy(linear.bias)

    weights, biases, activations = [], [], []
    pending: th.nn.Linear | None = None  # a Linear waiting for its activation
    for module in mlp.policy_net:
        if type(module) is th.nn.Linear:
            if pending is not None:  # Linear, Linear: the identity between them
                activations.append(("Identity", 0.0))
            pending = module
            weights.append(numpy(module.weight).T)
            biases.append(bias(module))
            continue
        name = type(module).__name__
        if pending is None or name not in ACTIVATIONS or type(module) is not getattr(th.nn, name):
            raise ValueError(f"latent network module {module}: {_SUPPORTED}")
        if name == "ELU":
            param = float(module.alpha)
        elif name == "LeakyReLU":
            param = float(module.negative_slope)
        else:
            param = 0.0
        activations.append((name, param))
        pending = None
    if pending is not None:
        activations.append(("Identity", 0.0))
    action_net = policy.action_net
    if type(action_net) is not th.nn.Linear:
        raise ValueError(f"action net {action_net}: {_SUPPORTED}")
    weights.append(numpy(action_net.weight).T)
    biases.append(bias(action_net))

    if postprocess is None:
        postprocess = "unscale" if policy.squash_output else "clip"
    return dict(
        weights=weights,
        biases=biases,
        activations=activations,
        observation_shape=obs_space.shape,
        action_low=act_space.low,
        action_high=act_space.high,
        postprocess=postprocess,
        squash=squash,
    )


def parameters_version(model: Any) -> tuple[Any, ...]:
    """A key that changes when the model's policy weights (or its policy) change.

    It reads torch's in-place version counters, which optimizer steps and
    ``load_state_dict``/``set_parameters`` advance (a write through ``param.data`` does not).
    """
    policy = getattr(model, "policy", model)
    params = getattr(policy, "parameters", None)
    versions = tuple(p._version for p in params()) if callable(params) else ()
    return (id(policy), getattr(model, "action_clipping", None), versions)
