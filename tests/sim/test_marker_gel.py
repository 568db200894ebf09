"""The simulated marker gel: the shear a pull puts on it, the dots the renderer draws, and what
the slip monitor's own tracker reads back from them."""

from __future__ import annotations

import numpy as np
import pytest

from gripforce.experiment.campaign import Campaign
from gripforce.experiment.open_rig import sim_world
from gripforce.monitor.markers import MarkerTracker, find_markers
from gripforce.rig.base import ForceModeLimits, GripPoseCommand
from gripforce.sim.contact import Contact
from gripforce.sim.devices import SimArm
from gripforce.sim.marker_gel import (
    MARKER_PITCH_MM,
    GelMotion,
    gel_motion,
    lattice_mm,
    marker_positions_mm,
)
from tests.conftest import gripping_sim_arm

MINI_FOV = (20.288, 15.216)


def test_the_stick_region_shrinks_as_the_load_nears_the_slip_force_then_the_part_slides():
    at = [gel_motion(0.1, f, 20.0, 50.0, False, False) for f in (0.0, 10.0, 19.0, 20.0)]
    assert [m.stick_share for m in at] == pytest.approx([1.0, 0.5 ** (1 / 3), 0.05 ** (1 / 3), 0.0])
    assert all(m.shear == 0.1 and m.slide == 0.0 for m in at)  # sticking: the whole travel is shear
    sliding = gel_motion(1.5, 8.0, 20.0, 50.0, True, False)
    assert sliding.shear == pytest.approx(8.0 / 50.0) and sliding.slide == pytest.approx(1.5 - 0.16)
    assert sliding.stick_share == 0.0


def _disc_contact(radius_mm: float = 4.0, grid=(160, 120)) -> Contact:
    w, h = grid
    wy = (np.arange(w) - (w - 1) / 2) * MINI_FOV[0] / w
    wz = -(np.arange(h) - (h - 1) / 2) * MINI_FOV[1] / h
    yy, zz = np.meshgrid(wy, wz)
    pen = np.clip(radius_mm**2 - yy**2 - zz**2, 0, None) * 0.01
    return Contact(0.1, pen, pen > 0, 1.0, (MINI_FOV[0] / w) * (MINI_FOV[1] / h))


def test_dots_in_the_stick_region_move_with_the_part_those_at_the_edge_lag_and_outside_fade():
    contact = _disc_contact()
    rest = lattice_mm(MINI_FOV)
    assert len(rest) == 8 * 6 and np.diff(np.unique(rest[:, 0])) == pytest.approx(MARKER_PITCH_MM)
    motion = GelMotion(False, 90.0, 0.2, 0.5, 0.0)  # along z (image up), half the contact sticks
    moved = marker_positions_mm(contact, motion, MINI_FOV, 2.0, mirrored=False) - rest
    r = np.hypot(*rest.T)
    assert np.allclose(moved[:, 0], 0.0)  # along the pull only
    centre = moved[np.argmin(r)]
    assert centre[1] == pytest.approx(-0.2)  # the part moves down the pad, the stick region with it
    annulus = moved[(r > 2.5) & (r < 4.0)][:, 1]
    assert np.all((annulus > -0.2) & (annulus < -0.1))
    far = moved[r > 8.0][:, 1]
    assert np.all((far > -0.05) & (far < 0.0))
    across = GelMotion(False, 0.0, 0.2, 1.0, 0.0)  # along +y: the right jaw's image is mirrored
    left = marker_positions_mm(contact, across, MINI_FOV, 2.0, mirrored=False) - rest
    right = marker_positions_mm(contact, across, MINI_FOV, 2.0, mirrored=True) - rest
    assert left[np.argmin(r), 0] == pytest.approx(-0.2) and right[np.argmin(r), 0] == pytest.approx(0.2)


@pytest.fixture(scope="module")
def gripped():
    """A simulated Mini with a marker gel, gripping a gear at 320 x 240."""
    return gripping_sim_arm((320, 240), "gelsight_mini", marker_gel=True)


def test_the_monitors_tracker_reads_the_rendered_dots_and_the_shear_the_model_put_on_them(gripped):
    world, arm = gripped
    before = world.stream_frames((320, 240))
    grey = [f.astype(np.float32).mean(axis=2) for f in before]
    trackers = [MarkerTracker(g) for g in grey]
    assert [len(t.reference) for t in trackers] == [48, 48]
    assert trackers[0].spacing_px == pytest.approx(MARKER_PITCH_MM / 0.0634, abs=0.5)
    for _ in range(150):  # 0.3 s of the staircase: well below the slip force, sticking
        arm.force_mode([0, 0, 6.0, 0, 0, 0], ForceModeLimits())
        arm.wait_cycle()
    motion = world.motion()
    assert motion.shear > 0.02 and 0 < motion.stick_share < 1 and motion.slide == 0.0
    after = world.stream_frames((320, 240))
    for side, tracker, frame in zip(("left", "right"), trackers, after, strict=True):
        seen = tracker.update(frame.astype(np.float32).mean(axis=2))
        model = marker_positions_mm(
            world.grip.contacts[side], motion, MINI_FOV, world.cfg.gel.thickness_mm, side == "right"
        ) - lattice_mm(MINI_FOV)
        expected = model * np.array([1, -1]) / 0.0634  # mm (wy, wz up) to px (x, y down)
        order = np.lexsort((tracker.reference[:, 0], np.round(tracker.reference[:, 1] / 20)))
        rest = lattice_mm(MINI_FOV)
        mine = np.lexsort((rest[:, 0], np.round(-rest[:, 1] / (20 * 0.0634))))
        assert np.abs(seen[order] - expected[mine]).max() < 0.35  # px
        assert np.abs(seen[order][:, 1]).max() > 1.0  # and it did move


def test_without_a_marker_gel_no_dots_and_recording_a_stream_changes_no_force(gripped):
    world, _ = gripped
    campaign = Campaign.model_validate(
        {"rig": {"kind": "simulated", "sensor": "gelsight_mini"}, "parts": [{"name": "gear"}]}
    )
    plain = sim_world(campaign)
    g = campaign.plan()[0].grip
    forces = []
    for stream in (False, True):
        arm = SimArm(plain)
        arm.connect()
        arm.move_to(GripPoseCommand(g.part, g.face, g.y_mm, g.z_mm, g.theta_deg))
        plain.do_grip(g.grip_force_n)
        image = plain.frame("left")  # the grip's image, as the runner reads it before every pull
        assert len(find_markers(image.astype(np.float32).mean(axis=2))) < 6
        read = []
        for k in range(200):
            arm.force_mode([0, 0, 2.0 + k * 0.05, 0, 0, 0], ForceModeLimits())
            arm.wait_cycle()
            read.append(arm.tcp_wrench()[2])
            if stream and k % 20 == 0:
                plain.stream_frames((80, 60))
        forces.append(read)
    assert forces[0] == forces[1]
