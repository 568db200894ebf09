"""The on-disk schema of a dataset's ``index.sqlite`` (described for people in docs/dataset.md).

Bump :data:`SCHEMA_VERSION` on any change a reader of the old layout would misread, and add a
migration note to docs/dataset.md.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from gripforce.config import ConfigModel, positive
from gripforce.errors import DatasetError
from gripforce.labels import LabelParams
from gripforce.legacy import migrate_dataset_meta
from gripforce.sensors import JawSensors

__all__ = ["SCHEMA_VERSION", "READABLE_VERSIONS", "DatasetMeta", "DDL"]

SCHEMA_VERSION = 3
"""The layout this release writes: 2 added each trial's pull direction (``trials.pull``), 3 the
checksum of its tactile frame stream (``trials.stream_sha256``, ``stream.npz``)."""

READABLE_VERSIONS = (1, 2, 3)
"""The layouts this release reads. A version 1 dataset holds pulls along z only (it has no
``pull`` column) and stays version 1: it takes more z pulls, and refuses other directions. A
version 2 dataset stays version 2: it takes more trials, and refuses frame streams."""


class DatasetMeta(ConfigModel):
    """Dataset-wide metadata, stored as JSON in the ``meta`` table."""

    @model_validator(mode="before")
    @classmethod
    def _legacy(cls, data: Any) -> Any:
        return migrate_dataset_meta(data) if isinstance(data, dict) else data

    name: str = Field("dataset", description="A person's name for the dataset.")
    rig: Literal["simulated", "real"] = Field("simulated", description="Which rig recorded it.")
    rig_description: dict[str, Any] = Field(
        default_factory=dict, description="Devices, addresses, simulator version and constants."
    )
    sensors: JawSensors = Field(
        default_factory=JawSensors, description="Each jaw's tactile sensor model (docs/sensors.md)."
    )
    image_width: positive(int) = Field(640, description="Width of every stored tactile image, px.")
    image_height: positive(int) = Field(480, description="Height of every stored tactile image, px.")
    logging_rate_hz: positive() = Field(500.0, description="Rate of the pull logs, Hz.")
    labels: LabelParams = Field(
        default_factory=LabelParams, description="The rule the stored labels were computed with."
    )
    twist_labels: LabelParams | None = Field(
        None,
        description="The rule the twists' labels were computed with, in N m (None: the dataset holds no "
        "twists).",
    )
    campaign: dict[str, Any] = Field(
        default_factory=dict, description="The campaign config that produced the trials."
    )
    stream_rate_hz: positive() | None = Field(
        None, description="The rate of the pulls' tactile frame streams, Hz (None: the dataset records none)."
    )
    stream_size: tuple[positive(int), positive(int)] | None = Field(
        None, description="The frames' size (w, h) in the pulls' frame streams, px (None: none recorded)."
    )
    units: dict[str, str] = Field(
        default_factory=lambda: {
            "y_mm": "mm",
            "z_mm": "mm",
            "theta_deg": "deg",
            "grip_force_n": "N",
            "f_max_n": "N",
            "t_slip_s": "s",
            "true_slip_force_n": "N",
            "true_lever_mm": "mm",
            "pull.t": "s",
            "pull.f_des": "N",
            "pull.f_z": "N",
            "pull.z": "mm",
            "pull": "z, y, twist, or deg from +y towards +z",
            "stream.t": "s, on the pull log's clock",
            "twist": "f_max_n, true_slip_force_n, pull.f_des and pull.f_z in N m, pull.z in deg",
        },
        description="Unit of every column and logged array.",
    )

    def rule(self, pull: str) -> LabelParams:
        """The label rule of the trials along ``pull``: :attr:`twist_labels` for the twist (in N m),
        else :attr:`labels`.

        Raises:
            DatasetError: twists asked of a dataset recorded without a twist rule.
        """
        if pull != "twist":
            return self.labels
        if self.twist_labels is None:
            raise DatasetError(f"dataset '{self.name}': records no label rule for twists (it holds none)")
        return self.twist_labels


DDL = """
CREATE TABLE meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE trials (
    id                INTEGER PRIMARY KEY AUTOINCREMENT,
    config_key        TEXT NOT NULL UNIQUE,
    part              TEXT NOT NULL,
    face              TEXT NOT NULL,
    y_mm              REAL NOT NULL,
    z_mm              REAL NOT NULL,
    theta_deg         REAL NOT NULL,
    grip_force_n      REAL NOT NULL CHECK (grip_force_n > 0),
    repeat            INTEGER NOT NULL DEFAULT 0,
    pull              TEXT NOT NULL DEFAULT 'z',
    status            TEXT NOT NULL CHECK (status IN ('ok', 'no-slip-before-cap', 'failed')),
    reason            TEXT NOT NULL DEFAULT '',
    fault             TEXT,
    f_max_n           REAL,
    t_slip_s          REAL,
    label             REAL CHECK (label IS NULL OR (label >= 0 AND label <= 1)),
    label_epsilon_n   REAL,
    seed              INTEGER,
    true_slip_force_n REAL,
    true_lever_mm     REAL,
    left_sha256       TEXT,
    right_sha256      TEXT,
    pull_sha256       TEXT,
    stream_sha256     TEXT,
    created_at        TEXT NOT NULL,
    CHECK ((status = 'ok') = (label IS NOT NULL))
);
CREATE INDEX trials_part_status ON trials (part, status);
CREATE TABLE splits (
    name     TEXT NOT NULL,
    trial_id INTEGER NOT NULL REFERENCES trials (id),
    PRIMARY KEY (name, trial_id)
);
CREATE TABLE label_history (
    trial_id        INTEGER NOT NULL REFERENCES trials (id),
    replaced_at     TEXT NOT NULL,
    status          TEXT NOT NULL,
    reason          TEXT NOT NULL,
    f_max_n         REAL,
    t_slip_s        REAL,
    label           REAL,
    label_epsilon_n REAL
);
"""
