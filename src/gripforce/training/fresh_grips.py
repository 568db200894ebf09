"""Fresh simulated grips of a dataset's training parts, rendered and never pulled: inputs a
teacher can label for a student (``gripforce distill --sim-grips N``), unseen by every member.

The campaign that recorded the dataset is rebuilt from the dataset's own record; the grips are
drawn at random from each training surface's pose grid and the campaign's grip forces, on a rig
of another seed (so each grip's noise is new) with the same sensor units (so the frames look as
the recorded ones do). Simulated datasets only: a real rig's grips cannot be made up.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gripforce.errors import GripforceError

__all__ = ["GripBatch", "campaign_of", "fresh_grips"]


@dataclass
class GripBatch:
    """Grips as a :class:`~gripforce.data.cache.PairCache` holds them (what ``predict_rows`` reads)."""

    pairs: np.ndarray
    """(n, 2, h, w, 3) uint8 at one input size."""
    theta: np.ndarray
    grip_force_n: np.ndarray
    lateral: np.ndarray


def campaign_of(meta: Any, data: Path) -> Any:
    """The simulated campaign that recorded ``data`` (its metadata ``meta``), its part files found.

    Raises:
        GripforceError: the dataset records no campaign, was recorded on a real rig, or its part
            files are not beside the built-in campaigns, the dataset or here.
    """
    from gripforce.experiment.campaign import Campaign

    record = meta.campaign.get("config") if isinstance(meta.campaign, dict) else None
    if not record:
        raise GripforceError(f"{data}: records no campaign: fresh grips are drawn from the campaign's parts")
    campaign = Campaign.model_validate(record)
    if campaign.rig.kind != "simulated":
        raise GripforceError(
            f"{data}: recorded on a real rig: fresh grips are simulated, from a simulated dataset"
        )
    import gripforce.campaigns as builtin

    # part files are named relative to the campaign's file; the built-in campaigns keep theirs beside them
    for folder in (Path(builtin.__file__).parent, data.parent, Path.cwd()):
        if all((folder / f).is_file() for f in campaign.rig.part_files):
            campaign.source = folder / "campaign.yaml"
            return campaign
    raise GripforceError(
        f"{data}: its campaign's part files ({', '.join(map(str, campaign.rig.part_files))}) are not beside "
        "the built-in campaigns, the dataset or here"
    )


def fresh_grips(
    data: Path,
    n: int,
    sizes: list[tuple[int, int]],
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> dict[tuple[int, int], GripBatch]:
    """``n`` fresh grips of ``data``'s training parts, at each of ``sizes`` (w, h)."""
    from gripforce.data.preprocess import resize_pair
    from gripforce.data.store import Dataset
    from gripforce.experiment.open_rig import sim_world
    from gripforce.rig.base import GripPoseCommand
    from gripforce.sim.contact import GripMissError

    with Dataset.open(data) as ds:
        meta = ds.meta
    campaign = campaign_of(meta, data)
    parts = campaign.resolved_parts()
    configs = []
    for part in parts.values():
        if part.role != "train":
            continue
        for face, poses in part.faces.items():
            ys, zs, ts = poses.grid()
            configs += [(part.name, face, y, z, t) for y in ys for z in zs for t in ts]
    if not configs:
        raise GripforceError(f"{data}: its campaign has no training part to draw fresh grips of")
    world = sim_world(campaign, campaign.rig.seed + 7919 * (seed + 1))  # new noise, the same units
    rng = np.random.default_rng(seed)
    grid_forces = np.asarray(campaign.grip.forces_n, float)
    out = {s: np.zeros((n, 2, s[1], s[0], 3), np.uint8) for s in sizes}
    theta, forces, lateral = np.zeros(n, np.float32), np.zeros(n, np.float32), np.zeros(n, bool)
    k, tries = 0, 0
    while k < n:
        tries += 1
        if tries > 20 * n:  # bounded: a campaign whose grips all miss ends here, not in a loop
            raise GripforceError(
                f"{data}: {tries - 1} grips drawn, only {k} held a contact; fresh grips stop"
            )
        part, face, y, z, t = configs[int(rng.integers(len(configs)))]
        force = float(rng.choice(grid_forces))
        world.move_to(GripPoseCommand(part, face, float(y), float(z), float(t)))
        try:
            world.do_grip(force)
        except GripMissError:  # a pose the pad bottoms out on, as a campaign's failed trial: draw again
            continue
        left, right = world.frame("left"), world.frame("right")
        for s in sizes:
            out[s][k] = resize_pair(left, right, s)
        theta[k], forces[k], lateral[k] = t, force, face == "lateral"
        world.release()
        k += 1
        if progress is not None:
            progress(k, n)
    return {s: GripBatch(out[s], theta, forces, lateral) for s in sizes}
