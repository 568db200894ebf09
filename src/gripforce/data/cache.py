"""The image cache: every labelled trial's pair resized once to a model input size.

``DATASET/cache/pairs-<W>x<H>-<fingerprint>.npy`` holds uint8 (N, 2, H, W, 3) (memory-mapped
when read) and a JSON beside it the trial ids, labels, theta, part and splits in the same
order. It is rebuilt when the index changes (another fingerprint), and every use checks the
trials' files against the index first; it is written to a
temporary name and renamed, so an interrupted build leaves no half cache.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gripforce.baselines import GripFeatures
from gripforce.data.preprocess import resize_pair
from gripforce.data.records import TrialRow
from gripforce.data.relabel import check_labels as check_trial_labels
from gripforce.data.store import Dataset
from gripforce.errors import DatasetError
from gripforce.labels import LEVER_LABELS, LabelParams, TrialStatus, normalize, pull_lever
from gripforce.wrench import PullDirection

__all__ = [
    "PairCache",
    "build_cache",
    "build_heads_cache",
    "lever_labels",
    "target_rule",
    "trial_lever",
    "CACHE_VERSION",
]

CACHE_VERSION = 2
"""Bumped when the cache's per-row record changes (2: grip force and surface for the baselines)."""


@dataclass
class PairCache:
    """A built cache: the pairs and, per row, the trial's id, label, theta, part and splits."""

    pairs: np.ndarray
    ids: np.ndarray
    labels: np.ndarray
    theta: np.ndarray
    grip_force_n: np.ndarray
    lateral: np.ndarray
    """Whether the grip is on a lateral surface (else a face), per row."""
    parts: list[str]
    splits: list[list[str]]
    true_labels: np.ndarray
    """Normalised true slip force on the simulated rig, NaN elsewhere."""
    fingerprint: str
    size: tuple[int, int]
    heads: np.ndarray | None = None
    """Per row, which output of a model of several pulls its label is for (the index into the
    run's ``pulls``); None for a cache of one pull (:func:`build_heads_cache`)."""

    def features(self, rows: np.ndarray) -> GripFeatures:
        """The commanded grip configuration of ``rows``: what the baselines see."""
        return GripFeatures(self.grip_force_n[rows], self.lateral[rows], self.theta[rows])

    def rows(self, split: str) -> np.ndarray:
        """Row indices of the trials in ``split``."""
        return np.array([i for i, s in enumerate(self.splits) if split in s], dtype=np.int64)

    def channel_stats(
        self, rows: np.ndarray, sample: int = 256, seed: int = 0
    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Per-channel mean and std of x/255 over (a sample of) ``rows``."""
        rng = np.random.default_rng(seed)
        pick = rows if rows.size <= sample else np.sort(rng.choice(rows, sample, replace=False))
        x = self.pairs[pick].astype(np.float32) / 255.0
        mean = x.mean(axis=(0, 1, 2, 3))
        std = x.std(axis=(0, 1, 2, 3)) + 1e-6
        return tuple(float(v) for v in mean), tuple(float(v) for v in std)


def build_cache(
    ds: Dataset,
    size: tuple[int, int],
    progress: Callable[[int, int], None] | None = None,
    check_labels: bool = True,
    pull: str = "z",
    target: str = "capacity",
) -> PairCache:
    """The cache of ``ds`` at ``size`` (w, h), built if missing or stale: its ok trials along
    ``pull`` (a direction's canonical name; z, the paper's pull, by default), whose capacity a
    run learns (``TrainConfig.pull``); with ``target`` ``lever``, their levers instead
    (:func:`lever_labels`), and only the trials whose log gives one.

    The trials' files are checked against the index's sha256 first, cache or no cache
    (:meth:`Dataset.check_files`, remembered per file), so a file changed after the cache was
    built is still caught; and with ``check_labels``, every label against its pull log and the
    label rule (:func:`gripforce.data.relabel.check_labels`, remembered per trial), so a label
    edited in the index is refused before anything trains on it or is scored against it.
    """
    ds.check_files(ds.trials(status=TrialStatus.OK, pull=pull), progress)
    if check_labels:
        check_trial_labels(ds)
    fingerprint = ds.fingerprint()
    fp = fingerprint[:16]
    folder = ds.root / "cache"
    part = PullDirection.parse(pull).key_part
    along = (f"-{part}" if part else "") + ("-lever" if target == "lever" else "")
    stem = f"pairs-{size[0]}x{size[1]}{along}-{fp}-v{CACHE_VERSION}"
    npy, meta_path = folder / f"{stem}.npy", folder / f"{stem}.json"
    if not (npy.is_file() and meta_path.is_file()):
        folder.mkdir(exist_ok=True)
        rows = ds.trials(status=TrialStatus.OK, pull=pull)
        rule = target_rule(ds, pull, target)  # the twist's in N m, a lever's in mm
        if target == "lever":
            rows, labels, truths = lever_labels(ds, rows, rule)
        else:
            labels = [r.outcome.label for r in rows]
            truths = [_clipped(r.outcome.true_slip_force_n, rule) for r in rows]
        tmp = folder / f".{stem}.{os.getpid()}.npy"
        arr = np.lib.format.open_memmap(
            tmp, mode="w+", dtype=np.uint8, shape=(len(rows), 2, size[1], size[0], 3)
        )
        for k, row in enumerate(rows):
            arr[k] = resize_pair(*ds.images(row.id), size)
            if progress is not None:
                progress(k + 1, len(rows))
        arr.flush()
        del arr
        meta = {
            "ids": [r.id for r in rows],
            "labels": labels,
            "theta": [r.grip.theta_deg for r in rows],
            "grip_force_n": [r.grip.grip_force_n for r in rows],
            "lateral": [r.grip.face == "lateral" for r in rows],
            "parts": [r.part for r in rows],
            "splits": [list(r.splits) for r in rows],
            "true_labels": truths,
        }
        meta_tmp = folder / f".{stem}.{os.getpid()}.json"
        meta_tmp.write_text(json.dumps(meta))
        os.replace(tmp, npy)
        os.replace(meta_tmp, meta_path)
        for old in folder.glob("pairs-*"):  # caches of an older state of the dataset
            prefix = f"pairs-{size[0]}x{size[1]}{along}-"  # this size and direction, another fingerprint
            if (
                old.name.startswith(prefix)
                and not old.name.startswith(stem + ".")
                and not old.name[len(prefix) :].startswith(("pull", "lever"))
            ):
                old.unlink(missing_ok=True)
    meta = json.loads(meta_path.read_text())
    return PairCache(
        pairs=np.load(npy, mmap_mode="r"),
        ids=np.asarray(meta["ids"], dtype=np.int64),
        labels=np.asarray(meta["labels"], dtype=np.float32),
        theta=np.asarray(meta["theta"], dtype=np.float32),
        grip_force_n=np.asarray(meta["grip_force_n"], dtype=np.float32),
        lateral=np.asarray(meta["lateral"], dtype=bool),
        parts=meta["parts"],
        splits=meta["splits"],
        true_labels=np.asarray([np.nan if v is None else v for v in meta["true_labels"]], dtype=np.float32),
        fingerprint=fingerprint,
        size=size,
    )


def build_heads_cache(
    ds: Dataset,
    size: tuple[int, int],
    pulls: tuple[str, ...],
    progress: Callable[[int, int], None] | None = None,
    check_labels: bool = True,
) -> PairCache:
    """The rows of every one of ``pulls`` in one cache, each row's label on its own direction's
    scale (so an N m twist and an N pull weigh alike) and its direction's index in ``heads``:
    what a model with an output per pull trains on. Each direction's cache is built (or reused)
    by :func:`build_cache`; their pairs are joined in memory."""
    caches = [build_cache(ds, size, progress, check_labels=check_labels, pull=p) for p in pulls]
    missing = [p for p, c in zip(pulls, caches, strict=True) if c.ids.size == 0]
    if missing:
        have = ", ".join(f"{n} along {d}" for d, n in ds.summary()["by_pull"].items()) or "none"
        raise DatasetError(
            f"{ds.root}: no labelled trials along {', '.join(missing)}, which the run learns (pulls: {have})"
        )
    return PairCache(
        pairs=np.concatenate([np.asarray(c.pairs) for c in caches]),
        ids=np.concatenate([c.ids for c in caches]),
        labels=np.concatenate([c.labels for c in caches]),
        theta=np.concatenate([c.theta for c in caches]),
        grip_force_n=np.concatenate([c.grip_force_n for c in caches]),
        lateral=np.concatenate([c.lateral for c in caches]),
        parts=[p for c in caches for p in c.parts],
        splits=[s for c in caches for s in c.splits],
        true_labels=np.concatenate([c.true_labels for c in caches]),
        fingerprint=caches[0].fingerprint,
        size=size,
        heads=np.concatenate([np.full(c.ids.size, k, dtype=np.int64) for k, c in enumerate(caches)]),
    )


def target_rule(ds: Dataset, pull: str, target: str = "capacity") -> LabelParams:
    """The rule that maps what a run along ``pull`` learns to its label scale: the dataset's rule
    for the direction (:meth:`DatasetMeta.rule`), or :data:`~gripforce.labels.LEVER_LABELS`."""
    return LEVER_LABELS if target == "lever" else ds.meta.rule(pull)


def _clipped(value: float | None, rule: LabelParams) -> float | None:
    return (
        None
        if value is None
        else min(max(float(normalize(value, rule.f_min_n, rule.f_max_norm_n)), 0.0), 1.0)
    )


def trial_lever(ds: Dataset, row: TrialRow) -> float | None:
    """The lever a trial's pull log gives, mm (:func:`gripforce.labels.pull_lever` over the
    stick, up to its recorded slip time); None where the log holds no wrist torque, the trial
    has no slip time, or too few samples qualify."""
    if row.outcome.t_slip_s is None:
        return None
    log = ds.pull(row.id)
    if log.m_x is None:
        return None
    return pull_lever(log.t, log.f_z, log.m_x, row.outcome.t_slip_s)


def lever_labels(
    ds: Dataset, rows: list[TrialRow], rule: LabelParams = LEVER_LABELS
) -> tuple[list[TrialRow], list[float], list[float | None]]:
    """The trials of ``rows`` whose pull log gives a lever (:func:`gripforce.labels.pull_lever`
    over the stick, up to the recorded slip time), each lever on ``rule``'s scale (clipped to
    0..1), and its simulated truth there (``true_lever_mm``; None where unknown).

    Raises:
        DatasetError: none of ``rows`` gives a lever (logs recorded without the wrist's torque,
            or a rig that logs none), naming the dataset.
    """
    kept, labels, truths = [], [], []
    for r in rows:
        lever = trial_lever(ds, r)
        if lever is None:
            continue
        kept.append(r)
        labels.append(_clipped(lever, rule))
        truths.append(_clipped(r.outcome.true_lever_mm, rule))
    if rows and not kept:
        raise DatasetError(
            f"{ds.root}: none of its {len(rows)} labelled pulls logs the wrist's torque about the closing "
            "axis, so none gives a lever (docs/campaign.md, 'The lever of a pull')"
        )
    return kept, labels, truths
