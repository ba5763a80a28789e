"""GLAD in JAX: the network of :mod:`lad.learn.glad` as pure functions of a flat parameter dict, and Adam.

The parameters are a dict keyed by the torch network's ``state_dict`` names with the same shapes
(:func:`lad.learn.glad_config.param_shapes`), so weights move between the backends as numpy arrays with no
conversion: ``GladNet.load_state_dict({k: torch.from_numpy(v) ...})`` one way, ``{k: v.numpy() ...}`` the other.

The equations are torch's: "same" circular 1-D convolutions, ReLU and max-pooling (the remainder dropped) on
each frame's scan; two GRUs with torch's gates in the order reset, update, new,
``n = tanh(W_in x + b_in + r * (W_hn h + b_hn))``, ``h' = (1 - z) n + z h``, from ``h = 0``; dense layers with
ReLU and inverted dropout (kept units scaled by ``1 / (1 - p)``). :func:`adam_update` is torch's Adam
(``weight_decay`` added to the gradient as an L2 term before the moments, bias-corrected, ``eps`` outside the
square root).

On a frame batch (:func:`forward_frames`) everything that depends on one frame alone is computed once per
distinct frame, however many windows hold it: the convolutions (as matrix products over unfolded patches, see
:func:`scan_features`) and the scan GRU's input gates ``W_ih x + b_ih``; only the recurrences run per window.

Everything here is traceable by :func:`jax.jit` with the config static (:class:`GladConfig` is frozen and
hashable). The functions take numpy or JAX arrays and return JAX arrays.

Example:
    >>> import numpy as np
    >>> from lad.learn.glad_config import GladConfig
    >>> params = init_params(GladConfig(), 72, np.random.default_rng(0))
    >>> forward(params, GladConfig(), np.zeros((5, 20, 72), np.float32), np.zeros((5, 20, 2), np.float32)).shape
    (5,)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from lad.learn.glad_config import GladConfig, param_shapes

Params = dict[str, jax.Array]


def init_params(config: GladConfig, channels: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Fresh float32 parameters with torch's default initialisation: every weight and bias uniform in
    ``+-1/sqrt(fan_in)`` (fan_in: ``in x kernel`` of a convolution, ``in`` of a dense layer, the hidden size
    of a GRU). Drawn from ``rng`` in :func:`param_shapes`' order (the distribution of torch's, not its draws)."""
    shapes = param_shapes(config, channels)
    params = {}
    for name, shape in shapes.items():
        if "_gru." in name:
            fan_in = shapes[name.split(".")[0] + ".weight_hh_l0"][1]  # torch's GRU: 1/sqrt(hidden) for all
        else:
            weight = shapes[name.rsplit(".", 1)[0] + ".weight"]  # a bias takes its layer's fan_in
            fan_in = int(np.prod(weight[1:]))
        params[name] = (rng.uniform(-1.0, 1.0, shape) / np.sqrt(fan_in)).astype(np.float32)
    return params


def _conv_layers(config: GladConfig) -> list[tuple[str, int, int]]:
    return [(f"scan_conv.{3 * i}.conv", kernel, pool)
            for i, (kernel, pool) in enumerate(zip(config.conv_kernels, config.pools, strict=True))]


