"""The learned slip monitor: a small network scores each frame pair's features; SLIP when the
score stays above its threshold.

The network (``SlipModel``: the features standardised, one tanh hidden layer, a logistic output)
scores the vector ``features.GripFeatures`` makes of each frame pair; SLIP is raised when the
score exceeds ``threshold`` for ``hold_frames`` frames in a row. It is fitted with trial labels
only (``gripforce bench slip --method learned --fit``; ``learned_fit``), as the public slip set
labels trials, not frames. A model is a JSON file; the one gripforce ships
(``DEFAULT_MODEL``) was fitted on the 150 training trials of that set and nothing else.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from gripforce.config import ConfigModel, within
from gripforce.errors import GripforceError
from gripforce.monitor.features import FEATURE_SETS, FEATURES, GripWatch
from gripforce.monitor.markers import MonitorError
from gripforce.monitor.slip import MonitorFrame, MonitorParams, PairClock, State

__all__ = ["SlipModel", "LearnedMonitor", "DEFAULT_MODEL", "load_model", "MODEL_FORMAT"]

MODEL_FORMAT = "gripforce-slip-mlp/1"
DEFAULT_MODEL = Path(__file__).with_name("slip_model.json")
"""Fitted by ``gripforce bench slip --method learned --fit`` on the slip set's training trials
(amitparag/Incipient-Slip-Detection at 20a7945, BSD-2-Clause; docs/monitor.md)."""


class SlipModel(ConfigModel):
    """A fitted learned monitor: the network's weights and its SLIP rule."""

    format: str = MODEL_FORMAT
    """The file's format; a model of another is refused."""
    features: list[str]
    """The names of its inputs, in the order of ``features.FEATURES`` (all of them or a set of
    ``features.FEATURE_SETS``)."""
    window_frames: within(1, 10_000, int)
    """The features' window (frames)."""
    fps: within(1.0, 10_000.0)
    """The frame rate it was fitted at: the window and the hold are frames of it."""
    mean: list[float]
    scale: list[float]
    """The inputs are standardised as (x - mean) / scale."""
    hidden_weights: list[list[float]]
    """(hidden, features); empty for a logistic model without a hidden layer."""
    hidden_bias: list[float]
    out_weights: list[float]
    out_bias: float
    threshold: within(0.0, 1.0)
    """SLIP when the score (0..1) exceeds this ..."""
    hold_frames: within(1, 10_000, int)
    """... for this many frames in a row."""
    fitted_on: dict[str, Any] = Field(default_factory=dict)
    """What it was fitted on and how it scored there (the trials, the cross-validation)."""

    @field_validator("format")
    @classmethod
    def _known(cls, value: str) -> str:
        if value != MODEL_FORMAT:
            raise ValueError(f"'{value}': this gripforce reads {MODEL_FORMAT} models")
        return value

    @model_validator(mode="after")
    def _shapes(self) -> SlipModel:
        n = len(self.features)
        unknown = [f for f in self.features if f not in FEATURES]
        if unknown or not n:
            named = ", ".join(unknown[:3]) or "none"
            raise ValueError(f"the model was fitted on features this gripforce does not make ({named})")
        if self.features != [f for f in FEATURES if f in self.features]:
            raise ValueError("the inputs must be named in the order of gripforce.monitor.features.FEATURES")
        if len(self.mean) != n or len(self.scale) != n or min(self.scale) <= 0:
            raise ValueError(f"mean, scale: must hold {n} numbers each, scale above 0")
        if self.hidden_weights:
            if any(len(row) != n for row in self.hidden_weights) or len(self.hidden_bias) != len(
                self.hidden_weights
            ):
                raise ValueError(f"hidden_weights: must be (hidden, {n}), hidden_bias (hidden,)")
            if len(self.out_weights) != len(self.hidden_weights):
                raise ValueError("out_weights: one a hidden unit")
        elif len(self.out_weights) != n:
            raise ValueError(f"out_weights: must hold {n} numbers without a hidden layer")
        return self

    def scores(self, x: np.ndarray) -> np.ndarray:
        """The score (0..1) of each row of ``x`` ((frames, FEATURES): whole vectors; the model
        takes its inputs from them)."""
        columns = _columns(tuple(self.features))
        z = (np.asarray(x, np.float64)[:, columns] - np.asarray(self.mean)) / np.asarray(self.scale)
        if self.hidden_weights:
            z = np.tanh(z @ np.asarray(self.hidden_weights).T + np.asarray(self.hidden_bias))
        return 1.0 / (1.0 + np.exp(-(z @ np.asarray(self.out_weights) + self.out_bias)))

    def save(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.model_dump(mode="json"), indent=1) + "\n", encoding="utf-8")
        return path


