"""The dataset store: one folder per dataset, ``index.sqlite`` plus ``trials/<id>/`` files.

A trial becomes visible only once complete. :meth:`Dataset.append` writes the files into a
hidden temporary folder, syncs them, renames the folder into place and only then commits the
row. A writer killed at any point leaves either nothing visible or the whole trial; what it
left behind (a temporary folder, or a renamed folder whose row never committed) is swept
aside the next time the dataset is opened for writing. Swept folders are moved to
``trials/.orphans/``, never deleted, since they may hold the only copy of a real grip.

One process writes a dataset at a time (an exclusive lock on ``.writer.lock``); any number
read it.

Nothing read is trusted: :meth:`Dataset.check_files` compares every file's sha256 with the
index before training or evaluation uses it, remembering in ``cache/checked.sqlite`` which
files (by size and modification time) already matched, so a rerun reads nothing again.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import hashlib
import os
import shutil
import sqlite3
import uuid
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gripforce import __version__
from gripforce.data.images import check_rgb, encode_png, read_png
from gripforce.data.records import GripConfig, PullLog, TrialOutcome, TrialRow
from gripforce.data.schema import DDL, READABLE_VERSIONS, SCHEMA_VERSION, DatasetMeta
from gripforce.data.streams import FrameStream
from gripforce.errors import DatasetError, DuplicateTrialError, SchemaVersionError, TrialDataError
from gripforce.labels import TrialStatus

__all__ = ["Dataset", "LabelChange"]

INDEX = "index.sqlite"
LABEL_BIN_N = 2.5
"""Width of the label histogram's bins in ``data info``, N."""
TRIALS = "trials"
CHECKED = "cache/checked.sqlite"
_CREATE_LEFTOVERS = (".writer.lock", f".{INDEX}.creating", f".{INDEX}.creating-wal", f".{INDEX}.creating-shm")
FILES = ("left.png", "right.png", "pull.npz")
OPTIONAL_COLUMNS = frozenset({"true_lever_mm"})
"""Columns added within a schema version, since no reader of the layout without them misreads it:
an index written before lacks them (its trials read them as None, and trials appended to it
record none)."""
"""The files every trial that was pulled holds."""
STREAM = "stream.npz"
"""The trial's tactile frame stream, where the campaign recorded one (schema version 3)."""
_HASH_COLUMNS = {
    "left.png": "left_sha256",
    "right.png": "right_sha256",
    "pull.npz": "pull_sha256",
    STREAM: "stream_sha256",
}


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds")


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_synced(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _left_by_create(path: Path) -> bool:
    """What a create killed before its index appeared leaves: the lock, the half index, an empty trials/."""
    if path.name == TRIALS:
        return path.is_dir() and not any(path.iterdir())
    return path.name in _CREATE_LEFTOVERS


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class CheckMemo:
    """A memo in ``cache/checked.sqlite``: what was checked and matched, so that it is not read
    again. Only a memo: a read-only dataset checks everything and remembers nothing, and a lost
    memo costs one check more."""

    def __init__(self, root: Path, table: str, columns: str) -> None:
        self.table, self.conn = table, None
        self.rows: list[tuple[Any, ...]] = []
        try:
            (root / CHECKED).parent.mkdir(exist_ok=True)
            self.conn = sqlite3.connect(root / CHECKED, timeout=30.0, isolation_level=None)
            self.conn.execute(f"CREATE TABLE IF NOT EXISTS {table} ({columns})")
            self.rows = list(self.conn.execute(f"SELECT * FROM {table}"))
        except (OSError, sqlite3.Error):
            self.conn, self.rows = None, []
        self.new: list[tuple[Any, ...]] = []

    def add(self, row: tuple[Any, ...]) -> None:
        self.new.append(row)

    def save(self) -> None:
        if self.conn is None:
            return
        try:
            if self.new:
                with self.conn:
                    self.conn.execute("BEGIN IMMEDIATE")
                    marks = ", ".join("?" * len(self.new[0]))
                    self.conn.executemany(f"INSERT OR REPLACE INTO {self.table} VALUES ({marks})", self.new)
        except sqlite3.Error:
            pass  # only a memo: the next run checks those again
        finally:
            self.conn.close()


class _CheckedFiles(CheckMemo):
    """The memo of files whose content matched the index: (path, size, mtime_ns, sha256)."""

    def __init__(self, root: Path) -> None:
        super().__init__(
            root, "checked", "path TEXT PRIMARY KEY, size INTEGER, mtime_ns INTEGER, sha256 TEXT"
        )
        self.known = {r[0]: r[1:] for r in self.rows}

    def matches(self, key: str, st: os.stat_result, digest: str) -> bool:
        return self.known.get(key) == (st.st_size, st.st_mtime_ns, digest)

    def add_file(self, key: str, st: os.stat_result, digest: str) -> None:
        self.add((key, st.st_size, st.st_mtime_ns, digest))


@dataclass(frozen=True)
class LabelChange:
    """A new label for one trial, as :meth:`Dataset.update_labels` takes it."""

    trial_id: int
    status: TrialStatus
    f_max_n: float | None
    t_slip_s: float | None
    label: float | None
    reason: str


class Dataset:
    """A dataset folder. Use :meth:`create` or :meth:`open`; close it, or use it as a context manager."""

    def __init__(
        self,
        root: Path,
        conn: sqlite3.Connection,
        meta: DatasetMeta,
        writable: bool,
        lock: Any,
        schema_version: int = SCHEMA_VERSION,
    ) -> None:
        self.root = root
        self._conn = conn
        self.meta = meta
        self.writable = writable
        self._lock = lock
        self.schema_version = schema_version
        """The layout of this dataset's index (:data:`~gripforce.data.schema.READABLE_VERSIONS`)."""
        self._optional = frozenset(r[1] for r in conn.execute("PRAGMA table_info(trials)")) & OPTIONAL_COLUMNS
        """The optional columns this index has: an index written before one was added lacks it, and
        reads it as unknown (None)."""

    # -- opening -------------------------------------------------------------------------------

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        conn = sqlite3.connect(path, isolation_level=None, timeout=30.0)
        conn.row_factory = sqlite3.Row
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=FULL")
        conn.execute("PRAGMA foreign_keys=ON")
        return conn

    @staticmethod
    def _take_lock(root: Path) -> Any:
        handle = open(root / ".writer.lock", "a+")  # noqa: SIM115 - the lock lives as long as the handle
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise DatasetError(f"{root}: dataset is open for writing by {holder}") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}")
        handle.flush()
        return handle

    @classmethod
    def create(cls, root: str | Path, meta: DatasetMeta | None = None) -> Dataset:
        """Create a new, empty dataset at ``root`` (which must not hold one) and open it for writing."""
        root = Path(root)
        meta = meta or DatasetMeta()
        if (root / INDEX).exists():
            raise DatasetError(f"{root}: a dataset already exists here; open it instead of creating it")
        if root.exists() and any(not _left_by_create(p) for p in root.iterdir()):
            raise DatasetError(f"{root}: folder is not empty; a new dataset needs an empty or new folder")
        (root / TRIALS).mkdir(parents=True, exist_ok=True)
        lock = cls._take_lock(root)
        tmp = root / f".{INDEX}.creating"
        tmp.unlink(missing_ok=True)
        conn = cls._connect(tmp)
        conn.executescript(DDL)
        conn.execute("BEGIN")
        for key, value in (
            ("schema_version", str(SCHEMA_VERSION)),
            ("created_at", _now()),
            ("created_by", f"gripforce {__version__}"),
            ("dataset", meta.model_dump_json()),
        ):
            conn.execute("INSERT INTO meta (key, value) VALUES (?, ?)", (key, value))
        conn.execute("COMMIT")
        conn.close()
        for suffix in ("-wal", "-shm"):  # a clean close checkpoints the WAL; nothing should remain
            Path(str(tmp) + suffix).unlink(missing_ok=True)
        os.replace(tmp, root / INDEX)  # the index appears whole or not at all
        _fsync_dir(root)
        return cls(root, cls._connect(root / INDEX), meta, True, lock)

    @staticmethod
    def exists(root: str | Path) -> bool:
        """Whether ``root`` holds a dataset (its index)."""
        return (Path(root) / INDEX).is_file()

    @classmethod
    def open(cls, root: str | Path, writable: bool = False) -> Dataset:
        """Open an existing dataset of a schema version this release reads (``READABLE_VERSIONS``)."""
        root = Path(root)
        index = root / INDEX
        if not index.is_file():
            raise DatasetError(f"{root}: not a gripforce dataset (no {INDEX})")
        lock = cls._take_lock(root) if writable else None
        try:
            try:
                conn = cls._connect(index)
                rows = dict(conn.execute("SELECT key, value FROM meta").fetchall())
            except sqlite3.DatabaseError as exc:
                raise DatasetError(f"{index}: not a gripforce dataset index ({exc})") from None
            version = rows.get("schema_version")
            if version not in {str(v) for v in READABLE_VERSIONS}:
                conn.close()
                raise SchemaVersionError(
                    f"{root}: dataset has schema version {version}; gripforce {__version__} reads versions "
                    f"{', '.join(map(str, READABLE_VERSIONS))} (see docs/dataset.md, 'Schema versions')"
                )
            meta = DatasetMeta.model_validate_json(rows["dataset"])
        except BaseException:
            if lock is not None:
                lock.close()
            raise
        ds = cls(root, conn, meta, writable, lock, int(version))
        if writable:
            ds._sweep()
        return ds

    def close(self) -> None:
        """Close the index and release the writer lock."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None  # type: ignore[assignment]
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def __enter__(self) -> Dataset:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def conn(self) -> sqlite3.Connection:
        if self._conn is None:
            raise DatasetError(f"{self.root}: dataset is closed")
        return self._conn

    def _require_writable(self) -> None:
        if not self.writable:
            raise DatasetError(f"{self.root}: dataset is open read-only")

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            yield self.conn
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        self.conn.execute("COMMIT")

    # -- recovery ------------------------------------------------------------------------------

    def _sweep(self) -> list[Path]:
        """Move aside what an interrupted writer left: temporary folders and uncommitted trials."""
        trials = self.root / TRIALS
        known = {row[0] for row in self.conn.execute("SELECT id FROM trials")}
        moved = []
        for entry in sorted(trials.iterdir()):
            if entry.name == ".orphans":
                continue
            uncommitted = entry.name.startswith(".tmp-") or not (
                entry.name.isdigit() and int(entry.name) in known
            )
            if entry.is_dir() and uncommitted:
                moved.append(self._quarantine(entry))
        return moved

    def _quarantine(self, folder: Path) -> Path:
        target_dir = self.root / TRIALS / ".orphans"
        target_dir.mkdir(exist_ok=True)
        target = target_dir / f"{folder.name.lstrip('.')}-{uuid.uuid4().hex[:8]}"
        os.replace(folder, target)
        return target

    # -- writing -------------------------------------------------------------------------------

    def trial_dir(self, trial_id: int) -> Path:
        """The folder of trial ``trial_id`` (ids zero-padded to six digits, so they list in order)."""
        return self.root / TRIALS / f"{trial_id:06d}"

    def append(
        self,
        grip: GripConfig,
        outcome: TrialOutcome,
        left: np.ndarray | None,
        right: np.ndarray | None,
        pull: PullLog | None,
        splits: Iterable[str] = (),
        stream: FrameStream | None = None,
    ) -> TrialRow:
        """Record one complete trial atomically and return its row.

        Images (RGB uint8 of the dataset's size) and the pull log are required unless the trial
        failed before they were taken. ``splits`` names the splits the trial joins; ``stream`` is
        the pull's tactile frame stream, where one was recorded (schema version 3).

        Raises:
            DuplicateTrialError: a trial with the same grip configuration is already recorded.
            TrialDataError: an image or the log breaks the dataset's rules.
        """
        where = f"trial {grip.key}"
        size = (self.meta.image_width, self.meta.image_height)
        payload: dict[str, bytes] = {}
        for name, image in (("left.png", left), ("right.png", right)):
            if image is not None:
                payload[name] = encode_png(check_rgb(image, f"{where}: {name}", size))
        if pull is not None:
            payload["pull.npz"] = pull.to_bytes()
        if stream is not None:
            payload[STREAM] = stream.to_bytes()
        epsilon = self.meta.rule(grip.pull).epsilon_n if outcome.fault is None and pull is not None else None
        return self.append_files(grip, outcome, payload, splits, epsilon)

    def append_files(
        self,
        grip: GripConfig,
        outcome: TrialOutcome,
        payload: dict[str, bytes],
        splits: Iterable[str] = (),
        label_epsilon_n: float | None = None,
    ) -> TrialRow:
        """Record a trial from its files' bytes (``left.png``, ``right.png``, ``pull.npz``, and
        ``stream.npz`` where it has one), as :meth:`append` and ``data merge`` do: written, synced
        and renamed into place before the row commits."""
        self._require_writable()
        where = f"trial {grip.key}"
        unknown = set(payload) - set(_HASH_COLUMNS)
        if unknown:
            raise TrialDataError(f"{where}: unknown files {sorted(unknown)}")
        if STREAM in payload and self.schema_version < 3:
            raise TrialDataError(
                f"{where}: a frame stream: {self.root} is a schema version {self.schema_version} dataset, "
                "which holds no frame streams; record streams into a new dataset"
            )
        if outcome.status is not TrialStatus.FAILED and not set(FILES) <= set(payload):
            missing = [f for f in FILES if f not in payload]
            raise TrialDataError(
                f"{where}: status {outcome.status.value} needs both images and the pull log; missing "
                f"{missing}"
            )
        if self.has_key(grip.key):
            raise DuplicateTrialError(f"{where}: already recorded in {self.root}")
        if grip.pull != "z" and self.schema_version < 2:
            raise TrialDataError(
                f"{where}: a pull along {grip.pull}: {self.root} is a schema version {self.schema_version} "
                "dataset, which holds pulls along z only; record other directions into a new dataset"
            )
        columns: dict[str, str | float | None] = {} if self.schema_version < 2 else {"pull": grip.pull}
        if self.schema_version >= 3:
            columns["stream_sha256"] = None  # set below, once the stream's bytes are hashed
        if "true_lever_mm" in self._optional:
            columns["true_lever_mm"] = outcome.true_lever_mm

        tmp = self.root / TRIALS / f".tmp-{uuid.uuid4().hex}"
        tmp.mkdir()
        hashes = {}
        trial_id: int | None = None
        try:
            for name, data in payload.items():
                _write_synced(tmp / name, data)
                hashes[_HASH_COLUMNS[name]] = hashlib.sha256(data).hexdigest()
            if "stream_sha256" in columns:
                columns["stream_sha256"] = hashes.get("stream_sha256")
            _fsync_dir(tmp)
            with self._transaction() as conn:
                names = (
                    "config_key, part, face, y_mm, z_mm, theta_deg, grip_force_n, repeat, status, reason, "
                    "fault, f_max_n, t_slip_s, label, label_epsilon_n, seed, true_slip_force_n, left_sha256, "
                    "right_sha256, pull_sha256, created_at"
                )
                extra = "".join(f", {c}" for c in columns)
                cur = conn.execute(
                    f"INSERT INTO trials ({names}{extra}) VALUES ({', '.join('?' * (21 + len(columns)))})",
                    (
                        grip.key,
                        grip.part,
                        grip.face,
                        grip.y_mm,
                        grip.z_mm,
                        grip.theta_deg,
                        grip.grip_force_n,
                        grip.repeat,
                        outcome.status.value,
                        outcome.reason,
                        outcome.fault,
                        outcome.f_max_n,
                        outcome.t_slip_s,
                        outcome.label,
                        label_epsilon_n,
                        outcome.seed,
                        outcome.true_slip_force_n,
                        hashes.get("left_sha256"),
                        hashes.get("right_sha256"),
                        hashes.get("pull_sha256"),
                        _now(),
                        *columns.values(),
                    ),
                )
                trial_id = int(cur.lastrowid)
                for split in splits:
                    conn.execute("INSERT INTO splits (name, trial_id) VALUES (?, ?)", (split, trial_id))
                final = self.trial_dir(trial_id)
                if final.exists():  # left by a writer that died between rename and commit
                    self._quarantine(final)
                os.replace(tmp, final)
                _fsync_dir(final.parent)
        except BaseException:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
            elif (
                trial_id is not None and self.trial_dir(trial_id).exists() and not self._row_exists(trial_id)
            ):
                self._quarantine(self.trial_dir(trial_id))
            raise
        return self.trial(trial_id)

    def read_files(self, trial_id: int) -> dict[str, bytes]:
        """The stored files of a trial as bytes, checked against their recorded checksums."""
        row = self.trial(trial_id)
        out = {}
        for name, digest in row.files.items():
            path = self.trial_dir(trial_id) / name
            if not path.is_file():
                raise TrialDataError(f"{self.root}: trial {trial_id}: {name}: file is missing ({path})")
            data = path.read_bytes()
            if hashlib.sha256(data).hexdigest() != digest:
                raise TrialDataError(
                    f"{self.root}: trial {trial_id}: {name}: content differs from the recorded checksum"
                )
            out[name] = data
        return out

    def _row_exists(self, trial_id: int) -> bool:
        return self.conn.execute("SELECT 1 FROM trials WHERE id = ?", (trial_id,)).fetchone() is not None

    def set_split(self, name: str, trial_ids: Iterable[int], replace: bool = False) -> int:
        """Make the named split hold exactly ``trial_ids``; an existing split is kept unless ``replace``."""
        self._require_writable()
        ids = sorted(set(int(i) for i in trial_ids))
        with self._transaction() as conn:
            exists = conn.execute("SELECT COUNT(*) FROM splits WHERE name = ?", (name,)).fetchone()[0]
            if exists and not replace:
                raise DatasetError(
                    f"{self.root}: split '{name}' already exists ({exists} trials); pass replace=True to "
                    "redefine it"
                )
            unknown = [i for i in ids if not self._row_exists(i)]
            if unknown:
                raise DatasetError(f"{self.root}: split '{name}': unknown trial ids {unknown[:10]}")
            conn.execute("DELETE FROM splits WHERE name = ?", (name,))
            conn.executemany("INSERT INTO splits (name, trial_id) VALUES (?, ?)", [(name, i) for i in ids])
        return len(ids)

    def update_labels(self, changes: Iterable[LabelChange], epsilon_n: float) -> int:
        """Replace the labels of the given trials, keeping each old label in ``label_history``,
        and mark every labelled pull (the twists apart, whose rule stays theirs) as labelled
        with ``epsilon_n``.

        Returns how many labels changed. Images and logs are not touched; trials that ended in a
        device fault are never relabelled.
        """
        self._require_writable()
        changes = list(changes)
        now = _now()
        with self._transaction() as conn:
            for c in changes:
                conn.execute(
                    """INSERT INTO label_history (trial_id, replaced_at, status, reason, f_max_n, t_slip_s,
                           label, label_epsilon_n)
                       SELECT id, ?, status, reason, f_max_n, t_slip_s, label, label_epsilon_n FROM trials
                       WHERE id = ? AND fault IS NULL""",
                    (now, c.trial_id),
                )
                conn.execute(
                    "UPDATE trials SET status = ?, reason = ?, f_max_n = ?, t_slip_s = ?, label = ? WHERE id "
                    "= ? AND fault IS NULL",
                    (c.status.value, c.reason, c.f_max_n, c.t_slip_s, c.label, c.trial_id),
                )
            twists = "" if self.schema_version < 2 else " AND pull != 'twist'"  # labelled by their own rule
            conn.execute(
                "UPDATE trials SET label_epsilon_n = ? WHERE fault IS NULL AND pull_sha256 IS NOT NULL"
                + twists,
                (epsilon_n,),
            )
        return len(changes)

    def set_label_params(self, meta: DatasetMeta) -> None:
        """Store new dataset metadata (used when labels are recomputed with other parameters)."""
        self._require_writable()
        with self._transaction() as conn:
            conn.execute("UPDATE meta SET value = ? WHERE key = 'dataset'", (meta.model_dump_json(),))
        self.meta = meta

    # -- reading -------------------------------------------------------------------------------

    def has_key(self, config_key: str) -> bool:
        """Whether a trial with this grip configuration key is recorded."""
        return (
            self.conn.execute("SELECT 1 FROM trials WHERE config_key = ?", (config_key,)).fetchone()
            is not None
        )

    def keys(self) -> set[str]:
        """The configuration keys of every recorded trial."""
        return {row[0] for row in self.conn.execute("SELECT config_key FROM trials")}

    def __len__(self) -> int:
        return int(self.conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0])

    def _row(self, r: sqlite3.Row, splits: tuple[str, ...]) -> TrialRow:
        pull = r["pull"] if self.schema_version >= 2 else "z"  # version 1: z pulls only, no column
        grip = GripConfig(
            r["part"], r["face"], r["y_mm"], r["z_mm"], r["theta_deg"], r["grip_force_n"], r["repeat"], pull
        )
        outcome = TrialOutcome(
            status=TrialStatus(r["status"]),
            f_max_n=r["f_max_n"],
            t_slip_s=r["t_slip_s"],
            label=r["label"],
            reason=r["reason"],
            fault=r["fault"],
            seed=r["seed"],
            true_slip_force_n=r["true_slip_force_n"],
            true_lever_mm=r["true_lever_mm"] if "true_lever_mm" in self._optional else None,
        )
        present = r.keys()  # a version 1 or 2 index has no stream column
        files = {name: r[col] for name, col in _HASH_COLUMNS.items() if col in present and r[col] is not None}
        return TrialRow(r["id"], grip, outcome, r["created_at"], r["label_epsilon_n"], files, splits)

    def _splits_of(self) -> dict[int, tuple[str, ...]]:
        out: dict[int, list[str]] = {}
        for trial_id, name in self.conn.execute("SELECT trial_id, name FROM splits ORDER BY name"):
            out.setdefault(trial_id, []).append(name)
        return {k: tuple(v) for k, v in out.items()}

    def trials(
        self,
        part: str | None = None,
        status: TrialStatus | str | None = None,
        split: str | None = None,
        face: str | None = None,
        pull: str | None = None,
    ) -> list[TrialRow]:
        """Committed trials in id order, filtered by part, status, split, face and pull direction
        (its canonical name: ``z``, ``y``, ``30``)."""
        where, args = [], []
        if pull is not None and self.schema_version < 2:  # version 1 holds z pulls only
            if pull != "z":
                return []
            pull = None
        for column, value in (("part", part), ("status", status), ("face", face), ("pull", pull)):
            if value is not None:
                where.append(f"{column} = ?")
                args.append(value.value if isinstance(value, TrialStatus) else value)
        if split is not None:
            where.append("id IN (SELECT trial_id FROM splits WHERE name = ?)")
            args.append(split)
        sql = "SELECT * FROM trials" + (" WHERE " + " AND ".join(where) if where else "") + " ORDER BY id"
        splits = self._splits_of()
        return [self._row(r, splits.get(r["id"], ())) for r in self.conn.execute(sql, args)]

    def trial(self, trial_id: int) -> TrialRow:
        """One trial by id."""
        r = self.conn.execute("SELECT * FROM trials WHERE id = ?", (trial_id,)).fetchone()
        if r is None:
            raise DatasetError(f"{self.root}: no trial with id {trial_id}")
        names = tuple(
            n
            for (n,) in self.conn.execute(
                "SELECT name FROM splits WHERE trial_id = ? ORDER BY name", (trial_id,)
            )
        )
        return self._row(r, names)

    def trial_of_key(self, config_key: str) -> TrialRow:
        """The trial recorded for a grip configuration key (:attr:`GripConfig.key`)."""
        r = self.conn.execute("SELECT id FROM trials WHERE config_key = ?", (config_key,)).fetchone()
        if r is None:
            raise DatasetError(f"{self.root}: no trial recorded for {config_key}")
        return self.trial(int(r[0]))

    def splits(self) -> dict[str, int]:
        """Split name -> number of trials."""
        return dict(
            self.conn.execute("SELECT name, COUNT(*) FROM splits GROUP BY name ORDER BY name").fetchall()
        )

    def split_ids(self, name: str) -> list[int]:
        """Ids of the trials in split ``name``."""
        ids = [
            r[0]
            for r in self.conn.execute(
                "SELECT trial_id FROM splits WHERE name = ? ORDER BY trial_id", (name,)
            )
        ]
        if not ids and name not in self.splits():
            raise DatasetError(
                f"{self.root}: no split named '{name}' (have: {', '.join(self.splits()) or 'none'})"
            )
        return ids

    def images(self, trial_id: int) -> tuple[np.ndarray, np.ndarray]:
        """The trial's (left, right) RGB images, checked against the dataset's image size."""
        folder = self.trial_dir(trial_id)
        where = f"{self.root}: trial {trial_id}"
        size = (self.meta.image_width, self.meta.image_height)
        return read_png(folder / "left.png", where, size), read_png(folder / "right.png", where, size)

    def pull(self, trial_id: int) -> PullLog:
        """The trial's pull log."""
        return PullLog.read(self.trial_dir(trial_id) / "pull.npz", f"{self.root}: trial {trial_id}")

    def stream(self, trial_id: int) -> FrameStream | None:
        """The trial's tactile frame stream; None where none was recorded."""
        if STREAM not in self.trial(trial_id).files:
            return None
        size = self.meta.stream_size
        return FrameStream.read(self.trial_dir(trial_id) / STREAM, f"{self.root}: trial {trial_id}", size)

    def _file_problems(
        self,
        rows: Iterable[TrialRow],
        memo: _CheckedFiles | None,
        progress: Callable[[int, int], None] | None = None,
    ) -> list[str]:
        rows = list(rows)
        problems = []
        for k, row in enumerate(rows):
            for name, digest in row.files.items():
                path = self.trial_dir(row.id) / name
                key = f"{path.parent.name}/{name}"
                try:
                    st = path.stat()
                except FileNotFoundError:
                    problems.append(f"trial {row.id}: {name}: file is missing ({path})")
                    continue
                if memo is not None and memo.matches(key, st, digest):
                    continue
                if _sha256_file(path) != digest:
                    problems.append(
                        f"trial {row.id}: {name}: content differs from the recorded checksum (the sha256 "
                        f"in {INDEX}): changed, swapped, re-encoded or corrupt ({path})"
                    )
                elif memo is not None:
                    memo.add_file(key, st, digest)
            if progress is not None:
                progress(k + 1, len(rows))
        return problems

    def check_files(
        self, rows: Iterable[TrialRow] | None = None, progress: Callable[[int, int], None] | None = None
    ) -> None:
        """Check the files of ``rows`` (default: every trial) against the index's sha256.

        Files that matched before, unchanged since (size and modification time), are not read
        again. Raises:
            TrialDataError: naming each trial and file whose content differs or is missing.
        """
        memo = _CheckedFiles(self.root)
        try:
            problems = self._file_problems(self.trials() if rows is None else rows, memo, progress)
        finally:
            memo.save()
        if problems:
            more = (
                f" (and {len(problems) - 5} more; gripforce data verify {self.root} lists them)"
                if len(problems) > 5
                else ""
            )
            raise TrialDataError(
                f"{self.root}: {len(problems)} stored files do not match the index:\n  "
                + "\n  ".join(problems[:5])
                + more
            )

    def verify(self) -> list[str]:
        """Read every stored file again and check it against the sha256 in the index (no memo);
        returns one line per problem."""
        return self._file_problems(self.trials(), None)

    def fingerprint(self) -> str:
        """A sha256 over every trial's key, label and file checksums: equal data, equal fingerprint
        (a key holds the pull's direction where it is not z; the dataset's own schema version is
        hashed, so a version 1 dataset keeps the fingerprint its runs recorded)."""
        h = hashlib.sha256(f"schema {self.schema_version}\n".encode())
        stream = ", stream_sha256" if self.schema_version >= 3 else ""
        for r in self.conn.execute(
            f"SELECT config_key, status, label, left_sha256, right_sha256, pull_sha256{stream} FROM trials "
            "ORDER BY config_key"
        ):
            h.update(("|".join("" if v is None else str(v) for v in r) + "\n").encode())
        return h.hexdigest()

    def summary(self) -> dict[str, Any]:
        """Counts per part, status and split, each part's splits (its role), the pulls' label
        range and histogram in N, and the twists' range in N m (what ``data info`` prints)."""
        parts: dict[str, Counter[str]] = {}
        for part, status, n in self.conn.execute(
            "SELECT part, status, COUNT(*) FROM trials GROUP BY part, status"
        ):
            parts.setdefault(part, Counter())[status] = n
        statuses = Counter({s.value: 0 for s in TrialStatus})
        for c in parts.values():
            statuses.update(c)
        pulls_only = " AND pull != 'twist'" if self.schema_version >= 2 else ""  # a twist's F_max is in N m
        lo, hi, mean, n_ok = self.conn.execute(
            "SELECT MIN(f_max_n), MAX(f_max_n), AVG(f_max_n), COUNT(*) FROM trials WHERE status = 'ok'"
            + pulls_only
        ).fetchone()
        t_lo, t_hi, t_mean, n_twist = (
            self.conn.execute(
                "SELECT MIN(f_max_n), MAX(f_max_n), AVG(f_max_n), COUNT(*) FROM trials WHERE status = 'ok' "
                "AND pull = 'twist'"
            ).fetchone()
            if pulls_only
            else (None, None, None, 0)
        )
        roles: dict[str, list[str]] = {}
        for part, split in self.conn.execute(
            "SELECT DISTINCT t.part, s.name FROM trials t JOIN splits s ON s.trial_id = t.id ORDER BY "
            "t.part, s.name"
        ):
            roles.setdefault(part, []).append(split)
        width = LABEL_BIN_N
        bins = [
            {"from_n": b * width, "to_n": (b + 1) * width, "trials": n}
            for b, n in self.conn.execute(
                "SELECT CAST(f_max_n / ? AS INTEGER) AS b, COUNT(*) FROM trials WHERE status = 'ok'"
                + pulls_only
                + " GROUP BY b ORDER BY b",
                (width,),
            )
        ]
        pulls = (
            dict(
                self.conn.execute("SELECT pull, COUNT(*) FROM trials GROUP BY pull ORDER BY pull").fetchall()
            )
            if self.schema_version >= 2
            else {"z": len(self)}
        )
        return {
            "path": str(self.root),
            "schema_version": self.schema_version,
            "by_pull": {k: v for k, v in pulls.items() if v},
            "rig": self.meta.rig,
            "sensors": self.meta.sensors.model_dump(),
            "gripper": self.meta.rig_description.get("gripper"),
            "grip_force_map": self.meta.rig_description.get("grip_force_map"),
            "image_size": [self.meta.image_width, self.meta.image_height],
            "trials": len(self),
            "by_status": dict(statuses),
            "by_part": {
                p: {s.value: c.get(s.value, 0) for s in TrialStatus} for p, c in sorted(parts.items())
            },
            "by_split": self.splits(),
            "label_range_n": None if n_ok == 0 else {"min": lo, "max": hi, "mean": mean, "n": n_ok},
            "twist_range_nm": None
            if n_twist == 0
            else {"min": t_lo, "max": t_hi, "mean": t_mean, "n": n_twist},
            "label_histogram": bins,
            "roles": {p: roles.get(p, []) for p in sorted(parts)},
            "label_params": self.meta.labels.model_dump(),
            "twist_label_params": None
            if self.meta.twist_labels is None
            else self.meta.twist_labels.model_dump(),
            "streams": self._streams_summary(),
            "fingerprint": self.fingerprint(),
        }

    def _streams_summary(self) -> dict[str, Any] | None:
        """How many trials hold a frame stream, at what rate and size (None: none do)."""
        if self.schema_version < 3:
            return None
        n = self.conn.execute("SELECT COUNT(*) FROM trials WHERE stream_sha256 IS NOT NULL").fetchone()[0]
        if not n:
            return None
        return {"trials": n, "rate_hz": self.meta.stream_rate_hz, "size": list(self.meta.stream_size or ())}
