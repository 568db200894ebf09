"""Photometric depth (gripforce.photometric): the Poisson integration, the calibration on ball
presses of a synthetic sensor whose colour is a known function of the slope, and the refusals."""

import numpy as np
import pytest

from gripforce.errors import GripforceError
from gripforce.photometric import (
    CONTACT_MM,
    BallPress,
    DepthModel,
    fit_depth_model,
    integrate_slopes,
    jaw_map,
    press_errors,
)

W, H = 64, 48
MM = 0.3  # mm per px: a 19.2 x 14.4 mm gel
BALL_MM = 4.0
LIGHTS = np.deg2rad([90.0, 210.0, 330.0])  # three lights around the gel, as GelSight's R, G, B


def _synthetic_frame(depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A frame and its background of a sensor whose colour change per channel is a smooth,
    saturating function of the slope towards that channel's light, brighter towards the right."""
    gy, gx = np.gradient(depth, MM)
    background = np.full((H, W, 3), 110.0)
    ramp = 1.0 + 0.3 * (np.arange(W) / W)[None, :]
    diff = (
        np.stack([np.tanh(np.cos(a) * gx + np.sin(a) * gy) for a in LIGHTS], axis=-1) * 80.0 * ramp[..., None]
    )
    return np.clip(np.rint(background + diff), 0, 255).astype(np.uint8), background.astype(np.uint8)


def _press(centre: tuple[float, float], radius_px: float) -> BallPress:
    blank = np.zeros((H, W, 3), np.uint8)
    shape = BallPress(blank, blank, centre, radius_px, BALL_MM, MM)
    frame, background = _synthetic_frame(shape.depth_mm())
    return BallPress(frame, background, centre, radius_px, BALL_MM, MM)


def test_integration_gives_back_a_bump_from_its_slopes():
    yy, xx = np.mgrid[:H, :W] * MM
    bump = 0.8 * np.exp(-((xx - 9.0) ** 2 + (yy - 7.0) ** 2) / (2 * 1.5**2))
    gy, gx = np.gradient(bump, MM)
    depth = integrate_slopes(gx, gy, MM)
    assert depth[0].max() == depth[-1].max() == depth[:, 0].max() == depth[:, -1].max() == 0.0
    assert abs(depth.max() / bump.max() - 1) < 0.02
    assert np.abs(depth - bump).max() < 0.03


def test_a_calibrated_model_gives_back_a_press_it_never_saw():
    train = [_press((20.0 + 8 * k, 18.0 + 3 * (k % 3)), 5.0 + 1.0 * k) for k in range(5)]
    model = fit_depth_model(train, "synthetic", epochs=60)
    held = _press((34.0, 26.0), 7.5)
    (err,) = press_errors(model, [held])
    assert abs(err.depth_ratio - 1) < 0.15
    assert abs(err.cap_ratio - 1) < 0.15
    # and where nothing touches, nothing is reconstructed
    flat = model.depth(held.background, held.background)
    assert np.abs(flat).max() < 0.05


def test_a_model_is_saved_and_read_back_and_refuses_a_frame_of_another_size(tmp_path):
    model = fit_depth_model([_press((30.0, 24.0), 6.0)], "synthetic", epochs=2)
    again = DepthModel.load(model.save(tmp_path / "depth.npz"))
    press = _press((28.0, 20.0), 6.5)
    assert again.sensor == "synthetic" and again.size == (W, H)
    np.testing.assert_array_equal(
        again.depth(press.frame, press.background), model.depth(press.frame, press.background)
    )
    with pytest.raises(GripforceError, match=r"synthetic at 64x48: the frame is \(96, 128, 3\)"):
        model.depth(np.zeros((96, 128, 3), np.uint8), press.background)
    (tmp_path / "other.npz").write_bytes(b"not an archive")
    with pytest.raises(GripforceError, match="other.npz: not a gripforce depth model"):
        DepthModel.load(tmp_path / "other.npz")


def test_presses_that_cannot_be_refused_by_name():
    blank = np.zeros((H, W, 3), np.uint8)
    with pytest.raises(
        GripforceError, match="contact radius 4.500 mm must be > 0 and at most the ball's radius"
    ):
        BallPress(blank, blank, (30.0, 20.0), 15.0, BALL_MM, MM)
    with pytest.raises(GripforceError, match="must be one"):
        BallPress(blank, blank[:, :10], (30.0, 20.0), 5.0, BALL_MM, MM)
    with pytest.raises(GripforceError, match="no ball presses"):
        fit_depth_model([], "synthetic")
    with pytest.raises(GripforceError, match="at least 3 x 3"):
        integrate_slopes(np.zeros((2, 5)), np.zeros((2, 5)), MM)


def test_a_jaw_map_keeps_only_the_depth_beyond_the_contact_cut():
    depth = np.array([[0.0, CONTACT_MM / 2, 0.3], [-0.01, 0.05, 0.0]])
    m = jaw_map(depth, (2.0, 1.0), mirrored=True)
    np.testing.assert_array_equal(m.penetration_mm, [[0.0, 0.0, 0.3], [0.0, 0.05, 0.0]])
    assert m.mirrored


def test_the_shipped_packs_presses_at_a_frame_size():
    from gripforce.sensors import SENSORS
    from gripforce.sim.validate import ball_presses, load_presses

    pack = load_presses(SENSORS["gelsight_r15"])
    (press,) = ball_presses(SENSORS["gelsight_r15"], (128, 96), "real", frames=[3])
    assert press.frame.shape == press.background.shape == (96, 128, 3)
    assert press.radius_px == pytest.approx(pack.radii_px[3] / 5)
    assert press.centre_px == pytest.approx(tuple(pack.centres_px[3] / 5))
    # the pack's frames are BGR; a press's are RGB
    assert press.background[..., 0].mean() == pytest.approx(pack.background[..., 2].mean(), abs=0.5)
    with pytest.raises(GripforceError, match="source 'real'"):
        ball_presses(SENSORS["gelsight_r15"], (128, 96), "simulated", pack_path=pack.sensor.calibration_dir())


def test_depth_from_the_command_line(tmp_path):
    from gripforce.cli import main
    from gripforce.data.images import encode_png

    model = tmp_path / "depth.npz"
    assert main(["depth", "calibrate", "--out", str(model), "--size", "64x48", "--epochs", "3"]) == 0
    press = _press((30.0, 24.0), 6.0)
    (tmp_path / "f.png").write_bytes(encode_png(press.frame))
    (tmp_path / "b.png").write_bytes(encode_png(press.background))
    args = [
        "depth",
        "map",
        "--model",
        str(model),
        "--frame",
        str(tmp_path / "f.png"),
        "--out",
        str(tmp_path / "d.png"),
    ]
    assert main([*args, "--background", str(tmp_path / "b.png")]) == 0
    assert np.load(tmp_path / "d.npy").shape == (48, 64) and (tmp_path / "d.png").stat().st_size > 0
    (tmp_path / "small.png").write_bytes(encode_png(press.frame[:24, :32]))
    assert main([*args, "--background", str(tmp_path / "small.png")]) == 1  # names the size, no traceback
