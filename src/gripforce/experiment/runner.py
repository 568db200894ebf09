"""The campaign runner: the paper's steps 1-5 for every planned trial, resumable.

Per trial: move to the grip pose, grip at F_G (the gripper must report HOLDING), record both
images, pull, release, retreat, label, commit the trial (atomically, see data/store.py).
A trial is recorded once it is complete; a configuration already in the dataset is skipped,
so the same command resumes an interrupted campaign with no trial lost or written twice.

``--limit N`` takes the first N trials of the plan, so the same command ends with exactly N
after any number of interruptions.

Safety (docs/rig.md, "Safe state"): before the first motion the arm must be still and normal,
and the gripper is recovered (a dead client's fast stop acknowledged) and homed open. Every
motion goes through the :class:`~gripforce.experiment.interlock.Interlock`: the arm moves only
while the jaws read back open. After every trial, faulted or not: force mode off, RELEASE, the
jaws confirmed open, then the retreat. A device fault during a trial is recorded as a failed
trial and the campaign goes on or stops as ``on_fault`` says; a part that may still be clamped,
an arm out of its normal state or an arm that cannot retreat ends the campaign at once.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from pathlib import Path

from gripforce import __version__
from gripforce.data.records import TrialOutcome
from gripforce.data.schema import DatasetMeta
from gripforce.data.store import Dataset
from gripforce.errors import DatasetError, GripforceError
from gripforce.experiment.campaign import Campaign, PlannedTrial
from gripforce.experiment.interlock import ClampedError, Interlock
from gripforce.experiment.open_rig import Rig, open_rig
from gripforce.experiment.plan_slice import PlanSlice
from gripforce.experiment.pull import run_pull
from gripforce.experiment.stream import stream_recorder
from gripforce.labels import TrialStatus, label_pull
from gripforce.rig.base import DeviceError, GripPoseCommand, SafetyState

__all__ = ["CampaignReport", "open_campaign_dataset", "run_campaign"]


@dataclass
class CampaignReport:
    planned: int = 0
    """Trials of this run's plan: the shard's, cut to ``--limit``."""
    shard_total: int = 0
    """Trials of the shard's whole plan."""
    already_done: int = 0
    recorded: dict[str, int] = field(default_factory=lambda: {s.value: 0 for s in TrialStatus})
    faults: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    """What the start-up found and cleared (a gripper's fast stop)."""
    stopped_early: str | None = None
    """Why the campaign ended before its plan, in words that tell the operator what to do."""


def _simulator_changes(stored: object, now: object, prefix: str = "") -> list[str]:
    """Dotted names of the simulator constants that differ between two config dumps (none
    for a real rig, whose description holds no ``sim``)."""
    if stored is None and now is None:
        return []
    if not (isinstance(stored, dict) and isinstance(now, dict)):
        return [prefix.rstrip(".") or "sim"] if stored != now else []
    out = []
    for key in sorted(set(stored) | set(now)):
        out += _simulator_changes(stored.get(key, "<absent>"), now.get(key, "<absent>"), f"{prefix}{key}.")
    return out


def open_campaign_dataset(out: Path, campaign: Campaign, rig: Rig) -> Dataset:
    """Create the dataset for a campaign, or reopen it to resume; refuse one of another campaign."""
    fingerprint = campaign.fingerprint()
    if Dataset.exists(out):
        ds = Dataset.open(out, writable=True)
        stored = ds.meta.campaign.get("fingerprint")
        if stored != fingerprint:
            name = ds.meta.campaign.get("name", "?")
            ds.close()
            raise DatasetError(
                f"{out}: holds trials of another campaign ('{name}', fingerprint {str(stored)[:12]}); this "
                "one is "
                f"'{campaign.name}' ({fingerprint[:12]}). Record into another folder, or use the campaign "
                "file that made it."
            )
        recorded = ds.meta.campaign.get("part_files_sha256")  # absent from datasets before session 29
        if isinstance(recorded, dict):
            now = campaign.part_file_digests()
            edited = sorted(n for n in set(recorded) | set(now) if recorded.get(n) != now.get(n))
            if edited:
                ds.close()
                raise DatasetError(
                    f"{out}: the part files of {', '.join(edited)} differ from those its trials were "
                    "recorded with (their sha256, with any mesh); resuming would mix two versions of a "
                    "part in one dataset. Restore the files, or record into another folder."
                )
        changed = _simulator_changes(ds.meta.rig_description.get("sim"), rig.description.get("sim"))
        if changed:
            ds.close()
            raise DatasetError(
                f"{out}: its trials come from a simulator with other constants ({', '.join(changed)}); "
                "resuming would mix "
                "two simulators in one dataset. Record into another folder (or remove this one to record it "
                "again)."
            )
        return ds
    w, h = (campaign.rig.image_size[0], campaign.rig.image_size[1])
    meta = DatasetMeta(
        name=campaign.name,
        rig=campaign.rig.kind,
        rig_description=rig.description,
        sensors=campaign.rig.jaw_sensors(),
        image_width=w,
        image_height=h,
        logging_rate_hz=1.0 / rig.arm.period_s,
        labels=campaign.labels,
        twist_labels=campaign.pull.twist.labels if "twist" in campaign.pull.directions else None,
        stream_rate_hz=None if campaign.pull.stream is None else campaign.pull.stream.rate_hz,
        stream_size=None if campaign.pull.stream is None else campaign.pull.stream.size,
        campaign={
            "name": campaign.name,
            "fingerprint": fingerprint,
            "part_files_sha256": campaign.part_file_digests(),
            "gripforce": __version__,
            "config": campaign.model_dump(mode="json"),
        },
    )
    return Dataset.create(out, meta)


