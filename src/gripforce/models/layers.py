"""Building blocks of the paper's networks."""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

from gripforce.baselines import design_columns

__all__ = ["PRIORS", "ResNetBlock", "Interpreter"]


class ResNetBlock(nn.Module):
    """The paper's ResNet block (section "ResNet Block").

    conv3x3 -> ReLU -> BN -> conv3x3, then the input is added (zero-padded in channels when it
    has fewer), then ReLU -> BN. When the block has *fewer* channels than its input (the
    decoder halves them), the paper's zero padding cannot apply and a 1x1 convolution projects
    the input instead (our choice; the paper is silent).
    """

    def __init__(self, in_channels: int, channels: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, channels, 3, padding=1)
        self.bn1 = nn.BatchNorm2d(channels)
        self.conv2 = nn.Conv2d(channels, channels, 3, padding=1)
        self.bn2 = nn.BatchNorm2d(channels)
        self.pad = channels - in_channels if channels >= in_channels else 0
        self.project = nn.Conv2d(in_channels, channels, 1, bias=False) if channels < in_channels else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, C_in, H, W) -> (B, C, H, W)
        y = self.conv2(self.bn1(F.relu(self.conv1(x))))
        if self.project is not None:
            skip = self.project(x)
        elif self.pad:
            skip = F.pad(x, (0, 0, 0, 0, 0, self.pad))  # zero channels appended
        else:
            skip = x
        return self.bn2(F.relu(y + skip))


PRIORS: tuple[str, ...] = ("none", "fg_line", "configuration")
"""What a model's output may correct: nothing, or one of the baselines the robot knows
without a sensor (:mod:`gripforce.baselines`)."""


class Interpreter(nn.Module):
    """The decoder-interpreter (section "Decoder - Interpreter"): dense layers of 512, 256,
    128 and 64 units with ReLU, dropout 0.5 after the 2nd and 4th, one sigmoid output.

    With ``theta`` the grip rotation (degrees / 90) joins the features before the first layer;
    with ``grip_force`` the commanded grip force F_G (N / 60) does. With a ``prior`` (a
    baseline's name, not "none") the output is a correction over that baseline fitted on the
    training trials (its coefficients in the ``prior`` buffer, set by the trainer, kept in the
    state dict): sigmoid(mlp + logit(baseline)), the last layer scaled down tenfold at the
    start, so an untrained model predicts close to the baseline and training has to earn its
    keep against it. The "configuration" prior needs theta and the surface (``lateral``) at
    prediction time, "fg_line" needs F_G.

    With ``outputs`` K > 1 it has K sigmoid outputs, one per capacity a run learns with one model
    (``TrainConfig.pull`` naming several directions), each with its own dense layers (a tower on
    the shared image features) and its own prior; the forward pass
    answers (B, K), or with ``output`` k only the k-th, (B,): the view of one capacity that a
    run's ``heads/<pull>`` folder serves (:mod:`gripforce.training.heads`).
    """

    def __init__(
        self,
        in_features: int,
        units: tuple[int, ...] = (512, 256, 128, 64),
        dropout: float = 0.5,
        theta: bool = False,
        grip_force: bool = False,
        prior: str = "none",
        outputs: int = 1,
        output: int | None = None,
    ) -> None:
        super().__init__()
        if prior not in PRIORS:
            raise ValueError(f"prior '{prior}': must be one of {', '.join(PRIORS)}")
        if outputs < 1 or (output is not None and not 0 <= output < outputs):
            raise ValueError(f"output {output} of {outputs} outputs: must lie in 0..{outputs - 1}")
        self.outputs, self.output = outputs, output
        self.theta, self.grip_force, self.prior_name = theta, grip_force, prior
        width = in_features + (1 if theta else 0) + (1 if grip_force else 0)
        # one output: the dense layers as every checkpoint before several holds them; K outputs: a
        # tower of them each (one shared stack under three heads fitted all three worse than a run
        # of one pull does: docs/campaign.md, "One model for every capacity")
        self.mlp = (
            self._tower(width, units, dropout, prior)
            if outputs == 1
            else nn.ModuleList(self._tower(width, units, dropout, prior) for _ in range(outputs))
        )
        if prior != "none":  # only then: checkpoints of models without it load as they were saved
            k = len(design_columns(prior, torch.zeros(1), torch.zeros(1), torch.zeros(1)))
            start = torch.cat([torch.tensor([0.5]), torch.zeros(k - 1)])  # normalised labels
            # (k,) for one output, as every checkpoint before several; (K, k) for K, a row each
            self.register_buffer("prior", start if outputs == 1 else start.repeat(outputs, 1))

    @staticmethod
    def _tower(width: int, units: tuple[int, ...], dropout: float, prior: str) -> nn.Sequential:
        layers: list[nn.Module] = []
        for i, n in enumerate(units):
            layers += [nn.Linear(width, n), nn.ReLU()]
            if i % 2 == 1:
                layers.append(nn.Dropout(dropout))
            width = n
        head = nn.Linear(width, 1)
        if (
            prior != "none"
        ):  # start near the baseline, with gradients flowing (an all-zero head would block them)
            with torch.no_grad():
                head.weight.mul_(0.1)
                head.bias.zero_()
        layers.append(head)
        return nn.Sequential(*layers)

    @property
    def needs_theta(self) -> bool:
        return self.theta or self.prior_name == "configuration"

    @property
    def needs_grip_force(self) -> bool:
        return self.grip_force or self.prior_name != "none"

    @property
    def needs_surface(self) -> bool:
        return self.prior_name == "configuration"

    def forward(
        self,
        features: torch.Tensor,
        theta_deg: torch.Tensor | None = None,
        grip_force_n: torch.Tensor | None = None,
        lateral: torch.Tensor | None = None,
    ) -> torch.Tensor:
        # features (B, F), theta_deg (B,), grip_force_n (B,), lateral (B,) 1 for a lateral grip
        # -> (B,) in [0, 1]; (B, K) with K outputs and no ``output`` chosen
        for needed, given, name in (
            (self.needs_theta, theta_deg, "theta_deg"),
            (self.needs_grip_force, grip_force_n, "grip_force_n"),
            (self.needs_surface, lateral, "lateral"),
        ):
            if needed and given is None:
                raise ValueError(f"this model takes {name} as an input; pass it")
        if self.theta:
            features = torch.cat([features, (theta_deg.to(features.dtype) / 90.0)[:, None]], dim=1)
        if self.grip_force:
            features = torch.cat([features, (grip_force_n.to(features.dtype) / 60.0)[:, None]], dim=1)
        if isinstance(self.mlp, nn.ModuleList):  # K towers, or the one asked for
            towers = self.mlp if self.output is None else [self.mlp[self.output]]
            z = torch.cat([t(features) for t in towers], dim=1)  # (B, K), or (B, 1)
        else:
            z = self.mlp(features)  # (B, 1)
        if self.prior_name != "none":
            cols = design_columns(
                self.prior_name,
                grip_force_n.to(z.dtype),
                lateral.to(z.dtype) if lateral is not None else None,
                theta_deg.to(z.dtype) if theta_deg is not None else None,
            )
            prior = self.prior.to(z.dtype)  # (k,), or (K, k)
            design = torch.stack(cols, dim=1)  # (B, k)
            base = (design @ prior)[:, None] if prior.dim() == 1 else design @ prior.T  # (B, K)
            if self.output is not None:
                base = base[:, self.output : self.output + 1]
            base = base.clamp(0.01, 0.99)
            z = z + torch.log(base / (1.0 - base))
        return torch.sigmoid(z.squeeze(1) if z.shape[1] == 1 else z)
