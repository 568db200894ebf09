"""The pixels' place on the pad as input channels (gripforce.models.coords)."""

import numpy as np
import pytest
import torch

from gripforce.models import create_model
from gripforce.models.coords import CoordChannels


def test_the_channels_place_each_pixel_on_the_pad():
    coords = CoordChannels((5, 3))
    out = coords(torch.zeros(2, 3, 3, 5))
    assert out.shape == (2, 6, 3, 5) and torch.equal(out[:, :3], torch.zeros(2, 3, 3, 5))
    y, z, r = out[0, 3], out[0, 4], out[0, 5]
    assert y[1].tolist() == [-1.0, -0.5, 0.0, 0.5, 1.0]  # to the image's right, in half-widths
    assert z[:, 0].tolist() == [0.5, 0.0, -0.5]  # up: row 0 is the pad's top, same unit as y
    assert r[1, 2] == 0.0 and torch.allclose(r, torch.hypot(y, z))  # the pad's centre, the closing axis
    assert not coords.state_dict()  # follows from the size: no checkpoint holds it


def test_an_image_of_another_size_is_refused_by_both_sizes():
    with pytest.raises(ValueError, match=r"images of 32x24 px: the model's coordinate channels are 64x48 px"):
        CoordChannels((64, 48))(torch.zeros(1, 3, 24, 32))


@pytest.mark.parametrize(
    "name, stem, trunk", [("resnet18", "trunk.conv1", "trunk"), ("snn_narrow", "encoder.0", "encoder")]
)
def test_a_model_with_coords_feeds_them_to_its_stem(name, stem, trunk):
    """The stem takes the three channels more, the state dict holds no grid, and the trunk's
    features change when the stem's weights on the coordinates are taken away."""
    torch.manual_seed(0)
    model = create_model(name, input_size=(64, 48), coords=True).eval()
    conv = model.get_submodule(stem)
    assert conv.in_channels == 6
    assert not any("grid" in k for k in model.state_dict())
    seen: list[torch.Tensor] = []
    model.get_submodule(trunk).register_forward_hook(lambda m, i, out: seen.append(out.detach().clone()))
    pair = torch.zeros(2, 2, 3, 48, 64)
    pair[:, :, :, 20:28, 28:36] = 1.0  # a patch at the pad's centre
    with torch.no_grad():
        model(pair)
        conv.weight[:, 3:] = 0.0  # blind to the coordinates
        model(pair)
    assert (seen[0] - seen[1]).abs().max() > 1e-3


def _fit_distance(coords: bool, steps: int = 150) -> float:
    """Fit a small SNN to a patch's distance from the pad's centre (the twist's lever), on 64
    images of one patch at random places; the mean squared error on 32 others."""
    g = torch.Generator().manual_seed(1)
    n, h, w = 96, 24, 32
    pos = torch.stack(
        [torch.randint(2, w - 6, (n,), generator=g), torch.randint(2, h - 6, (n,), generator=g)], 1
    )
    images = torch.zeros(n, 2, 3, h, w)
    for i, (x, y) in enumerate(pos.tolist()):
        images[i, :, :, y : y + 4, x : x + 4] = 1.0
    centre = torch.tensor([(w - 1) / 2 - 1.5, (h - 1) / 2 - 1.5])
    target = torch.linalg.norm(pos - centre, dim=1) / 20.0  # within (0, 1)
    torch.manual_seed(0)
    args = {"stem": 8, "encoder": [16, 16, 16], "decoder": [16, 8, 8, 8], "dense": [32, 16], "dropout": 0.0}
    model = create_model("snn", input_size=(w, h), coords=coords, **args)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    for _ in range(steps):
        opt.zero_grad()
        loss = torch.mean((model(images[:64]) - target[:64]) ** 2)
        loss.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        return float(torch.mean((model(images[64:]) - target[64:]) ** 2))


@pytest.mark.slow
def test_with_coords_a_network_learns_where_a_contact_sits():
    """The trunk ends in one cell at this size: without the channels it can tell where a patch is
    only from the zero padding at the border (and does, to about a pixel: 0.0028 here); with them
    it reads the distance better (0.0017)."""
    with_coords, without = _fit_distance(True), _fit_distance(False)
    assert with_coords < 0.8 * without, (with_coords, without)


def test_a_run_with_coords_exports_and_serves_the_same_answers(learn_data, tmp_path):
    from gripforce.data import Dataset
    from gripforce.deploy.export import export_onnx
    from gripforce.deploy.predictor import Predictor
    from gripforce.training.config import TrainConfig
    from gripforce.training.run import train_run
    from tests.conftest import TINY_RUN

    cfg = {**TINY_RUN, "model_args": {**TINY_RUN["model_args"], "coords": True}}
    run = tmp_path / "coords"
    train_run(learn_data, TrainConfig(**cfg), run)
    with Dataset.open(learn_data) as ds:
        frames = ds.images(ds.trials(split="validation")[0].id)
    a = Predictor.load(run, "torch").predict(*frames)
    _, diff = export_onnx(run)
    b = Predictor.load(run, "onnx").predict(*frames)
    assert diff <= 1e-5 and b.backend == "onnx"
    assert np.allclose(np.array(a.members_n) / 35, np.array(b.members_n) / 35, atol=1e-5)
