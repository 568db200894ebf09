"""Where each pixel sits on the pad, as input channels (CoordConv: Liu et al. 2018, "An intriguing
failing of convolutional neural networks and the CoordConv solution").

A convolution answers the same wherever a pattern sits, and both trunks end in a map of one
cell at the demo's 64 x 48 (the ResNet-18 pools it globally; the SNN's decoder pools it down to
1 x 1), so neither can tell a contact at the pad's centre from the same contact 5 mm off it.
Along z and y that is right: a slide's capacity does not depend on where the contact is. A twist
about the closing axis is resisted by every cell in proportion to its distance from the axis
(docs/simulator.md, "The permitted wrench": D(0, 0, 1) = sum c_i |r_i|), so its capacity does.
These channels give the trunk the cell's place: y and z across the image, both in units of half
its width (so that r is round in pixels), z up, and r = sqrt(y^2 + z^2), the distance from the
pad's centre (the closing axis) that the twist's integrand weighs by.
"""

from __future__ import annotations

import torch
import torch.nn as nn

__all__ = ["COORD_CHANNELS", "CoordChannels"]

COORD_CHANNELS = 3
"""y, z and r: what :class:`CoordChannels` appends to each image."""


class CoordChannels(nn.Module):
    """Appends y, z and r to a batch of images of ``size`` (width, height):
    (N, C, H, W) -> (N, C + 3, H, W). The grid is a buffer that no checkpoint holds (it follows
    from the size), so a model's state dict has what it learned and nothing else."""

    def __init__(self, size: tuple[int, int]) -> None:
        super().__init__()
        w, h = size
        half = (w - 1) / 2 if w > 1 else 1.0
        y = (torch.arange(w, dtype=torch.float32) - (w - 1) / 2) / half
        z = ((h - 1) / 2 - torch.arange(h, dtype=torch.float32)) / half  # row 0 is the pad's top
        zz, yy = torch.meshgrid(z, y, indexing="ij")
        self.register_buffer("grid", torch.stack([yy, zz, torch.sqrt(yy**2 + zz**2)]), persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (N, C, H, W) -> (N, C + 3, H, W)
        if tuple(x.shape[-2:]) != tuple(self.grid.shape[-2:]):
            raise ValueError(
                f"images of {x.shape[-1]}x{x.shape[-2]} px: the model's coordinate channels are "
                f"{self.grid.shape[-1]}x{self.grid.shape[-2]} px (its input_size)"
            )
        return torch.cat([x, self.grid.expand(x.shape[0], -1, -1, -1)], dim=1)
