"""The paper's baseline (section "Baseline Model"): torchvision's ResNet-18 on each image with
shared weights, trained from scratch (no downloaded weights), its pooled 512 features per
image concatenated, then the SNN's decoder-interpreter.

    pair (B, 2, 3, H, W) -> trunk per image (2B, 512) -> concat (B, 1024) -> interpreter (B,)
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn as nn
from torchvision.models import resnet18

from gripforce.models.layers import Interpreter
from gripforce.models.registry import register_model

__all__ = ["ResNet18Pair"]


@register_model("resnet18")
class ResNet18Pair(nn.Module):
    def __init__(
        self,
        input_size: tuple[int, int] = (160, 120),
        theta: bool = False,
        grip_force: bool = False,
        prior: Literal["none", "fg_line", "configuration"] = "none",
        dense: tuple[int, ...] = (512, 256, 128, 64),
        dropout: float = 0.5,
        outputs: int = 1,
        output: int | None = None,
    ) -> None:
        super().__init__()
        self.input_size = tuple(input_size)
        trunk = resnet18(weights=None)
        trunk.fc = nn.Identity()  # keep the global-average-pooled 512 features
        self.trunk = trunk
        self.interpreter = Interpreter(
            2 * 512, tuple(dense), dropout, theta, grip_force, prior, outputs, output
        )

    def forward(
        self,
        pair: torch.Tensor,
        theta_deg: torch.Tensor | None = None,
        grip_force_n: torch.Tensor | None = None,
        lateral: torch.Tensor | None = None,
    ) -> torch.Tensor:
        b = pair.shape[0]
        feats = self.trunk(pair.flatten(0, 1)).view(b, 2 * 512)
        return self.interpreter(feats, theta_deg, grip_force_n, lateral)
