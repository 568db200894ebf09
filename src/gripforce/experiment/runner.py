"""The campaign runner: the paper's steps 1-5 for every planned trial, resumable.

Per trial: move to the grip pose, grip at F_G (the gripper must report HOLDING), record both
images, pull, release, retreat, label, commit the trial (atomically, see data/store.py).
A trial is recorded once it is complete; a configuration already in the dataset is skipped,
so the same command resumes an interrupted campaign with no trial lost or written twice.

A device fault during a trial stops force mode (``run_pull`` does so on every exit path),
releases the gripper, records the trial as failed with the reason, and the campaign goes on or
stops as the campaign says.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from gripforce import __version__
from gripforce.data.records import TrialOutcome
from gripforce.data.schema import DatasetMeta
from gripforce.data.store import Dataset
from gripforce.errors import DatasetError, GripforceError
from gripforce.experiment.campaign import Campaign, PlannedTrial
from gripforce.experiment.pull import run_pull
from gripforce.experiment.rigs import Rig, open_rig
from gripforce.labels import TrialStatus, label_pull
from gripforce.rig.base import DeviceError, GripPoseCommand, SafetyState

__all__ = ["CampaignReport", "open_campaign_dataset", "run_campaign"]


@dataclass
class CampaignReport:
    planned: int = 0
    already_done: int = 0
    recorded: dict[str, int] = field(default_factory=lambda: {s.value: 0 for s in TrialStatus})
    faults: list[str] = field(default_factory=list)
    stopped_early: str | None = None


def open_campaign_dataset(out: Path, campaign: Campaign, rig: Rig) -> Dataset:
    """Create the dataset for a campaign, or reopen it to resume; refuse one of another campaign."""
    fingerprint = campaign.fingerprint()
    if (out / "index.sqlite").exists():
        ds = Dataset.open(out, writable=True)
        stored = ds.meta.campaign.get("fingerprint")
        if stored != fingerprint:
            name = ds.meta.campaign.get("name", "?")
            ds.close()
            raise DatasetError(
                f"{out}: holds trials of another campaign ('{name}', fingerprint {str(stored)[:12]}); this one is "
                f"'{campaign.name}' ({fingerprint[:12]}). Use another --out, or the campaign file that made it."
            )
        return ds
    w, h = (campaign.rig.image_size[0], campaign.rig.image_size[1])
    meta = DatasetMeta(
        name=campaign.name, rig=campaign.rig.kind, rig_description=rig.description, image_width=w, image_height=h,
        logging_rate_hz=1.0 / rig.arm.period_s, labels=campaign.labels,
        campaign={"name": campaign.name, "fingerprint": fingerprint, "gripforce": __version__,
                  "config": campaign.model_dump(mode="json")},
    )
    return Dataset.create(out, meta)


def _one_trial(rig: Rig, trial: PlannedTrial, campaign: Campaign, ds: Dataset) -> TrialStatus:
    g = trial.grip
    images = None
    try:
        rig.arm.move_to(GripPoseCommand(g.part, g.face, g.y_mm, g.z_mm, g.theta_deg))
        state = rig.gripper.grip(g.grip_force_n, campaign.grip.width_mm, campaign.grip.speed_mm_s)
        if state.state != "HOLDING":
            raise DeviceError(f"gripper reports {state.state} after the grip, not HOLDING")
        images = rig.left.read().image, rig.right.read().image
        result = run_pull(rig.arm, campaign.profile, campaign.limits)
    except GripforceError as exc:  # device faults and grips the pad cannot make
        _make_safe(rig)
        seed = getattr(rig.world, "current_seed", None)
        left, right = images if images is not None else (None, None)
        outcome = TrialOutcome(TrialStatus.FAILED, fault=f"{type(exc).__name__}: {exc}", seed=seed)
        ds.append(g, outcome, left, right, None, splits=(trial.role,))
        raise _Fault(str(exc)) from exc
    except BaseException:
        _make_safe(rig)
        raise
    true_slip = rig.world.grip.slip_force_n if rig.world is not None else None
    seed = rig.world.current_seed if rig.world is not None else None
    _make_safe(rig)
    lab = label_pull(result.log.t, result.log.f_des, result.log.f_z, campaign.labels)
    outcome = TrialOutcome(lab.status, lab.f_max_n, lab.t_slip_s, lab.label, lab.reason, seed=seed, true_slip_force_n=true_slip)
    ds.append(g, outcome, images[0], images[1], result.log, splits=(trial.role,))
    return lab.status


class _Fault(Exception):
    pass


def _make_safe(rig: Rig) -> None:
    """Force mode off, gripper open, arm away; each step tried even if another fails."""
    for step in (rig.arm.stop_force_mode, rig.gripper.release, rig.arm.retreat):
        try:
            step()
        except Exception:  # noqa: BLE001 - making the rig safe must not stop at the first failure
            pass


def run_campaign(
    campaign: Campaign,
    out: Path,
    limit: int | None = None,
    shard: tuple[int, int] = (0, 1),
    progress: Callable[[PlannedTrial, TrialStatus | None, int, int], None] | None = None,
    rig: Rig | None = None,
) -> CampaignReport:
    """Run (or resume) the campaign's trials of this shard into ``out``; at most ``limit`` new ones."""
    i, n = shard
    plan = [t for k, t in enumerate(campaign.plan()) if k % n == i]
    report = CampaignReport(planned=len(plan))
    rig = rig or open_rig(campaign)
    with rig, open_campaign_dataset(out, campaign, rig) as ds:
        done = ds.keys()
        todo = [t for t in plan if t.grip.key not in done]
        report.already_done = len(plan) - len(todo)
        if limit is not None:
            todo = todo[:limit]
        rig.gripper.home()
        for k, trial in enumerate(todo):
            status: TrialStatus | None
            try:
                status = _one_trial(rig, trial, campaign, ds)
            except _Fault as fault:
                status = TrialStatus.FAILED
                report.faults.append(f"{trial.grip.key}: {fault}")
                safety = rig.arm.safety()
                if safety is not SafetyState.NORMAL:  # a person must clear it on the pendant
                    report.recorded[status.value] += 1
                    report.stopped_early = f"arm in safety state {safety.value} after: {fault}; clear it and rerun to resume"
                    break
                if campaign.on_fault == "stop":
                    report.recorded[status.value] += 1
                    report.stopped_early = f"device fault: {fault}"
                    break
            report.recorded[status.value] += 1
            if progress is not None:
                progress(trial, status, k + 1, len(todo))
    return report
