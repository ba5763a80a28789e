"""GLAD, the thesis' final network (§5.3.3, fig. 5.6), in PyTorch.

Two paths read a window of the last ``T`` frames (2 s at 10 Hz):

* **scan**: each frame's reduced scan ``(K,)`` goes through pairs of 1-D convolution (ReLU) and max-pooling —
  a large first kernel for coarse features (door openings, corners, long walls), then smaller kernels with
  more filters — down to ``final_positions`` (4) positions, flattened; the per-frame features go through a GRU.
  The scan covers 360°, so the convolutions pad circularly: channel 0 (straight ahead) neighbours channel K-1.
* **driver**: the driver's ``[linear, angular]`` stick through a separate GRU.

The last hidden states of both GRUs are concatenated and go through interleaved dense (ReLU) and dropout
layers to one output, the assistant's angular stick. Every hyperparameter is a field of :class:`GladConfig`.

Example:
    >>> import torch
    >>> net = GladNet(GladConfig(), channels=72)
    >>> net(torch.zeros(5, 20, 72), torch.zeros(5, 20, 2)).shape
    torch.Size([5])
"""

from __future__ import annotations

import torch
from torch import nn

from lad.learn.glad_config import GladConfig


class CircularConv1d(nn.Module):
    """A "same" 1-D convolution whose padding wraps around (a 360° scan has no ends).

    The padding is two slices and a concatenation, which export to ONNX as plain ``Slice``/``Concat``.
    """

    def __init__(self, in_channels: int, out_channels: int, kernel: int):
        super().__init__()
        self.pad = kernel // 2
        self.conv = nn.Conv1d(in_channels, out_channels, kernel)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (N, C, K) -> (N, C', K)
        if self.pad:
            x = torch.cat([x[..., -self.pad:], x, x[..., :self.pad]], dim=-1)
        return self.conv(x)


class GladNet(nn.Module):
    """The network; ``forward(scan (B, T, K), driver (B, T, 2)) -> (B,)`` angular stick."""

    def __init__(self, config: GladConfig, *, channels: int):
        super().__init__()
        config.check_channels(channels)
        self.config, self.channels = config, channels
        layers: list[nn.Module] = []
        previous = 1
        for filters, kernel, pool in zip(config.conv_filters, config.conv_kernels, config.pools, strict=True):
            layers += [CircularConv1d(previous, filters, kernel), nn.ReLU(), nn.MaxPool1d(pool)]
            previous = filters
        self.scan_conv = nn.Sequential(*layers)
        self.scan_gru = nn.GRU(previous * config.final_positions, config.scan_hidden, batch_first=True)
        self.driver_gru = nn.GRU(2, config.driver_hidden, batch_first=True)
        head: list[nn.Module] = []
        previous = config.scan_hidden + config.driver_hidden
        for units in config.dense:
            head += [nn.Linear(previous, units), nn.ReLU(), nn.Dropout(config.dropout)]
            previous = units
        head.append(nn.Linear(previous, 1))
        self.head = nn.Sequential(*head)

    def scan_features(self, frames: torch.Tensor) -> torch.Tensor:
        """The scan path's per-frame features: ``frames (N, K) -> (N, C L)`` (C filters at L final positions)."""
        return self.scan_conv(frames[:, None, :]).flatten(1)

    def decide(self, features: torch.Tensor, driver: torch.Tensor) -> torch.Tensor:
        """The rest of the network: ``features (B, T, C L)``, ``driver (B, T, 2) -> (B,)`` angular stick."""
        _, scan_state = self.scan_gru(features)  # (1, B, H_s)
        _, driver_state = self.driver_gru(driver)  # (1, B, H_d)
        merged = torch.cat([scan_state[0], driver_state[0]], dim=-1)  # (B, H_s + H_d)
        return self.head(merged)[:, 0]

    def forward(self, scan: torch.Tensor, driver: torch.Tensor) -> torch.Tensor:
        B, T, K = scan.shape
        return self.decide(self.scan_features(scan.reshape(B * T, K)).reshape(B, T, -1), driver)

    def forward_frames(self, frames: torch.Tensor, windows: torch.Tensor, driver: torch.Tensor) -> torch.Tensor:
        """The output for windows given as rows of distinct frames: each frame is convolved once, however many
        windows hold it, and autograd sums its gradient over them; equal to ``forward(frames[windows], driver)``.

        Args:
            frames: ``(U, K)`` the scans of the frames the windows use.
            windows: ``(B, T)`` int64 rows of ``frames`` of each window (oldest first).
            driver: ``(B, T, 2)`` the driver's stick over each window.

        Returns:
            ``(B,)`` the angular stick of each window.
        """
        return self.decide(self.scan_features(frames)[windows], driver)
