"""The public GelSight Mini slip set (amitparag/Incipient-Slip-Detection, BSD-2-Clause), read in place.

Layout (``docs/franka-servo/datasets/base_data/`` of that repository)::

    base_data_for_training/<object>/exp_num_<k>/camera_0.avi, camera_2.avi[, slip.txt]
    base_data_for_validation/<object>/exp_num_<k>/...

Two GelSight Mini videos a trial (one a jaw, 320 x 240 at 25 fps, a marker gel), a Franka
grasping, lifting and shaking a daily object; a trial with a ``slip.txt`` slipped, the others
were shaken without slipping ("wiggle"). The validation trials' 8 objects are none of the
training's 29. Nothing here downloads it: ``--data`` names a local copy.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from gripforce.errors import GripforceError

__all__ = ["SlipTrial", "Split", "find_trials", "SPLIT_FOLDERS"]

Split = Literal["training", "validation"]
SPLIT_FOLDERS: dict[str, str] = {
    "training": "base_data_for_training",
    "validation": "base_data_for_validation",
}
CAMERAS = ("camera_0.avi", "camera_2.avi")


@dataclass(frozen=True)
class SlipTrial:
    """One trial: its object, its folder, whether it slipped, its two jaws' videos."""

    split: str
    object: str
    name: str
    slipped: bool
    videos: tuple[Path, Path]

    @property
    def key(self) -> str:
        return f"{self.object}/{self.name}"


def _base(root: Path) -> Path:
    for candidate in (root, root / "base_data", root / "docs/franka-servo/datasets/base_data"):
        if (candidate / SPLIT_FOLDERS["validation"]).is_dir():
            return candidate
    raise GripforceError(
        f"{root}: not a copy of the slip set: no {SPLIT_FOLDERS['validation']}/ in it, in base_data/ or in "
        "docs/franka-servo/datasets/base_data/ (take it from github.com/amitparag/Incipient-Slip-Detection)"
    )


def find_trials(root: Path, split: Split) -> list[SlipTrial]:
    """Every trial of ``split`` under ``root`` (the repository, ``base_data`` or its parent),
    in a stable order (object, then trial number)."""
    folder = _base(root) / SPLIT_FOLDERS[split]
    if not folder.is_dir():
        raise GripforceError(f"{folder}: missing: the slip set's {split} trials are not in this copy")
    trials = []
    for obj in sorted(p for p in folder.iterdir() if p.is_dir()):
        for trial in sorted((p for p in obj.iterdir() if p.is_dir()), key=_number):
            videos = tuple(trial / c for c in CAMERAS)
            missing = [v.name for v in videos if not v.is_file()]
            if missing:
                raise GripforceError(
                    f"{trial}: no {', '.join(missing)}: a trial holds {' and '.join(CAMERAS)}"
                )
            trials.append(
                SlipTrial(split, obj.name, trial.name, (trial / "slip.txt").exists(), (videos[0], videos[1]))
            )
    if not trials:
        raise GripforceError(f"{folder}: holds no trial folders (<object>/exp_num_<k>/)")
    return trials


def _number(path: Path) -> tuple[int, str]:
    tail = path.name.rsplit("_", 1)[-1]
    return (int(tail), path.name) if tail.isdigit() else (10**9, path.name)