def scan_features(params: Mapping[str, jax.Array], config: GladConfig, frames: jax.Array) -> jax.Array:
    """The scan path's per-frame features: ``frames (N, K) -> (N, C L)`` (C filters at L final positions,
    flattened channel-major as torch flattens ``(N, C, L)``).

    Each convolution is one matrix product over unfolded patches (im2col): the circularly padded input
    ``(N, K', C)`` (channels last) is unfolded into ``(N, K', kernel C)`` and multiplied by the weight laid out as
    ``(kernel C, C')``. XLA's CPU convolution at these sizes is slow, its backward most of all (about 8x its
    forward); as matrix products the forward and both gradients are plain GEMMs.
    """
    x = jnp.asarray(frames)[:, :, None]  # (N, K, 1): positions, then channels
    for name, kernel, pool in _conv_layers(config):
        pad = kernel // 2
        weight = params[f"{name}.weight"]  # (C', C, kernel), torch's layout
        length = x.shape[1]
        padded = jnp.concatenate([x[:, -pad:], x, x[:, :pad]], axis=1) if pad else x  # (N, K' + 2 pad, C)
        patches = jnp.concatenate([padded[:, j:j + length] for j in range(kernel)], axis=-1)  # (N, K', kernel C)
        taps = jnp.transpose(weight, (2, 1, 0)).reshape(kernel * weight.shape[1], weight.shape[0])  # (kernel C, C')
        x = jax.nn.relu(patches @ taps + params[f"{name}.bias"])  # (N, K', C')
        n, length, channels = x.shape
        x = x[:, :length // pool * pool].reshape(n, length // pool, pool, channels).max(axis=2)
    return jnp.swapaxes(x, 1, 2).reshape(x.shape[0], -1)


def gru_input_gates(params: Mapping[str, jax.Array], name: str, inputs: jax.Array) -> jax.Array:
    """The input's part of GRU ``name``'s gates, ``W_ih x + b_ih``: ``inputs (..., n) -> (..., 3H)``.

    It depends on one step's input only, so for windows of shared frames it is computed once per frame
    (:func:`forward_frames`) and gathered, as the scan features are."""
    return inputs @ params[f"{name}.weight_ih_l0"].T + params[f"{name}.bias_ih_l0"]


def gru_recurrence(params: Mapping[str, jax.Array], name: str, gates_in: jax.Array) -> jax.Array:
    """The last hidden state ``(B, H)`` of GRU ``name`` from a zero state, given its input gates time-major,
    ``gates_in (T, B, 3H)`` (:func:`gru_input_gates`), with torch's gate equations."""
    return _recurrence(params[f"{name}.weight_hh_l0"], params[f"{name}.bias_hh_l0"], gates_in)


def _recurrence_states(w_hh: jax.Array, b_hh: jax.Array, gates_in: jax.Array):
    """The recurrence ``h' = (1 - z) n + z h`` from ``h = 0`` over ``gates_in (T, B, 3H)``: the last state
    ``(B, H)`` and, per step, what its gradient needs: ``(h, r, z, n, W_hn h + b_hn)``, each ``(T, B, H)``."""
    hidden = w_hh.shape[1]

    def step(h, gate_in):
        gate_h = h @ w_hh.T + b_hh  # (B, 3H)
        r = jax.nn.sigmoid(gate_in[:, :hidden] + gate_h[:, :hidden])
        z = jax.nn.sigmoid(gate_in[:, hidden:2 * hidden] + gate_h[:, hidden:2 * hidden])
        n = jnp.tanh(gate_in[:, 2 * hidden:] + r * gate_h[:, 2 * hidden:])
        return (1 - z) * n + z * h, (h, r, z, n, gate_h[:, 2 * hidden:])

    return jax.lax.scan(step, jnp.zeros((gates_in.shape[1], hidden), gates_in.dtype), gates_in)


@jax.custom_vjp
def _recurrence(w_hh: jax.Array, b_hh: jax.Array, gates_in: jax.Array) -> jax.Array:
    return _recurrence_states(w_hh, b_hh, gates_in)[0]


def _recurrence_forward(w_hh, b_hh, gates_in):
    h, saved = _recurrence_states(w_hh, b_hh, gates_in)
    return h, (w_hh, saved)


def _recurrence_backward(residuals, grad_h):
    """Backpropagation through time by hand: the reverse scan carries only ``dL/dh`` and emits each step's gate
    gradients; the weight gradients are then one matrix product over all steps (autodiff of the scan instead
    accumulates ``dL/dW_hh`` inside the loop, a second small product per step)."""
    w_hh, (h_prev, r, z, n, gate_h_new) = residuals

    def step(grad, saved):
        h, r, z, n, gh_n = saved
        grad_new = grad * (1 - z) * (1 - n * n)  # through n = tanh(.)
        grad_update = grad * (h - n) * z * (1 - z)  # through z = sigmoid(.)
        grad_reset = grad_new * gh_n * r * (1 - r)  # through r = sigmoid(.)
        grad_gate_h = jnp.concatenate([grad_reset, grad_update, grad_new * r], axis=-1)  # (B, 3H)
        grad_gate_in = jnp.concatenate([grad_reset, grad_update, grad_new], axis=-1)  # (B, 3H)
        return grad * z + grad_gate_h @ w_hh, (grad_gate_in, grad_gate_h)

    _, (grad_gates_in, grad_gates_h) = jax.lax.scan(step, grad_h, (h_prev, r, z, n, gate_h_new), reverse=True)
    steps, batch, gates = grad_gates_h.shape
    grad_w_hh = grad_gates_h.reshape(steps * batch, gates).T @ h_prev.reshape(steps * batch, -1)  # (3H, H)
    return grad_w_hh, grad_gates_h.sum(axis=(0, 1)), grad_gates_in


_recurrence.defvjp(_recurrence_forward, _recurrence_backward)


def gru_last_state(params: Mapping[str, jax.Array], name: str, inputs: jax.Array) -> jax.Array:
    """The last hidden state ``(B, H)`` of GRU ``name`` (``scan_gru`` or ``driver_gru``) over ``inputs (B, T, n)``,
    from a zero state, with torch's gate equations."""
    return gru_recurrence(params, name, jnp.swapaxes(gru_input_gates(params, name, jnp.asarray(inputs)), 0, 1))


def decide(params: Mapping[str, jax.Array], config: GladConfig, scan_gates: jax.Array, driver: jax.Array,
           dropout_key: jax.Array | None = None) -> jax.Array:
    """The rest of the network: the scan GRU's input gates ``scan_gates (T, B, 3H_s)`` (time-major,
    :func:`gru_input_gates` of the scan features) and ``driver (B, T, 2) -> (B,)`` angular stick.

    ``dropout_key``: a :func:`jax.random.key` to train with dropout (one mask per dense layer); None: eval."""
    merged = jnp.concatenate([gru_recurrence(params, "scan_gru", scan_gates),
                              gru_last_state(params, "driver_gru", driver)], axis=-1)  # (B, H_s + H_d)
    keys = jax.random.split(dropout_key, len(config.dense)) if dropout_key is not None else None
    for i in range(len(config.dense)):
        merged = jax.nn.relu(merged @ params[f"head.{3 * i}.weight"].T + params[f"head.{3 * i}.bias"])
        if keys is not None and config.dropout > 0:
            keep = jax.random.bernoulli(keys[i], 1.0 - config.dropout, merged.shape)
            merged = jnp.where(keep, merged / (1.0 - config.dropout), 0.0)
    last = 3 * len(config.dense)
    return (merged @ params[f"head.{last}.weight"].T + params[f"head.{last}.bias"])[:, 0]


def forward(params: Mapping[str, jax.Array], config: GladConfig, scan: jax.Array, driver: jax.Array,
            dropout_key: jax.Array | None = None) -> jax.Array:
    """``scan (B, T, K)``, ``driver (B, T, 2) -> (B,)``: every window's frames convolved on their own."""
    b, t, k = scan.shape
    features = scan_features(params, config, jnp.asarray(scan).reshape(b * t, k)).reshape(b, t, -1)
    gates = jnp.swapaxes(gru_input_gates(params, "scan_gru", features), 0, 1)  # (T, B, 3H_s)
    return decide(params, config, gates, driver, dropout_key)


def forward_frames(params: Mapping[str, jax.Array], config: GladConfig, frames: jax.Array, windows: jax.Array,
                   driver: jax.Array, dropout_key: jax.Array | None = None) -> jax.Array:
    """The output for windows given as rows of distinct frames (as :meth:`GladNet.forward_frames`): each frame
    convolved, and its scan GRU input gates computed, once; equal to ``forward(frames[windows], driver)``.

    Args:
        frames: ``(U, K)`` the scans of the frames the windows use.
        windows: ``(B, T)`` integer rows of ``frames`` of each window (oldest first).
        driver: ``(B, T, 2)`` the driver's stick over each window.
        dropout_key: as in :func:`decide`.
    """
    gates = gru_input_gates(params, "scan_gru", scan_features(params, config, frames))  # (U, 3H_s)
    return decide(params, config, gates[jnp.asarray(windows).T], driver, dropout_key)  # (T, B, 3H_s) gathered


def batch_loss(params: Mapping[str, jax.Array], config: GladConfig, frames: jax.Array, windows: jax.Array,
               driver: jax.Array, target: jax.Array, weight: jax.Array, dropout_key: jax.Array | None = None
               ) -> jax.Array:
    """The training objective ``sum(w (p - y)^2) / sum(w)`` on a frame batch (rows of weight 0 count nothing,
    which is how a batch is padded to a fixed shape)."""
    prediction = forward_frames(params, config, frames, windows, driver, dropout_key)
    return jnp.sum(weight * (prediction - target) ** 2) / jnp.sum(weight)


class AdamState(NamedTuple):
    """Adam's state: steps taken and the two moments, shaped as the parameters."""

    step: jax.Array
    exp_avg: Params
    exp_avg_sq: Params


def adam_init(params: Mapping[str, jax.Array]) -> AdamState:
    """Adam's state before the first step."""
    zeros = {k: jnp.zeros_like(v) for k, v in params.items()}
    return AdamState(jnp.zeros((), jnp.int32), zeros, dict(zeros))


def adam_update(params: Mapping[str, jax.Array], grads: Mapping[str, jax.Array], state: AdamState, *,
                learning_rate: float, weight_decay: float = 0.0, betas: tuple[float, float] = (0.9, 0.999),
                eps: float = 1e-8) -> tuple[Params, AdamState]:
    """One step of torch's ``torch.optim.Adam`` (not AdamW): the gradient plus ``weight_decay * p``, the moments,
    and ``p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)``."""
    beta1, beta2 = betas
    step = state.step + 1
    t = step.astype(jnp.float32)
    correction1, correction2 = 1 - beta1 ** t, 1 - beta2 ** t
    new_params, exp_avg, exp_avg_sq = {}, {}, {}
    for name, p in params.items():
        g = grads[name] + weight_decay * p  # exactly the gradient at weight_decay = 0
        m = state.exp_avg[name] + (1 - beta1) * (g - state.exp_avg[name])  # torch's lerp
        v = beta2 * state.exp_avg_sq[name] + (1 - beta2) * g * g
        new_params[name] = p - (learning_rate / correction1) * m / (jnp.sqrt(v) / jnp.sqrt(correction2) + eps)
        exp_avg[name], exp_avg_sq[name] = m, v
    return new_params, AdamState(step, exp_avg, exp_avg_sq)


def to_numpy(params: Mapping[str, jax.Array]) -> dict[str, np.ndarray]:
    """Parameters as float32 numpy arrays (for ``model.npz``, torch, or the ONNX export)."""
    return {k: np.asarray(v, dtype=np.float32) for k, v in params.items()}
