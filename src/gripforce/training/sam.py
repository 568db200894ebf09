"""One SAM step (Foret et al., ICLR 2021) with pytorch-optimizer's implementation.

The second forward pass runs at the perturbed weights; batch-norm running statistics must not
learn from it, so their momentum is zero during that pass.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn as nn
from pytorch_optimizer import SAM
from pytorch_optimizer.optimizer.utils import disable_running_stats, enable_running_stats

__all__ = ["make_optimizer", "training_step"]


def make_optimizer(
    model: nn.Module,
    lr: float,
    momentum: float,
    weight_decay: float,
    sam: bool,
    rho: float,
    kind: str = "sgd",
) -> torch.optim.Optimizer:
    """SGD with momentum (the paper's) or AdamW (``kind``), wrapped in SAM when ``sam``.
    AdamW's steps do not scale with the loss's size, which a correction over a baseline needs:
    its residuals, and so SGD's gradients, are a few hundredths of a label unit."""
    if kind == "adamw":
        base, args = torch.optim.AdamW, {"lr": lr, "weight_decay": weight_decay}
    elif kind == "sgd":
        base, args = torch.optim.SGD, {"lr": lr, "momentum": momentum, "weight_decay": weight_decay}
    else:
        raise ValueError(f"optimizer '{kind}': must be sgd or adamw")
    params = [p for p in model.parameters() if p.requires_grad]  # a frozen encoder stays as it is
    if sam:
        return SAM(params, base, rho=rho, **args)
    return base(params, **args)


def training_step(
    model: nn.Module,
    optimizer: torch.optim.Optimizer,
    loss_fn: Callable[[], torch.Tensor],
    clip_norm: float | None = None,
) -> float:
    """One optimisation step; ``loss_fn`` runs the forward pass and returns the loss. With
    ``clip_norm`` the gradient that updates the weights is clipped to that global L2 norm
    (under SAM: the one at the perturbed weights; SAM normalises its ascent step anyway)."""
    if isinstance(optimizer, SAM):
        enable_running_stats(model)
        loss = loss_fn()
        loss.backward()
        optimizer.first_step(zero_grad=True)
        disable_running_stats(model)  # the perturbed pass leaves BN statistics alone
        loss_fn().backward()
        _clip(model, clip_norm)
        optimizer.second_step(zero_grad=True)
        enable_running_stats(model)
        return float(loss.detach())
    optimizer.zero_grad()
    loss = loss_fn()
    loss.backward()
    _clip(model, clip_norm)
    optimizer.step()
    return float(loss.detach())


def _clip(model: nn.Module, clip_norm: float | None) -> None:
    if clip_norm is not None:
        torch.nn.utils.clip_grad_norm_(model.parameters(), clip_norm)
