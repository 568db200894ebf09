"""The Stability Neural Network (paper, section "Stability Neural Network (SNN) Design").

Read top to bottom; shapes for a batch B of image pairs at H x W, default widths:

    pair      (B, 2, 3, H, W)
    encoder   per image, shared weights:
              conv3x3 3->64, maxpool 2/2, ReLU, BN              (B, 64, H/2, W/2)
              block 128, maxpool, ReLU, BN                      (B, 128, H/4, W/4)
              block 256, maxpool, ReLU, BN                      (B, 256, H/8, W/8)
              block 512                                         (B, 512, H/8, W/8)
    concat    left and right in the filter dimension            (B, 1024, H/8, W/8)
    decoder   block 256, BN, maxpool, ReLU, block 128, BN, maxpool, ReLU,
              block 64, BN, maxpool, ReLU, block 32             (B, 32, ~H/64, ~W/64)
    flatten                                                     (B, 32 * h * w)
    interpreter dense 512, 256, (dropout), 128, 64, (dropout), 1, sigmoid    (B,)

Choices where the paper is silent: all kernels 3x3 with padding 1; the stem has 64 filters (so
the first block's zero padding doubles its channels); pooling sits *between* the decoder's
blocks (three times), with ``ceil_mode`` so small inputs never pool to nothing; the flatten
size follows from the input size, found by a dry run at construction (it is a constructor
argument, stored in every checkpoint).
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn as nn

from gripforce.models.layers import Interpreter, ResNetBlock
from gripforce.models.registry import register_model

__all__ = ["StabilityNet", "snn_narrow"]


def _pool_relu_bn(channels: int) -> list[nn.Module]:
    return [nn.MaxPool2d(2, 2, ceil_mode=True), nn.ReLU(), nn.BatchNorm2d(channels)]


@register_model("snn")
class StabilityNet(nn.Module):
    def __init__(
        self,
        input_size: tuple[int, int] = (160, 120),
        theta: bool = False,
        grip_force: bool = False,
        prior: Literal["none", "fg_line", "configuration"] = "none",
        stem: int = 64,
        encoder: tuple[int, ...] = (128, 256, 512),
        decoder: tuple[int, ...] = (256, 128, 64, 32),
        dense: tuple[int, ...] = (512, 256, 128, 64),
        dropout: float = 0.5,
        outputs: int = 1,
        output: int | None = None,
    ) -> None:
        """``input_size`` is (width, height) of each image."""
        super().__init__()
        self.input_size = tuple(input_size)
        enc: list[nn.Module] = [nn.Conv2d(3, stem, 3, padding=1), *_pool_relu_bn(stem)]
        width = stem
        for i, c in enumerate(encoder):
            enc.append(ResNetBlock(width, c))
            width = c
            if i < len(encoder) - 1:
                enc += _pool_relu_bn(c)
        self.encoder = nn.Sequential(*enc)
        dec: list[nn.Module] = []
        width *= 2  # the two encodings, concatenated
        for i, c in enumerate(decoder):
            dec.append(ResNetBlock(width, c))
            width = c
            if i < len(decoder) - 1:
                dec += [nn.BatchNorm2d(c), nn.MaxPool2d(2, 2, ceil_mode=True), nn.ReLU()]
        self.decoder = nn.Sequential(*dec)
        with torch.no_grad():  # dry run for the flatten size (eval: batch norm takes a batch of 1)
            w, h = self.input_size
            self.eval()
            flat = self._features(torch.zeros(1, 2, 3, h, w)).shape[1]
            self.train()
        self.interpreter = Interpreter(flat, tuple(dense), dropout, theta, grip_force, prior, outputs, output)

    def _features(self, pair: torch.Tensor) -> torch.Tensor:
        b = pair.shape[0]
        both = self.encoder(pair.flatten(0, 1))  # (2B, C, h, w): one pass, shared weights
        left, right = both.view(b, 2, *both.shape[1:]).unbind(1)
        return self.decoder(torch.cat([left, right], dim=1)).flatten(1)

    def forward(
        self,
        pair: torch.Tensor,
        theta_deg: torch.Tensor | None = None,
        grip_force_n: torch.Tensor | None = None,
        lateral: torch.Tensor | None = None,
    ) -> torch.Tensor:
        return self.interpreter(self._features(pair), theta_deg, grip_force_n, lateral)


@register_model("snn_narrow")
def snn_narrow(
    input_size: tuple[int, int] = (160, 120),
    theta: bool = False,
    grip_force: bool = False,
    prior: Literal["none", "fg_line", "configuration"] = "none",
    dense: tuple[int, ...] = (512, 256, 128, 64),
    dropout: float = 0.5,
    outputs: int = 1,
    output: int | None = None,
) -> StabilityNet:
    """The demo's SNN: the paper's architecture with a quarter of its filters (16..128 instead of
    64..512) and its dense head; minutes per fold on a 2-core CPU at 64 x 48."""
    return StabilityNet(
        input_size,
        theta,
        grip_force,
        prior,
        stem=16,
        encoder=(32, 64, 128),
        decoder=(64, 32, 16, 16),
        dense=dense,
        dropout=dropout,
        outputs=outputs,
        output=output,
    )