def _one_trial(
    rig: Rig, lock: Interlock, trial: PlannedTrial, campaign: Campaign, ds: Dataset
) -> TrialStatus:
    """One trial, recorded; raises _Fault (recorded failed, rig safe) or _Stop (the campaign must end)."""
    g = trial.grip
    nominal = campaign.nominal_width_mm(g.part, g.face)
    images = result = None
    fault: GripforceError | None = None
    try:
        if nominal is not None:  # wide enough for this part before the approach
            lock.open_to(campaign.grip.opening_mm, campaign.grip.speed_mm_s)
        lock.move_to(GripPoseCommand(g.part, g.face, g.y_mm, g.z_mm, g.theta_deg))
        state = lock.grip(g.grip_force_n, nominal, campaign.grip.speed_mm_s)
        if state.state != "HOLDING":
            raise DeviceError(f"gripper reports {state.state} after the grip, not HOLDING")
        if nominal is not None and abs(state.width_mm - nominal) > campaign.rig.width_tolerance_mm:
            raise DeviceError(
                f"the gripper closed at {state.width_mm:.1f} mm on a part of nominal width {nominal:.1f} mm "
                f"(tolerance {campaign.rig.width_tolerance_mm:g} mm): wrong part or surface, or not seated?"
            )
        images = rig.left.read().image, rig.right.read().image
        plan = campaign.pull.stream
        recorder = None if plan is None else stream_recorder(rig, plan)
        if g.direction.twist:
            twist = campaign.pull.twist
            result = run_pull(rig.arm, twist.profile, twist.limits, g.direction, recorder)
        else:
            result = run_pull(rig.arm, campaign.profile, campaign.limits, g.direction, recorder)
    except ClampedError as exc:  # the interlock refused a motion: nothing moved
        raise _Stop(f"trial {g.key}: {exc}") from exc
    except GripforceError as exc:  # device faults, grips the pad cannot make, dead force signals
        fault = exc
    except BaseException:  # Ctrl-C and bugs: force mode off and the jaws open, nothing moves
        _leave_still(rig, lock, nominal)
        raise
    world = rig.world
    seed = getattr(world, "current_seed", None)
    true_slip = (  # the simulated contact's capacity along this trial's pull (eq. 3's slip force for z)
        world.grip.capacity_along(g.direction)
        if world is not None and world.grip is not None and fault is None
        else None
    )
    true_lever = (  # the simulated contact's lever of that pull's resultant, what the wrist's torque reads
        world.grip.lever_mm(g.direction) if true_slip is not None and not g.direction.twist else None
    )
    left, right = images if images is not None else (None, None)
    try:
        halted = _make_safe(rig, lock, nominal)
    except ClampedError as unsafe:
        reason = unsafe.why if fault is None else f"{type(fault).__name__}: {fault}; then {unsafe.why}"
        ds.append(
            g,
            TrialOutcome(TrialStatus.FAILED, fault=reason, seed=seed),
            left,
            right,
            None,
            splits=(trial.role,),
        )
        raise _Stop(
            f"trial {g.key}: {unsafe}",
            recorded=TrialStatus.FAILED,
            fault=None if fault is None else f"{g.key}: {fault}",
        ) from None
    if fault is not None:
        ds.append(
            g,
            TrialOutcome(TrialStatus.FAILED, fault=f"{type(fault).__name__}: {fault}", seed=seed),
            left,
            right,
            None,
            splits=(trial.role,),
        )
        if halted:
            raise _Stop(halted, recorded=TrialStatus.FAILED, fault=f"{g.key}: {fault}")
        raise _Fault(str(fault)) from fault
    lab = label_pull(
        result.log.t,
        result.log.f_des,
        result.log.f_z,
        campaign.pull.twist.labels if g.direction.twist else campaign.labels,
        passed_dz=result.stopped_by == "displacement",
        unit=g.direction.unit,
    )
    outcome = TrialOutcome(
        lab.status,
        lab.f_max_n,
        lab.t_slip_s,
        lab.label,
        lab.reason,
        seed=seed,
        true_slip_force_n=true_slip,
        true_lever_mm=true_lever,
    )
    ds.append(g, outcome, images[0], images[1], result.log, splits=(trial.role,), stream=result.stream)
    if halted:
        raise _Stop(halted, recorded=lab.status)
    return lab.status


