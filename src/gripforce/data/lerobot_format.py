"""``gripforce data export --format lerobot`` and ``data import``: a dataset as a LeRobotDataset.

Written and read through the ``lerobot`` library's own API (``LeRobotDataset.create``,
``save_episode``, ``finalize``; ``LeRobotDataset(repo_id, root=...)``), never by writing its files
by hand. One episode per trial, one frame per sample of the pull log, at the log's rate; the
feature table is :data:`FEATURES` below and in docs/dataset.md.

The grip-time image pair is the same on every frame of an episode: the trial's own PNG files are
handed to LeRobot by path (its documented ``episode_data`` buffer), so the exported images are
the stored bytes, and the parquet writer's dictionary encoding keeps one copy per row group
rather than one per frame. LeRobot 0.4 embeds and samples those images frame by frame; the
export replaces that per-episode work with code that writes the same dataset, table for table
(:func:`_fast_path`; ``gripforce bench export`` times both and compares them, docs/dataset.md).

The gripforce metadata that LeRobot has no place for (the label rule, the campaign, the rig's
description, units) travels as ``meta/gripforce.json`` beside LeRobot's ``meta/info.json``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gripforce.data.images import decode_png
from gripforce.data.records import GripConfig, PullLog, TrialOutcome, TrialRow
from gripforce.data.schema import SCHEMA_VERSION, DatasetMeta
from gripforce.data.store import Dataset
from gripforce.errors import DatasetError, MissingPackageError
from gripforce.labels import TrialStatus

__all__ = [
    "FEATURES",
    "REQUIRED",
    "GRIPFORCE_META",
    "ExportReport",
    "ImportReport",
    "export_differences",
    "export_lerobot",
    "import_lerobot",
    "push_lerobot",
    "lerobot_features",
]

GRIPFORCE_META = "meta/gripforce.json"
"""Where the gripforce metadata lies inside the LeRobot dataset's root."""

TASK = "pull the gripped part off its place until it slips in the jaws"
"""The one task of every episode (LeRobot's per-frame language instruction)."""

_F64 = {"dtype": "float64", "shape": (1,), "names": None}
_STR = {"dtype": "string", "shape": (1,), "names": None}


def _vector(dtype: str, *names: str) -> dict[str, Any]:
    return {"dtype": dtype, "shape": (len(names),), "names": list(names)}


FEATURES: dict[str, tuple[dict[str, Any], str]] = {
    "observation.images.left": ({"dtype": "image"}, "the left jaw's tactile image at grip time (PNG)"),
    "observation.images.right": ({"dtype": "image"}, "the right jaw's tactile image at grip time (PNG)"),
    "observation.state": (
        _vector("float64", "f_z_n", "z_mm"),
        "the measured pull force F_z (N) and the displacement z along the pull (mm)",
    ),
    "action": (
        _vector("float64", "f_des_n"),
        "the commanded pull force F_des (N), the force mode's set point",
    ),
    "observation.grip": (
        _vector("float64", "y_mm", "z_mm", "theta_deg", "grip_force_n"),
        "the grip pose in the part's frame (mm, mm, deg about the jaws' closing axis) and F_G (N)",
    ),
    "pull.t_s": (_F64, "the log's own time stamp (s; LeRobot's timestamp is frame_index / fps)"),
    "pull.m_x_nm": (
        _F64,
        "the wrist's torque about the closing axis (N m), the pull's force times its lever; NaN where "
        "the log has none (a twist, or a log from before the torque was logged)",
    ),
    "grip.part": (_STR, "the part's name"),
    "grip.face": (_STR, "the gripped surface"),
    "grip.pull": (
        _STR,
        "the pull's direction: z (the paper's pull), y, or degrees from +y towards +z; observation.state "
        "and action are along it",
    ),
    "label.status": (_STR, "ok, no-slip-before-cap or failed"),
    "label.values": (
        _vector("float64", "f_max_n", "t_slip_s", "label", "epsilon_n"),
        "F_max (N), T_slip (s), the normalised label in 0..1 and the tracking band it was computed "
        "with (N); NaN where the trial has none",
    ),
    "label.reason": (_STR, "why the trial ended as it did"),
    "label.fault": (_STR, "the device fault that ended it ('' where none)"),
    "trial.ids": (
        _vector("int64", "id", "repeat", "seed"),
        "the trial's id in the exported dataset, its repeat of the configuration, and its simulated "
        "seed (-1 where none)",
    ),
    "trial.values": (
        _vector("float64", "true_slip_force_n", "log_rate_hz", "true_lever_mm"),
        "simulated rig: the contact model's slip force (N); the log's recorded rate (Hz); the contact "
        "model's lever of the pull (mm; exports from before it hold the first two); NaN where none",
    ),
    "trial.splits": (_STR, "the splits it belongs to, comma-separated"),
    "trial.sensors": (_STR, "each jaw's sensor model, left,right (docs/sensors.md)"),
}
"""Every exported feature: its LeRobot description (images get their shape from the dataset)
and, for docs/dataset.md, what it holds. Per-trial values repeat on every frame of their episode.
Per-trial numbers travel as a few named vectors rather than one feature each: LeRobot's cost per
frame grows with the number of features (docs/dataset.md)."""

