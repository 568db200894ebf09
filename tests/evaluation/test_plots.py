"""The evaluation's plots on what a campaign gives them."""

import warnings

import numpy as np
from PIL import Image

from gripforce.evaluation.plots import scatter


def _scatter(tmp_path, parts: int):
    rng = np.random.default_rng(0)
    names = [f"gen_gear_{k:02d}" for k in range(parts) for _ in range(5)]
    labels = rng.uniform(0.2, 0.9, len(names))
    labels[0] = 1.0  # one label at the cap: its own legend entry
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a legend that overflows makes tight_layout warn
        out = scatter(
            labels, labels + rng.normal(0, 0.05, len(names)), names, 35.0, "t", tmp_path / f"{parts}.png"
        )
    return Image.open(out)


def test_a_scatter_of_many_parts_puts_its_legend_beside_the_axes_without_overflowing(tmp_path):
    few, many = _scatter(tmp_path, 4), _scatter(tmp_path, 39)
    assert few.size[1] == many.size[1]
    assert many.size[0] > few.size[0] + 300  # columns of names beside the axes
    # the legend's columns fill the figure's right quarter: they are drawn, not cut off
    right = np.asarray(many.convert("L"))[:, -many.size[0] // 4 :]
    assert (right < 128).mean() > 0.005