class _Fault(Exception):
    """A trial failed and was recorded; the rig is safe (force mode off, jaws open, arm away)."""


class _Stop(Exception):
    """The campaign must end now, whatever ``on_fault`` says; the message tells the operator what to do."""

    def __init__(self, message: str, recorded: TrialStatus | None = None, fault: str | None = None) -> None:
        super().__init__(message)
        self.recorded, self.fault = recorded, fault


def _make_safe(rig: Rig, lock: Interlock, part_width_mm: float | None) -> str | None:
    """The safe-state sequence after every trial: force mode off, the jaws open and read back
    open, then the arm away. Raises ClampedError while the part may be clamped (nothing moves
    then); returns why the arm stayed where it is (the campaign must stop), or None."""
    try:
        rig.arm.stop_force_mode()
    except GripforceError as exc:  # releasing now could let force mode drive the arm off freely
        raise ClampedError(
            f"force mode could not be confirmed off ({exc}), so the jaws were not opened"
        ) from None
    lock.release(part_width_mm)
    try:
        safety = rig.arm.safety()
    except GripforceError as exc:
        return (
            f"the arm's safety state cannot be read ({exc}); the gripper is open. "
            "Check the arm, then rerun to resume"
        )
    if safety is not SafetyState.NORMAL:
        return (
            f"the arm is in {safety.value}; the gripper is open. "
            "Clear the stop on the pendant, then rerun the same command to resume"
        )
    try:
        lock.retreat()
    except GripforceError as exc:
        return (
            f"the arm could not retreat ({exc}); the gripper is open. "
            "Move the arm clear, then rerun to resume"
        )
    return None


def _leave_still(rig: Rig, lock: Interlock, part_width_mm: float | None) -> None:
    """On an interrupt: force mode off and the jaws open where that is safe; never a motion."""
    try:
        rig.arm.stop_force_mode()
        lock.release(part_width_mm)
    except Exception:
        pass


def _start(rig: Rig, lock: Interlock) -> str | None:
    """Before the first motion: the arm still and in its normal state, then the gripper's fast
    stop (if a dead client left one) acknowledged and the jaws homed open."""
    rig.arm.stop_force_mode()
    safety = rig.arm.safety()
    if safety is not SafetyState.NORMAL:
        raise _Stop(
            f"the arm is in {safety.value} before the first trial: nothing moved. Clear it on the pendant, "
            "then rerun the same command"
        )
    try:
        return lock.recover()
    except ClampedError as exc:
        raise _Stop(f"start-up: {exc}") from None


def run_campaign(
    campaign: Campaign,
    out: Path,
    part: PlanSlice | None = None,
    progress: Callable[[PlannedTrial, TrialStatus | None, int, int], None] | None = None,
    rig: Rig | None = None,
    roles: Collection[str] | None = None,
    watch: Callable[[Dataset, PlannedTrial, Rig], None] | None = None,
) -> CampaignReport:
    """Run (or resume) the trials of ``part`` of the plan (its shard, cut to its limit; default
    all) into ``out``; with ``roles``, only the planned trials of those roles (``validation``:
    the unseen parts' trials, the same ones the whole plan draws). ``watch`` is called after
    each trial is recorded, with the dataset, the trial and the rig (``acquire --rerun``)."""
    full = campaign.plan()
    if roles is not None:
        full = [t for t in full if t.role in roles]
    plan, shard_total = (part or PlanSlice()).select(full)
    report = CampaignReport(planned=len(plan), shard_total=shard_total)
    rig = rig or open_rig(campaign)
    with rig, open_campaign_dataset(out, campaign, rig) as ds:
        done = ds.keys()
        todo = [t for t in plan if t.grip.key not in done]
        report.already_done = len(plan) - len(todo)
        if not todo:
            return report
        lock = Interlock(rig.arm, rig.gripper, campaign.grip.opening_mm, campaign.grip.speed_mm_s)
        current: PlannedTrial | None = None  # the trial in progress, for `watch` on a stop
        try:
            found = _start(rig, lock)
            if found:
                report.notes.append(f"gripper: {found}")
            for k, trial in enumerate(todo):
                current = trial
                try:
                    status = _one_trial(rig, lock, trial, campaign, ds)
                except _Fault as fault:
                    status = TrialStatus.FAILED
                    report.faults.append(f"{trial.grip.key}: {fault}")
                    if campaign.on_fault == "stop":
                        report.recorded[status.value] += 1
                        report.stopped_early = f"device fault: {fault}"
                        if watch is not None:
                            watch(ds, trial, rig)
                        break
                report.recorded[status.value] += 1
                if watch is not None:
                    watch(ds, trial, rig)
                if progress is not None:
                    progress(trial, status, k + 1, len(todo))
        except _Stop as stop:
            if stop.recorded is not None:
                report.recorded[stop.recorded.value] += 1
                if watch is not None and current is not None:
                    watch(ds, current, rig)
            if stop.fault:
                report.faults.append(stop.fault)
            report.stopped_early = str(stop)
    return report
