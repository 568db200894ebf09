"""What one trial is: its grip configuration, its outcome, its pull log."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gripforce.errors import ConfigError, DatasetError, TrialDataError
from gripforce.labels import TrialStatus
from gripforce.wrench import PullDirection

__all__ = ["GripConfig", "TrialOutcome", "PullLog", "TrialRow"]


@dataclass(frozen=True)
class GripConfig:
    """One grip configuration c = (part, face, grip pose, F_G) of the campaign grid, and the
    direction it is pulled in.

    The pose is the centre between the jaws in the part's frame: ``y_mm`` and ``z_mm`` in mm,
    ``theta_deg`` the rotation about the jaws' closing axis x in degrees. ``repeat`` tells
    repeated trials of the same configuration apart. ``pull`` is the pull's direction in the
    contact plane (:class:`gripforce.wrench.PullDirection`: ``z``, the paper's pull; ``y``; or an
    angle in degrees from +y towards +z), kept in its canonical name.
    """

    part: str
    face: str
    y_mm: float
    z_mm: float
    theta_deg: float
    grip_force_n: float
    repeat: int = 0
    pull: str = "z"

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "pull", PullDirection.parse(self.pull).name)
        except ConfigError as exc:
            raise DatasetError(f"grip config: pull = {self.pull!r}: {exc}") from None
        for name in ("part", "face"):
            value = getattr(self, name)
            if not value or "/" in value:
                raise DatasetError(f"grip config: {name} = {value!r}: must be a non-empty name without '/'")
        for name in ("y_mm", "z_mm", "theta_deg", "grip_force_n"):
            if not math.isfinite(getattr(self, name)):
                raise DatasetError(f"grip config: {name} = {getattr(self, name)}: must be finite")
        if self.grip_force_n <= 0:
            raise DatasetError(f"grip config: grip_force_n = {self.grip_force_n}: must be > 0")
        if self.repeat < 0:
            raise DatasetError(f"grip config: repeat = {self.repeat}: must be >= 0")

    @property
    def direction(self) -> PullDirection:
        """The pull's direction (``pull`` parsed)."""
        return PullDirection.parse(self.pull)

    @property
    def key(self) -> str:
        """A canonical text key: equal for equal configurations (to 1 µm, 0.001°, 1 mN), with the
        pull's direction where it is not z (:attr:`PullDirection.key_part`)."""
        part = self.direction.key_part
        pull = f"/{part}" if part else ""
        return (
            f"{self.part}/{self.face}/y{self.y_mm:+.3f}/z{self.z_mm:+.3f}"
            f"/th{self.theta_deg:+.3f}/F{self.grip_force_n:.3f}/r{self.repeat}{pull}"
        )


@dataclass(frozen=True)
class TrialOutcome:
    """What a trial found. ``label`` is set only when ``status`` is OK."""

    status: TrialStatus
    f_max_n: float | None = None
    t_slip_s: float | None = None
    label: float | None = None
    reason: str = ""
    fault: str | None = None
    """The device fault that ended the trial, if any (then ``status`` is FAILED)."""
    seed: int | None = None
    true_slip_force_n: float | None = None
    """Simulated rig only: the slip force of the contact model, for the label noise floor."""
    true_lever_mm: float | None = None
    """Simulated rig only, a pull along a translation: the contact model's lever of the pull's
    resultant at slip (mm; what :func:`gripforce.labels.pull_lever` reads from the log), for a
    lever run's noise floor."""

    def __post_init__(self) -> None:
        if (self.status is TrialStatus.OK) != (self.label is not None):
            raise DatasetError(
                f"trial outcome: status {self.status.value} with label {self.label}: only ok trials carry a "
                "label"
            )
        if self.label is not None and not 0.0 <= self.label <= 1.0:
            raise DatasetError(f"trial outcome: label = {self.label}: must be within 0..1")
        if self.fault is not None and self.status is not TrialStatus.FAILED:
            raise DatasetError(f"trial outcome: a device fault ({self.fault}) requires status failed")


