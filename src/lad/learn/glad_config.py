"""GLAD's architecture as a configuration, free of any learning library (the torch network in
:mod:`lad.learn.glad` and the JAX one both read it).

Example:
    >>> GladConfig().conv_filters
    (8, 16, 32)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lad.core.errors import ConfigError


@dataclass(frozen=True, kw_only=True)
class GladConfig:
    """GLAD's architecture.

    Args:
        conv_filters: filters of each convolution, first to last (more filters deeper).
        conv_kernels: kernel size of each convolution (odd: circular "same" padding), large first.
        pools: max-pool size (= stride) after each convolution; their product must reduce K to
            ``final_positions``.
        final_positions: positions left after the last pool (thesis: 4).
        scan_hidden: hidden units of the scan GRU.
        driver_hidden: hidden units of the driver GRU.
        dense: units of each dense layer after the merge.
        dropout: dropout probability after each dense layer.
    """

    conv_filters: tuple[int, ...] = (8, 16, 32)
    conv_kernels: tuple[int, ...] = (9, 5, 3)
    pools: tuple[int, ...] = (3, 3, 2)
    final_positions: int = 4
    scan_hidden: int = 32
    driver_hidden: int = 16
    dense: tuple[int, ...] = (64, 32)
    dropout: float = 0.2

    def __post_init__(self) -> None:
        object.__setattr__(self, "conv_filters", tuple(int(v) for v in self.conv_filters))
        object.__setattr__(self, "conv_kernels", tuple(int(v) for v in self.conv_kernels))
        object.__setattr__(self, "pools", tuple(int(v) for v in self.pools))
        object.__setattr__(self, "dense", tuple(int(v) for v in self.dense))
        n = len(self.conv_filters)
        if n == 0 or len(self.conv_kernels) != n or len(self.pools) != n:
            raise ConfigError("GladConfig", "conv_filters/conv_kernels/pools", (self.conv_filters, self.conv_kernels,
                              self.pools), "as many kernels and pools as filters, at least one of each")
        if any(k < 1 or k % 2 == 0 for k in self.conv_kernels):
            raise ConfigError("GladConfig", "conv_kernels", self.conv_kernels, "odd kernel sizes (circular padding)")
        if any(v < 1 for v in (*self.conv_filters, *self.pools, *self.dense)):
            raise ConfigError("GladConfig", "conv_filters/pools/dense", (self.conv_filters, self.pools, self.dense),
                              "positive sizes")
        for name in ("final_positions", "scan_hidden", "driver_hidden"):
            if getattr(self, name) < 1:
                raise ConfigError("GladConfig", name, getattr(self, name), "a positive size")
        if not 0.0 <= self.dropout < 1.0:
            raise ConfigError("GladConfig", "dropout", self.dropout, "a probability in [0, 1)")

    def check_channels(self, channels: int) -> None:
        """Raise :class:`ConfigError` unless the pools take ``channels`` (K) to ``final_positions``."""
        if channels % math.prod(self.pools) or channels // math.prod(self.pools) != self.final_positions:
            raise ConfigError("GladConfig", "pools", self.pools, f"pools whose product is K / final_positions = "
                              f"{channels} / {self.final_positions} (K = the dataset's scan channels)")


def param_shapes(config: GladConfig, channels: int) -> dict[str, tuple[int, ...]]:
    """Every parameter of GLAD by name, with its shape: the names and layout of the torch network's
    ``state_dict`` (:class:`lad.learn.glad.GladNet`), which every backend and the ONNX export share.

    Convolution weights are ``(filters, in, kernel)``; each GRU's gates are stacked as torch stacks them
    (reset, update, new) in ``weight_ih_l0 (3H, in)``, ``weight_hh_l0 (3H, H)`` and their biases; dense weights
    are ``(out, in)``.

    Example:
        >>> param_shapes(GladConfig(), 72)["scan_gru.weight_ih_l0"]
        (96, 128)
    """
    config.check_channels(channels)
    shapes: dict[str, tuple[int, ...]] = {}
    previous = 1
    for i, (filters, kernel) in enumerate(zip(config.conv_filters, config.conv_kernels, strict=True)):
        shapes[f"scan_conv.{3 * i}.conv.weight"] = (filters, previous, kernel)
        shapes[f"scan_conv.{3 * i}.conv.bias"] = (filters,)
        previous = filters
    for name, inputs, hidden in (("scan_gru", previous * config.final_positions, config.scan_hidden),
                                 ("driver_gru", 2, config.driver_hidden)):
        shapes.update({f"{name}.weight_ih_l0": (3 * hidden, inputs), f"{name}.weight_hh_l0": (3 * hidden, hidden),
                       f"{name}.bias_ih_l0": (3 * hidden,), f"{name}.bias_hh_l0": (3 * hidden,)})
    previous = config.scan_hidden + config.driver_hidden
    for i, units in enumerate((*config.dense, 1)):
        shapes[f"head.{3 * i}.weight"] = (units, previous)
        shapes[f"head.{3 * i}.bias"] = (units,)
        previous = units
    return shapes
