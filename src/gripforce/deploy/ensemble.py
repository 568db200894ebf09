"""The fold models as one graph: raw resized uint8 pairs in, every member's normalised
prediction out, with the training normalisation inside (so PyTorch and ONNX agree exactly on
what they are given)."""

from __future__ import annotations

import torch
import torch.nn as nn

from gripforce.data.preprocess import PreprocessSpec

__all__ = ["Ensemble"]


class Ensemble(nn.Module):
    def __init__(self, members: list[nn.Module], spec: PreprocessSpec) -> None:
        super().__init__()
        self.members = nn.ModuleList(members)
        self.register_buffer("mean", torch.tensor(spec.mean, dtype=torch.float32).view(1, 1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(spec.std, dtype=torch.float32).view(1, 1, 3, 1, 1))

    def forward(self, pairs: torch.Tensor, theta_deg: torch.Tensor, grip_force_n: torch.Tensor,
                lateral: torch.Tensor) -> torch.Tensor:
        # pairs (B, 2, h, w, 3) uint8, theta_deg (B,), grip_force_n (B,), lateral (B,) 1 for a lateral grip
        # -> (B, members) in [0, 1]; a member ignores the grip parameters it does not take
        x = pairs.permute(0, 1, 4, 2, 3).to(torch.float32) / 255.0
        x = (x - self.mean) / self.std
        return torch.stack([m(x, theta_deg, grip_force_n, lateral) for m in self.members], dim=1)
