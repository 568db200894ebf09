"""Recompute every label of a dataset from its stored pull logs (``gripforce label``)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from gripforce.data.store import Dataset, LabelChange
from gripforce.labels import LabelParams, label_pull

__all__ = ["RelabelReport", "relabel"]


@dataclass
class RelabelReport:
    """What :func:`relabel` found and changed."""

    examined: int = 0
    changed: int = 0
    skipped_fault: int = 0
    """Trials that ended in a device fault: their logs are not labels."""
    transitions: Counter[str] = field(default_factory=Counter)
    """'old status -> new status' -> count, over changed trials."""


def _same(a: float | None, b: float | None, tol: float = 1e-9) -> bool:
    if a is None or b is None:
        return a is b
    return abs(a - b) <= tol


def relabel(ds: Dataset, params: LabelParams, dry_run: bool = False) -> RelabelReport:
    """Label every trial's pull log again with ``params``; only labels change, never files.

    Old labels go to the dataset's label history; the dataset's label parameters become ``params``.
    """
    report = RelabelReport()
    changes = []
    for row in ds.trials():
        if row.outcome.fault is not None or "pull.npz" not in row.files:
            report.skipped_fault += 1
            continue
        report.examined += 1
        log = ds.pull(row.id)
        new = label_pull(log.t, log.f_des, log.f_z, params)
        old = row.outcome
        if (
            new.status is old.status
            and _same(new.f_max_n, old.f_max_n)
            and _same(new.t_slip_s, old.t_slip_s)
            and _same(new.label, old.label)
        ):
            continue
        report.changed += 1
        report.transitions[f"{old.status.value} -> {new.status.value}"] += 1
        changes.append(LabelChange(row.id, new.status, new.f_max_n, new.t_slip_s, new.label, new.reason))
    if not dry_run:
        ds.update_labels(changes, params.epsilon_n)
        if ds.meta.labels != params:
            ds.set_label_params(ds.meta.model_copy(update={"labels": params}))
    return report