REQUIRED = (
    "observation.images.left",
    "observation.images.right",
    "observation.state",
    "action",
    "observation.grip",
    "pull.t_s",
    "grip.part",
    "grip.face",
    "label.status",
    "label.values",
)
"""The features ``data import`` needs; the others are read where present."""


def _lerobot() -> Any:
    """The ``lerobot`` dataset class, or an error naming the extra to install."""
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
    except ImportError as exc:
        raise MissingPackageError(
            f"LeRobot datasets need the lerobot package ({exc}): pip install 'gripforce[lerobot]'"
        ) from None
    import datasets

    datasets.disable_progress_bars()
    return LeRobotDataset


@contextlib.contextmanager
def _replaced(module: Any, name: str, replacement: Callable[..., Any]) -> Iterator[None]:
    """``module.name`` is ``replacement`` inside the block and its own again after it; left
    alone where this lerobot has no such name (another version: its own code runs)."""
    original = getattr(module, name, None)
    if original is None:
        yield
        return
    setattr(module, name, replacement)
    try:
        yield
    finally:
        setattr(module, name, original)


def _embed_images_once(dataset: Any) -> Any:
    """lerobot 0.4's ``embed_images`` maps ``datasets``' ``embed_table_storage`` over one frame
    at a time, which rebuilds the table's schema and reads the image file again on every frame.
    Here ``datasets``' own ``embed_array_storage`` embeds each distinct file of an image column
    once (an episode's frames share one file a jaw) and arrow's ``take`` repeats it on every
    frame: the same table (a test compares the parquet tables of both exports)."""
    import pyarrow as pa
    import pyarrow.compute as pc
    from datasets import Dataset as HFDataset
    from datasets.features.features import Features, require_storage_embed
    from datasets.table import InMemoryTable, embed_array_storage

    table = dataset.with_format("arrow")[:]
    features = Features.from_arrow_schema(table.schema)
    arrays = []
    for name, feature in features.items():
        column = table[name]
        if require_storage_embed(feature):
            column = column.combine_chunks()
            if column.null_count == 0 and column.field("bytes").null_count == len(column):
                paths = pc.dictionary_encode(column.field("path"))
                distinct = pa.StructArray.from_arrays(
                    [pa.nulls(len(paths.dictionary), pa.binary()), paths.dictionary], ["bytes", "path"]
                )
                column = embed_array_storage(distinct, feature).take(paths.indices)
            else:  # bytes already there, or missing frames: datasets' own embedding, frame by frame
                column = embed_array_storage(column, feature)
        arrays.append(column)
    embedded = pa.Table.from_arrays(arrays, schema=features.arrow_schema)
    out = HFDataset(
        InMemoryTable(embedded), info=dataset.info.copy(), split=dataset.split, fingerprint=uuid.uuid4().hex
    )
    return out.with_format(**dataset.format)