@lru_cache(maxsize=16)
def _columns(names: tuple[str, ...]) -> list[int]:
    return [FEATURES.index(f) for f in names]


def load_model(path: Path | None = None) -> SlipModel:
    """The model at ``path`` (default: the one gripforce ships), checked."""
    path = DEFAULT_MODEL if path is None else Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise GripforceError(f"{path}: no such slip model file") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GripforceError(f"{path}: not a slip model (JSON): {exc}") from None
    try:
        return SlipModel.model_validate(doc)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "the model"
        raise GripforceError(f"{path}: {where}: {first['msg'].removeprefix('Value error, ')}") from None


class LearnedMonitor:
    """Watches two jaws' tactile streams with a fitted :class:`SlipModel`.

    The same interface as :class:`~gripforce.monitor.SlipMonitor`: :meth:`update` takes a frame
    pair (RGB, one size) and answers a :class:`MonitorFrame`. It arms once both gels have
    settled (``params``' settle_s and still_px), or at the pair after :meth:`arm`; SLIP, once
    raised, stays raised until :meth:`arm` or :meth:`rearm`; :meth:`disarm` stops the watch until
    either (the pairs after it are answered ``disarmed``). Each answer once armed carries the
    model's score (``slip_score``). Of ``params`` only the settling, shear and marker settings
    count: the SLIP rule is the model's.
    """

    def __init__(
        self, fps: float, model: SlipModel | None = None, params: MonitorParams | None = None
    ) -> None:
        if not (fps > 0 and np.isfinite(fps)):
            raise MonitorError(f"fps: {fps!r}: must be a finite number above 0")
        self.model = model = model or load_model()
        if abs(fps - model.fps) > 0.05 * model.fps:
            raise MonitorError(
                f"fps: {fps:g}: the learned model was fitted at {model.fps:g} fps (its window and hold "
                "are frames of it); record at that rate or fit a model at yours"
            )
        self.fps = float(fps)
        image = any(f not in FEATURE_SETS["markers"] for f in model.features)
        self._watch = GripWatch(fps, model.window_frames, params, image)
        self._over = 0
        self._slip_since: float | None = None
        self._disarmed = False
        self._clock = PairClock(self.fps)

    def arm(self, left: np.ndarray | None = None, right: np.ndarray | None = None) -> None:
        """The next pair is the grip's reference (clears SLIP). The frames are not needed: the
        arguments are taken for the classical monitor's interface and ignored."""
        self._watch.arm()
        self._over = 0
        self._slip_since = None
        self._disarmed = False

    def rearm(self) -> None:
        """Forgets the grip: waits for the gels to settle again and arms then (clears SLIP)."""
        self._forget(disarmed=False)

    def disarm(self) -> None:
        """Forgets the grip and stops watching (clears SLIP), as the classical monitor's
        :meth:`~gripforce.monitor.SlipMonitor.disarm`: until :meth:`arm` or :meth:`rearm`."""
        self._forget(disarmed=True)

    def _forget(self, disarmed: bool) -> None:
        self._watch.rearm()
        self._over = 0
        self._slip_since = None
        self._disarmed = disarmed

    @property
    def armed(self) -> bool:
        return self._watch.armed

    def update(self, left: np.ndarray, right: np.ndarray, time_s: float | None = None) -> MonitorFrame:
        """The monitor's answer for the next frame pair; ``time_s`` as the classical monitor's
        (:meth:`~gripforce.monitor.SlipMonitor.update`)."""
        t = self._clock.time(time_s)
        index = self._clock.index
        if self._disarmed:
            return MonitorFrame(index, t, "disarmed", None, None)
        seen = self._watch.update(left, right)
        if seen is None:
            return MonitorFrame(index, t, "waiting", None, None)
        states, x = seen
        score = float(self.model.scores(x[None])[0])
        self._over = self._over + 1 if score > self.model.threshold else 0
        if self._slip_since is None and self._over >= self.model.hold_frames:
            self._slip_since = t
        state: State = "slip" if self._slip_since is not None else "stick"
        return MonitorFrame(index, t, state, states, self._slip_since, slip_score=score)