@dataclass(frozen=True)
class PullLog:
    """The logged pull at the rig's rate: time (s), commanded and measured force (N), and the
    gripper's displacement z along the pull (mm, positive off the part); for a pull along a
    translation, also the wrist's torque about the closing axis (N m), where it was recorded."""

    t: np.ndarray
    f_des: np.ndarray
    f_z: np.ndarray
    z: np.ndarray
    rate_hz: float | None = None
    m_x: np.ndarray | None = None
    """The wrist's torque about the closing axis (N m): the pull's force times its lever about
    the axis (:func:`gripforce.labels.pull_lever`). None where the log has none (a twist, whose
    f_z is that torque, or a pull logged before the torque was)."""

    FIELDS = ("t", "f_des", "f_z", "z")

    def __post_init__(self) -> None:
        lengths = {}
        for name in self.FIELDS:
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.ndim != 1:
                raise DatasetError(f"pull log: {name} must be one-dimensional, got shape {arr.shape}")
            object.__setattr__(self, name, arr)
            lengths[name] = arr.size
        if self.m_x is not None:
            arr = np.asarray(self.m_x, dtype=np.float64)
            if arr.ndim != 1:
                raise DatasetError(f"pull log: m_x must be one-dimensional, got shape {arr.shape}")
            object.__setattr__(self, "m_x", arr)
            lengths["m_x"] = arr.size
        if len(set(lengths.values())) != 1:
            raise DatasetError(
                "pull log: arrays must have equal length, got "
                + ", ".join(f"{k}={v}" for k, v in lengths.items())
            )

    def __len__(self) -> int:
        return int(self.t.size)

    def to_bytes(self) -> bytes:
        """The ``pull.npz`` file content (uncompressed: the logs are small and read often)."""
        buf = io.BytesIO()
        extra: dict[str, np.ndarray | np.float64] = {}
        if self.rate_hz is not None:
            extra["rate_hz"] = np.float64(self.rate_hz)
        if self.m_x is not None:
            extra["m_x"] = self.m_x
        np.savez(buf, t=self.t, f_des=self.f_des, f_z=self.f_z, z=self.z, **extra)
        return buf.getvalue()

    @classmethod
    def read(cls, path: Path, where: str) -> PullLog:
        """Read ``pull.npz``; ``where`` names the trial in errors."""
        if not path.is_file():
            raise TrialDataError(f"{where}: {path.name}: file is missing ({path})")
        try:
            with np.load(path, allow_pickle=False) as npz:
                missing = [k for k in cls.FIELDS if k not in npz.files]
                if missing:
                    raise TrialDataError(f"{where}: {path.name}: missing arrays {missing}")
                rate = float(npz["rate_hz"]) if "rate_hz" in npz.files else None
                m_x = npz["m_x"] if "m_x" in npz.files else None
                return cls(*(npz[k] for k in cls.FIELDS), rate_hz=rate, m_x=m_x)
        except TrialDataError:
            raise
        except DatasetError as exc:
            raise TrialDataError(f"{where}: {path.name}: {exc}") from None
        except Exception as exc:  # zipfile/numpy raise many kinds on a corrupt file
            raise TrialDataError(
                f"{where}: {path.name}: not a readable force log (corrupt?): {exc}"
            ) from None


@dataclass(frozen=True)
class TrialRow:
    """One committed trial as the index holds it."""

    id: int
    grip: GripConfig
    outcome: TrialOutcome
    created_at: str
    label_epsilon_n: float | None
    files: dict[str, str] = field(default_factory=dict)
    """Stored file name -> sha256 of its bytes."""
    splits: tuple[str, ...] = ()

    @property
    def status(self) -> TrialStatus:
        return self.outcome.status

    @property
    def complete(self) -> bool:
        """Whether it has both images and the pull log (a trial that failed before them has not)."""
        return {"left.png", "right.png", "pull.npz"} <= set(self.files)

    @property
    def part(self) -> str:
        return self.grip.part