def _constant_image_stats(own: Callable[..., dict[str, Any]]) -> Callable[..., dict[str, Any]]:
    """lerobot 0.4's ``compute_episode_stats``, for episodes whose image features repeat one file
    on every frame (as the export's do): LeRobot decodes the ``m`` frames it samples of an
    image feature and runs its running statistics over all of them; ``m`` copies of one image
    give the same statistics as one copy whose histogram counts and element count are ``m``
    times larger (the mean, min and max of integer pixels are exact in float64 either way), so
    one decoded copy is enough. Bit for bit lerobot's own figures (a test compares the two
    exports' ``stats.json``); other features and any image feature that changes within the
    episode go to lerobot's own function."""
    from lerobot.datasets import compute_stats as cs

    def one_image(path: str, frames: int) -> dict[str, Any]:
        # as lerobot's sample_images + get_feature_stats over (m, C, H, W), with one decode
        image = cs.auto_downsample_height_width(
            cs.load_image_as_numpy(path, dtype=np.uint8, channel_first=True)
        )
        m = len(cs.sample_indices(frames))
        pixels, _ = cs._prepare_array_for_stats(image[None], (0, 2, 3))
        running = cs.RunningQuantileStats()
        running.update(pixels)
        running._count *= m
        running._histograms = [h * m for h in running._histograms]
        stats = running.get_statistics()
        stats["count"] = np.array([m])
        stats = cs._reshape_stats_by_axis(stats, (0, 2, 3), True, (m, *image.shape))
        return {k: v if k == "count" else np.squeeze(v / 255.0, axis=0) for k, v in stats.items()}

    def compute_episode_stats(
        episode_data: dict[str, Any], features: dict[str, Any], quantile_list: list[float] | None = None
    ) -> dict[str, Any]:
        constant = {
            key: paths
            for key, paths in episode_data.items()
            if features[key]["dtype"] == "image" and len(paths) > 0 and all(p == paths[0] for p in paths)
        }
        rest = {k: v for k, v in episode_data.items() if k not in constant}
        stats = own(rest, features, quantile_list)
        stats.update({key: one_image(paths[0], len(paths)) for key, paths in constant.items()})
        return {k: stats[k] for k in episode_data if k in stats}  # lerobot's order

    return compute_episode_stats


@contextlib.contextmanager
def _fast_path() -> Iterator[None]:
    """The export's two replacements of lerobot 0.4's per-episode work, for its duration only:
    each image file embedded once and the one-decode statistics of a constant image (above).
    ``gripforce bench export`` times them against lerobot's own code (docs/dataset.md)."""
    import lerobot.datasets.lerobot_dataset as lerobot_dataset

    with contextlib.ExitStack() as stack:
        stack.enter_context(_replaced(lerobot_dataset, "embed_images", _embed_images_once))
        if _stats_checked_here():  # 0.4.4 has compute_episode_stats
            own_stats = lerobot_dataset.compute_episode_stats
            stack.enter_context(
                _replaced(lerobot_dataset, "compute_episode_stats", _constant_image_stats(own_stats))
            )
        yield


STATS_TESTED_ON = ("0.4.4",)
"""The lerobot releases whose statistics the one-decode path was checked against, bit for bit
(``tests/data/test_lerobot.py``). Another release runs its own code: lerobot fixed its uint8
image statistics after 0.4.4 (their mean of squares wrapped around, so the std read 0;
huggingface/lerobot#3697), and a fix that sums in float32 need not give the same bits for one
copy as for many."""


def _stats_checked_here() -> bool:
    """Whether this lerobot is one the one-decode statistics were checked against."""
    from importlib.metadata import version

    return version("lerobot") in STATS_TESTED_ON


