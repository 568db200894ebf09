"""``gripforce data merge``: join the shards of one campaign into one dataset."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from gripforce.data.records import TrialRow
from gripforce.data.store import Dataset
from gripforce.errors import DatasetError

__all__ = ["merge_datasets", "first_trials"]


def merge_datasets(out: Path, shards: Sequence[Path], progress: Callable[[int], None] | None = None) -> int:
    """Copy every trial of ``shards`` into a new dataset at ``out``; returns the trial count.

    Refuses shards of different campaigns, image sizes, label rules, simulators or schema versions, and
    shards that share a grip configuration (overlapping shards). Nothing is written to ``out``
    until every shard has been checked.
    """
    if len(shards) < 1:
        raise DatasetError("data merge: name at least one shard")
    opened = [Dataset.open(s) for s in shards]
    try:
        first = opened[0].meta
        seen: dict[str, Path] = {}
        for ds in opened:
            m = ds.meta
            for what, a, b in (
                ("campaign", first.campaign.get("fingerprint"), m.campaign.get("fingerprint")),
                ("part files", first.campaign.get("part_files_sha256"), m.campaign.get("part_files_sha256")),
                ("image size", (first.image_width, first.image_height), (m.image_width, m.image_height)),
                ("label rule", first.labels, m.labels),
                ("twist's label rule", first.twist_labels, m.twist_labels),
                ("rig", first.rig, m.rig),
                ("sensors", first.sensors.model_dump(), m.sensors.model_dump()),
                ("simulator", first.rig_description.get("sim"), m.rig_description.get("sim")),
            ):
                if a != b:
                    shown = "its constants differ" if what == "simulator" else f"{b} vs {a}"
                    raise DatasetError(
                        f"data merge: {ds.root}: {what} differs from {opened[0].root}'s ({shown})"
                    )
            for key in ds.keys():
                if key in seen:
                    raise DatasetError(
                        f"data merge: {ds.root} and {seen[key]} both hold trial {key}: overlapping shards"
                    )
                seen[key] = ds.root
        with Dataset.create(out, first) as merged:
            for ds in opened:
                for row in ds.trials():
                    _copy(ds, merged, row)
                    if progress is not None:
                        progress(1)
            return len(merged)
    finally:
        for ds in opened:
            ds.close()


def first_trials(src: Path, out: Path, n: int) -> Path:
    """A new dataset at ``out`` of ``src``'s first ``n`` trials, copied as ``data merge`` copies."""
    with Dataset.open(src) as ds, Dataset.create(out, ds.meta) as dst:
        for row in ds.trials()[:n]:
            _copy(ds, dst, row)
    return out


def _copy(src: Dataset, dst: Dataset, row: TrialRow) -> None:
    dst.append_files(row.grip, row.outcome, src.read_files(row.id), row.splits, row.label_epsilon_n)
