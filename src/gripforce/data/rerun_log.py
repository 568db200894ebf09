"""Trials as a Rerun recording: ``data show --rerun`` and ``acquire --rerun``.

One entity tree per trial, ``trials/<id>`` (the id zero-padded to six digits, so the trials
list in order):

- ``trials/<id>``: the grip configuration and the label as values (part, face, y_mm, z_mm,
  theta_deg, grip_force_n, status, f_max_n, t_slip_s, label), and ``trials/<id>/label`` the
  same in words;
- ``trials/<id>/images/left`` and ``.../right``: the image pair at grip time;
- ``trials/<id>/pull/f_z``, ``.../f_des`` (N) and ``.../z`` (mm): the pull log as time series
  on the ``pull_time`` timeline (seconds from the start of the pull); a twist's in N m and
  degrees; ``.../m_x`` (N m), the wrist's torque about the closing axis, where the log has it;
- ``trials/<id>/contact/left`` and ``.../right``: on the simulated rig, during ``acquire``, each
  jaw's solved contact (the penetration map p(x, y) in mm) as a depth image;
- ``trials/<id>/stream/left`` and ``.../right``: the pull's tactile frame stream, where the
  campaign recorded one, on the ``pull_time`` timeline (JPEG-compressed in the recording).

Everything is logged at ``trial`` = the trial's id (a sequence timeline), so the viewer steps
through a campaign trial by trial.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from gripforce.data.records import PullLog, TrialRow
from gripforce.data.store import Dataset
from gripforce.data.streams import FrameStream
from gripforce.errors import GripforceError, MissingPackageError

__all__ = ["TrialRecorder", "entity_of", "log_stored_trial", "watch_campaign"]

VIEWER = "viewer"
"""The ``--rerun`` target that streams to a Rerun viewer running on this machine."""


def _rerun() -> Any:
    try:
        import rerun
        import rerun.blueprint  # the viewer's default layout
    except ImportError as exc:
        raise MissingPackageError(
            f"Rerun recordings need the rerun-sdk package ({exc}): pip install 'gripforce[rerun]'"
        ) from None
    return rerun


def entity_of(trial_id: int) -> str:
    """The entity path of a trial's tree."""
    return f"trials/{trial_id:06d}"