def lerobot_features(meta: DatasetMeta) -> dict[str, dict[str, Any]]:
    """The LeRobot ``features`` argument for a dataset of ``meta``'s image size."""
    shape = (meta.image_height, meta.image_width, 3)
    out = {}
    for key, (spec, _) in FEATURES.items():
        if spec["dtype"] == "image":
            spec = {"dtype": "image", "shape": shape, "names": ["height", "width", "channel"]}
        out[key] = dict(spec)
    return out


def _fps(meta: DatasetMeta, where: str) -> int:
    rate = meta.logging_rate_hz
    if not float(rate).is_integer():
        raise DatasetError(
            f"{where}: logging rate {rate:g} Hz: LeRobot's fps is a whole number of frames per second"
        )
    return int(rate)


def _none_nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _nan_none(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


@dataclass(frozen=True)
class ExportReport:
    """What ``export_lerobot`` wrote."""

    episodes: int
    frames: int
    skipped: dict[int, str]
    """Trial id -> why it has no episode (a failed trial without images or log)."""
    root: Path


def _episode(ds: Dataset, row: TrialRow, buffer: dict[str, Any], fps: int) -> int:
    """Fill LeRobot's episode ``buffer`` from one trial; returns its frame count."""
    log = ds.pull(row.id)
    n = len(log)
    g, o = row.grip, row.outcome
    folder = ds.trial_dir(row.id)
    per_trial: dict[str, Any] = {
        "observation.grip": np.array([g.y_mm, g.z_mm, g.theta_deg, g.grip_force_n]),
        "grip.part": g.part,
        "grip.face": g.face,
        "grip.pull": g.pull,
        "label.status": o.status.value,
        "label.values": np.array(
            [_none_nan(v) for v in (o.f_max_n, o.t_slip_s, o.label, row.label_epsilon_n)]
        ),
        "label.reason": o.reason,
        "label.fault": o.fault or "",
        "trial.ids": np.array([row.id, g.repeat, -1 if o.seed is None else o.seed], dtype=np.int64),
        "trial.values": np.array(
            [_none_nan(o.true_slip_force_n), _none_nan(log.rate_hz), _none_nan(o.true_lever_mm)]
        ),
        "trial.splits": ",".join(row.splits),
        "trial.sensors": f"{ds.meta.sensors.left},{ds.meta.sensors.right}",
        # the stored PNGs by path: LeRobot embeds their bytes, unchanged, on every frame
        "observation.images.left": str(folder / "left.png"),
        "observation.images.right": str(folder / "right.png"),
    }
    buffer["size"] = n
    buffer["task"] = [TASK] * n
    buffer["frame_index"] = list(range(n))
    buffer["timestamp"] = [i / fps for i in range(n)]
    for key, value in per_trial.items():
        buffer[key] = [value] * n
    buffer["observation.state"] = list(np.stack([log.f_z, log.z], axis=1))
    buffer["action"] = log.f_des.tolist()  # a one-element feature is a scalar column in LeRobot
    buffer["pull.t_s"] = log.t.tolist()
    buffer["pull.m_x_nm"] = [math.nan] * n if log.m_x is None else log.m_x.tolist()
    return n


def export_lerobot(
    src: Path,
    out: Path,
    repo_id: str | None = None,
    progress: Callable[[int], None] | None = None,
    fast: bool = True,
) -> ExportReport:
    """Write dataset ``src`` as a LeRobotDataset at ``out`` (a new folder): one episode per trial
    that has its images and pull log, in id order.

    Every stored file is checked against its checksum first, so a damaged trial stops the export
    before LeRobot sees it. ``repo_id`` is the dataset's Hub name (default ``local/<out's name>``).
    One process writes every episode: lerobot 0.4's ``aggregate_datasets``, which could join
    shares written in parallel, rewrites the images without dictionary encoding (20 trials of
    the quick campaign: 2.1 GB joined, 3.1 MB written at once; docs/dataset.md).
    ``fast`` False leaves lerobot's own per-frame image embedding and statistics in place (the
    baseline of ``gripforce bench export``; the written dataset is the same).
    """
    LeRobotDataset = _lerobot()
    if out.exists():
        raise DatasetError(f"data export: {out}: already exists; nothing is overwritten")
    with Dataset.open(src) as ds:
        where = f"data export: {src}"
        fps = _fps(ds.meta, where)
        every = ds.trials()
        rows = [r for r in every if r.complete]
        skipped = {r.id: f"{r.status.value} without images and log" for r in every if not r.complete}
        for r in rows:  # every check before LeRobot writes a byte (the logs are read again below: small)
            ds.read_files(r.id)  # checksums: raises naming the trial and file
            rate = ds.pull(r.id).rate_hz
            if rate is not None and rate != ds.meta.logging_rate_hz:
                raise DatasetError(
                    f"{where}: trial {r.id}: its log is at {rate:g} Hz, the dataset's at "
                    f"{ds.meta.logging_rate_hz:g} Hz: one LeRobot dataset has one fps"
                )
        lr = LeRobotDataset.create(
            repo_id or f"local/{out.name}",
            fps=fps,
            features=lerobot_features(ds.meta),
            root=out,
            robot_type=f"gripforce-{ds.meta.rig}",
            use_videos=False,
        )
        frames = 0
        try:
            with _fast_path() if fast else contextlib.nullcontext():
                for r in rows:
                    buffer = lr.create_episode_buffer()
                    frames += _episode(ds, r, buffer, fps)
                    lr.save_episode(episode_data=buffer)
                    if progress is not None:
                        progress(1)
        finally:
            lr.finalize()
        extra = {
            "schema_version": SCHEMA_VERSION,
            "source_fingerprint": ds.fingerprint(),
            "meta": ds.meta.model_dump(mode="json"),
        }
    (out / GRIPFORCE_META).write_text(json.dumps(extra, indent=1) + "\n")
    return ExportReport(episodes=len(rows), frames=frames, skipped=skipped, root=out)


def export_differences(a: Path, b: Path) -> list[str]:
    """How two LeRobot exports differ, file by file (empty: the same dataset): the same files,
    every parquet table equal row for row (``pyarrow``'s ``Table.equals``, schema metadata
    aside), every JSON file equal as JSON, any other file byte-equal."""
    import pyarrow.parquet as pq

    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    out = [f"{f}: only in {a}" for f in sorted(files_a - files_b)]
    out += [f"{f}: only in {b}" for f in sorted(files_b - files_a)]
    for f in sorted(files_a & files_b):
        fa, fb = a / f, b / f
        if f.suffix == ".parquet":
            same = pq.read_table(fa).equals(pq.read_table(fb))
        elif f.suffix == ".json":
            same = json.loads(fa.read_text()) == json.loads(fb.read_text())
        else:
            same = fa.read_bytes() == fb.read_bytes()
        if not same:
            out.append(f"{f}: differs")
    return out


@dataclass(frozen=True)
class ImportReport:
    """What ``import_lerobot`` read."""

    trials: int
    meta_from: str
    """Where the dataset's metadata came from: the export's gripforce.json, or the features."""


def _same(a: Any, b: Any) -> bool:
    """Equal, NaN equal to NaN (the per-trial vectors hold NaN where a trial has no value)."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    return bool(a == b)


def _constant(values: list[Any], key: str, where: str) -> Any:
    first = values[0]
    if not all(_same(v, first) for v in values):
        raise DatasetError(
            f"{where}: feature {key} changes within the episode: it must hold one value per trial"
        )
    return first


def _meta_of(src: Path, lr: Any, first: dict[str, Any]) -> tuple[DatasetMeta, str]:
    path = src / GRIPFORCE_META
    if path.is_file():
        try:
            extra = json.loads(path.read_text())
            return DatasetMeta.model_validate(extra["meta"]), f"{GRIPFORCE_META}"
        except Exception as exc:  # json, a missing key, pydantic: one message naming the file
            raise DatasetError(f"data import: {path}: not a gripforce metadata file: {exc}") from None
    height, width, _ = lr.features["observation.images.left"]["shape"]
    fields: dict[str, Any] = {
        "name": src.name,
        "rig": "real",
        "image_width": width,
        "image_height": height,
        "logging_rate_hz": lr.fps,
    }
    if "trial.sensors" in first:
        fields["sensors"] = dict(zip(("left", "right"), first["trial.sensors"].split(","), strict=False))
    try:
        meta = DatasetMeta.model_validate(fields)
    except Exception as exc:
        raise DatasetError(f"data import: {src}: {exc}") from None
    return (
        meta,
        "its features (no gripforce.json: the label rule is gripforce's default; "
        "`gripforce label` recomputes the labels)",
    )


def import_lerobot(
    src: Path,
    out: Path,
    repo_id: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> ImportReport:
    """Read the LeRobotDataset at ``src`` into a new gripforce dataset at ``out``.

    Refuses a dataset that lacks any of :data:`REQUIRED`, naming every missing feature, and one
    whose per-trial features change within an episode. The images are those of each episode's
    first frame, taken as their PNG bytes (not decoded and encoded again).

    The metadata (features, fps, each episode's file and frame range) come from LeRobot's
    ``LeRobotDatasetMetadata``; each episode's frames are read from its parquet file with
    ``pyarrow``, one episode at a time. ``LeRobotDataset`` itself would first convert every
    frame into ``datasets``' Arrow cache, the image bytes on every frame: the demo's 6.7 million
    frames need more than the 71 GB this machine had free (docs/dataset.md).
    """
    _lerobot()
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    if out.exists():
        raise DatasetError(f"data import: {out}: already exists; nothing is overwritten")
    if not (src / "meta" / "info.json").is_file():
        raise DatasetError(f"data import: {src}: not a LeRobot dataset (no meta/info.json)")
    try:
        lr = LeRobotDatasetMetadata(repo_id or f"local/{src.name}", root=src)
    except Exception as exc:  # lerobot raises many kinds on a damaged or foreign folder
        raise DatasetError(f"data import: {src}: LeRobot cannot read its metadata: {exc}") from None
    missing = [k for k in REQUIRED if k not in lr.features]
    if missing:
        raise DatasetError(
            f"data import: {src}: a gripforce pull dataset needs the features {', '.join(missing)}, "
            f"which it lacks (it has {', '.join(sorted(lr.features))})"
        )
    per_trial = [k for k in FEATURES if k in lr.features and k.split(".")[0] in ("grip", "label", "trial")]
    per_trial.append("observation.grip")
    # written beside `out` and renamed into place whole: a refused episode leaves no half dataset
    tmp = out.parent / f".{out.name}.importing-{uuid.uuid4().hex[:8]}"
    try:
        trials, meta_from = _read_episodes(src, lr, per_trial, tmp, progress)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return ImportReport(trials=trials, meta_from=meta_from)


def _episode_frames(src: Path, lr: Any, e: int, columns: list[str]) -> Any:
    """Episode ``e``'s frames (a ``pyarrow`` table of ``columns``), in frame order, from the
    parquet file LeRobot's metadata names for it."""
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    where = f"data import: {src}: episode {e}"
    path = src / lr.get_data_file_path(e)
    try:
        table = pq.read_table(path, columns=[*columns, "frame_index"], filters=[("episode_index", "==", e)])
    except Exception as exc:  # a missing or damaged data file
        raise DatasetError(f"{where}: {path.name}: not readable ({exc})") from None
    order = pc.sort_indices(table, sort_keys=[("frame_index", "ascending")])
    table = table.take(order)
    frames = table.column("frame_index").to_numpy()
    expected = int(lr.episodes["dataset_to_index"][e]) - int(lr.episodes["dataset_from_index"][e])
    if len(frames) != expected or not np.array_equal(frames, np.arange(expected)):
        raise DatasetError(
            f"{where}: {path.name} holds {len(frames)} of its {expected} frames, or not frames "
            f"0..{expected - 1}"
        )
    return table


def _read_episodes(
    src: Path, lr: Any, per_trial: list[str], out: Path, progress: Callable[[int], None] | None
) -> tuple[int, str]:
    """Every episode of ``lr`` as a trial of a new dataset at ``out``; (trials, where the metadata
    came from)."""
    meta, meta_from = None, ""
    columns = [
        *per_trial,
        "observation.state",
        "action",
        "pull.t_s",
        "observation.images.left",
        "observation.images.right",
    ]
    torque = "pull.m_x_nm" in lr.features  # exports from before the torque was logged lack it
    if torque:
        columns.append("pull.m_x_nm")
    with contextlib.ExitStack() as stack:
        for e in range(lr.total_episodes):
            where = f"data import: {src}: episode {e}"
            chunk = _episode_frames(src, lr, e, columns)
            one = {k: _constant(chunk.column(k).to_pylist(), k, where) for k in per_trial}
            if meta is None:
                meta, meta_from = _meta_of(src, lr, one)
                ds = stack.enter_context(Dataset.create(out, meta))
            state = np.asarray(chunk.column("observation.state").to_pylist(), dtype=np.float64)
            action = np.asarray(chunk.column("action").to_pylist(), dtype=np.float64).reshape(len(state), -1)
            ids = one.get("trial.ids", [0, 0, -1])
            values = [*one.get("trial.values", []), math.nan, math.nan, math.nan]  # older exports hold fewer
            m_x = np.asarray(chunk.column("pull.m_x_nm").to_pylist(), dtype=np.float64) if torque else None
            log = PullLog(
                np.asarray(chunk.column("pull.t_s").to_pylist(), dtype=np.float64),
                action[:, 0],
                state[:, 0],
                state[:, 1],
                rate_hz=_nan_none(values[1]),
                m_x=None if m_x is None or np.isnan(m_x).all() else m_x,  # all NaN: none was logged
            )
            size = (meta.image_width, meta.image_height)
            images = {}
            for jaw in ("left", "right"):
                data = chunk.column(f"observation.images.{jaw}")[0].as_py()["bytes"]
                decode_png(data, f"{where}: observation.images.{jaw}", size, error=DatasetError)
                images[f"{jaw}.png"] = data
            y, z, theta, force = one["observation.grip"]
            f_max, t_slip, label, epsilon = (_nan_none(v) for v in one["label.values"])
            try:
                pull = one.get("grip.pull", "z")  # exported before pulls had a direction: z
                grip = GripConfig(one["grip.part"], one["grip.face"], y, z, theta, force, int(ids[1]), pull)
                outcome = TrialOutcome(
                    TrialStatus(one["label.status"]),
                    f_max,
                    t_slip,
                    label,
                    one.get("label.reason", ""),
                    one.get("label.fault") or None,
                    None if ids[2] < 0 else int(ids[2]),
                    _nan_none(values[0]),
                    _nan_none(values[2]),
                )
            except (ValueError, DatasetError) as exc:
                raise DatasetError(f"{where}: {exc}") from None
            splits = [s for s in one.get("trial.splits", "").split(",") if s]
            ds.append_files(grip, outcome, {**images, "pull.npz": log.to_bytes()}, splits, epsilon)
            if progress is not None:
                progress(1)
        if meta is None:
            raise DatasetError(f"data import: {src}: it holds no episodes")
        return len(ds), meta_from


def push_lerobot(root: Path, repo_id: str) -> None:
    """Upload the exported dataset at ``root`` to the Hugging Face Hub as ``repo_id``, through
    LeRobot's ``push_to_hub`` (a Hub login, ``hf auth login``, and the network are needed; not
    exercised by the tests, which run offline)."""
    LeRobotDataset = _lerobot()
    LeRobotDataset(repo_id, root=root).push_to_hub()
