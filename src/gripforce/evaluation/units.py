"""A run scored on sensor units it never saw (``gripforce bench units``): the campaign's
unseen-part trials recorded again on other simulated units (another ``rig.unit_seed``: the
same grips and labels, other images), and the run's unseen-part RMSE on each beside its own
unit's and the baselines on the same trials (which see no image, so they score every unit
alike)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from gripforce.data import Dataset
from gripforce.errors import ConfigError
from gripforce.evaluation.evaluate import evaluate_run, summarize
from gripforce.experiment.campaign import Campaign, SimulatedRigConfig
from gripforce.runs import Run
from gripforce.runs.results import SplitKind, SplitResult

__all__ = ["units_bench"]


def _row(unit: str, seed: int, split: SplitResult, data: Path) -> dict[str, Any]:
    return {
        "unit": unit,
        "unit_seed": seed,
        "rmse_n": split.rmse_n,
        "baselines": {b: v.rmse_n for b, v in split.baselines.items()},
        "baseline_names": {b: v.what for b, v in split.baselines.items()},
        "noise_floor_rmse_n": split.label_noise_floor.rmse_n if split.label_noise_floor else None,
        "trials": split.trials,
        "data": str(data),
    }


def units_bench(
    run: Path,
    campaign: Campaign,
    unit_seeds: list[int],
    out: Path,
    say: Callable[[str], None] = lambda _: None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """The run's unseen-part RMSE on its own unit (its dataset) and on each unit of
    ``unit_seeds``, recorded into ``out/unit-<seed>`` (resumable). Other units are drawn from
    the campaign's ``rig.sim.optics.units`` where it has a spread, else from
    :meth:`~gripforce.sim.config.UnitRange.typical`.

    Raises:
        ConfigError: the campaign is not the one that recorded the run's dataset, or not simulated.
    """
    from gripforce.experiment.runner import run_campaign
    from gripforce.sim.config import SimConfig, UnitRange

    if not isinstance(campaign.rig, SimulatedRigConfig):
        raise ConfigError("bench units: the campaign's rig is real; units are drawn on the simulated rig")
    record = Run.open(run).record
    data = Path(record.dataset)
    with Dataset.open(data) as ds:
        recorded = ds.meta.campaign.get("fingerprint")
    if recorded != campaign.fingerprint():
        raise ConfigError(
            f"bench units: {data} was recorded by another campaign (fingerprint {str(recorded)[:12]}, this "
            f"one {campaign.fingerprint()[:12]}); give the campaign file that recorded the run's dataset"
        )
    own_seed = campaign.rig.seed if campaign.rig.unit_seed is None else campaign.rig.unit_seed
    clash = [s for s in unit_seeds if s == own_seed]
    if clash or not unit_seeds:
        raise ConfigError(
            f"--unit-seed {clash or '(none)'}: give seeds of other units than the run's own ({own_seed})"
        )
    sim = dict(campaign.rig.sim)
    spread = SimConfig.model_validate(sim).optics.units
    if not spread.spread:
        sim["optics"] = {**sim.get("optics", {}), "units": UnitRange.typical().model_dump(mode="json")}
    say(f"own unit (seed {own_seed}): scoring {run} on {data}")
    rows = [_row("own", own_seed, _unseen(run, data), data)]
    for i, seed in enumerate(unit_seeds):
        dest = out / f"unit-{seed}"
        rig = campaign.rig.model_copy(update={"unit_seed": seed, "sensor_units": 1, "sim": sim})
        other = campaign.model_copy(update={"rig": rig, "name": f"{campaign.name}-unit-{seed}"})
        other.source = campaign.source
        say(f"unit {i + 1}/{len(unit_seeds)} (seed {seed}): recording the unseen parts' trials -> {dest}")
        run_campaign(
            other,
            dest,
            roles=("validation",),
            progress=(lambda _t, _s, k, n: progress(k, n)) if progress is not None else None,
        )
        _same_labels(data, dest)
        rows.append(_row(f"unit {seed}", seed, _unseen(run, dest), dest))
    return rows


def _same_labels(own: Path, other: Path) -> None:
    """The other unit's trials carry the labels of the same grips on the run's own unit: only
    the images may differ. The simulated F/T noise is drawn after the frames from the trial's
    one random stream, so this holds while every unit's rendering draws as many numbers."""
    with Dataset.open(own) as a, Dataset.open(other) as b:
        labels = {r.grip.key: r.outcome.f_max_n for r in a.trials(split="validation")}
        differ = [r.grip.key for r in b.trials() if labels.get(r.grip.key) != r.outcome.f_max_n]
    if differ:
        raise ConfigError(
            f"bench units: {other}: {len(differ)} trials' labels differ from the same grips' in {own} "
            f"(e.g. {differ[0]}): the units would not be compared on the same labels"
        )


def _unseen(run: Path, data: Path) -> SplitResult:
    unseen = summarize(evaluate_run(run, data)).split(SplitKind.UNSEEN)
    if unseen is None:
        raise ConfigError(f"{data}: no unseen-part trials (split 'validation') to score the run on")
    return unseen