class TrialRecorder:
    """A Rerun recording that trials are logged to.

    ``target`` is a new ``.rrd`` file to write (an existing one is never overwritten), ``viewer``
    for a Rerun viewer running on this machine (its default address), or a viewer's
    ``rerun+http://...`` address.
    """

    def __init__(self, target: str, application_id: str = "gripforce") -> None:
        rr = _rerun()
        self._rr = rr
        self.target = target
        self.rec = rr.RecordingStream(application_id)
        # the viewer opens on the pull's clock, where the logs are curves (on `trial` they are points)
        blueprint = rr.blueprint.Blueprint(rr.blueprint.TimePanel(timeline="pull_time"))
        if target == VIEWER:
            self.rec.connect_grpc(default_blueprint=blueprint)
        elif target.startswith(("rerun+http://", "rerun+https://")):
            self.rec.connect_grpc(target, default_blueprint=blueprint)
        else:
            path = Path(target)
            if path.suffix != ".rrd":
                raise GripforceError(
                    f"--rerun {target}: must be a .rrd file to write, '{VIEWER}', or a viewer's "
                    "rerun+http:// address"
                )
            if path.exists():
                raise GripforceError(f"--rerun {target}: already exists; a recording is never overwritten")
            if not path.parent.is_dir():
                raise GripforceError(f"--rerun {target}: folder {path.parent} does not exist")
            self.rec.save(path, default_blueprint=blueprint)
        self.logged = 0

    def log_trial(
        self,
        row: TrialRow,
        images: tuple[np.ndarray, np.ndarray] | None,
        pull: PullLog | None,
        contacts: Mapping[str, np.ndarray] | None = None,
        stream: FrameStream | None = None,
    ) -> None:
        """Log one trial: its values, image pair, pull log and frame stream where it has them,
        and the simulated contact maps (jaw -> penetration in mm, height x width) where given."""
        rr, rec = self._rr, self.rec
        base = entity_of(row.id)
        g, o = row.grip, row.outcome
        rec.set_time("trial", sequence=row.id)
        rec.set_time("pull_time", duration=0.0)
        rec.log(
            base,
            rr.AnyValues(
                part=g.part,
                face=g.face,
                y_mm=g.y_mm,
                z_mm=g.z_mm,
                theta_deg=g.theta_deg,
                grip_force_n=g.grip_force_n,
                repeat=g.repeat,
                pull=g.pull,
                status=o.status.value,
                f_max_n=o.f_max_n,
                t_slip_s=o.t_slip_s,
                label=o.label,
                splits=",".join(row.splits),
            ),
            static=True,
        )
        rec.log(f"{base}/label", rr.TextDocument(_label_text(row), media_type="text/markdown"), static=True)
        if images is not None:
            for jaw, image in zip(("left", "right"), images, strict=True):
                rec.log(f"{base}/images/{jaw}", rr.Image(image))
        for jaw, depth in (contacts or {}).items():
            # meter: depth units per metre; the map is in mm
            rec.log(f"{base}/contact/{jaw}", rr.DepthImage(np.asarray(depth, np.float32), meter=1000.0))
        if pull is not None and len(pull):
            times = rr.TimeColumn("pull_time", duration=pull.t)
            trial = rr.TimeColumn("trial", sequence=np.full(len(pull), row.id))
            series = [("f_z", pull.f_z), ("f_des", pull.f_des), ("z", pull.z)]
            if pull.m_x is not None:
                series.append(("m_x", pull.m_x))
            for name, values in series:
                rec.send_columns(
                    f"{base}/pull/{name}", indexes=[trial, times], columns=rr.Scalars.columns(scalars=values)
                )
        if stream is not None:
            for t, left, right in stream.pairs():
                rec.set_time("pull_time", duration=t)
                for jaw, frame in (("left", left), ("right", right)):
                    rec.log(f"{base}/stream/{jaw}", rr.Image(frame).compress(jpeg_quality=95))
        self.logged += 1

    def close(self) -> None:
        """Flush and close the recording (the file is complete only after this)."""
        self.rec.flush()
        self.rec.disconnect()

    def __enter__(self) -> TrialRecorder:
        return self

    def __exit__(self, *exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.close()


def log_stored_trial(
    rec: TrialRecorder, ds: Dataset, row: TrialRow, contacts: Mapping[str, np.ndarray] | None = None
) -> None:
    """Log trial ``row`` of ``ds`` as it is stored (images and log where it has them)."""
    images = ds.images(row.id) if {"left.png", "right.png"} <= set(row.files) else None
    pull = ds.pull(row.id) if "pull.npz" in row.files else None
    rec.log_trial(row, images, pull, contacts, ds.stream(row.id))


def watch_campaign(rec: TrialRecorder) -> Callable[[Dataset, Any, Any], None]:
    """The runner's ``watch`` hook that logs each trial as it is recorded, with the simulated
    rig's contact maps of that trial's grip where the rig has them."""

    def watch(ds: Dataset, trial: Any, rig: Any) -> None:
        grip = getattr(getattr(rig, "world", None), "last_grip", None)
        contacts = None if grip is None else {side: c.penetration_mm for side, c in grip.contacts.items()}
        log_stored_trial(rec, ds, ds.trial_of_key(trial.grip.key), contacts)

    return watch


def _label_text(row: TrialRow) -> str:
    g, o, d = row.grip, row.outcome, row.grip.direction
    lines = [
        f"**trial {row.id}**: {g.part} {g.face}, y {g.y_mm:g} mm, z {g.z_mm:g} mm, "
        f"theta {g.theta_deg:g} deg, F_G {g.grip_force_n:g} N"
        + ("" if g.pull == "z" else f", {g.direction.phrase}"),
        "",
        f"**{o.status.value}**"
        + ("" if o.f_max_n is None else f": {d.peak} {o.f_max_n:.{d.digits}f} {d.unit}")
        + (f", T_slip {o.t_slip_s:.2f} s" if o.t_slip_s is not None else "")
        + (f", label {o.label:.4f}" if o.label is not None else ""),
    ]
    if o.fault or o.reason:
        lines += ["", o.fault or o.reason]
    return "\n".join(lines)
