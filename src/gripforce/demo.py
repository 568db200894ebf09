"""``gripforce demo``: the whole system once, on the simulated rig, in minutes on a laptop.

acquire (the demo campaign) -> train the SNN and the ResNet-18 with cross-validation ->
evaluate both on the unseen parts -> report -> export the served model to ONNX. Every step
resumes: rerunning the command after an interruption continues where it stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from gripforce.config import load_config
from gripforce.errors import GripforceError
from gripforce.runs.results import EvaluationReport, SplitKind

__all__ = ["DemoResult", "campaign_overrides", "run_demo", "shipped"]


def shipped(package: str, name: str) -> Path:
    """A YAML file shipped with gripforce."""
    return Path(str(resources.files(package) / name))


@dataclass
class DemoResult:
    """What the demo made: the dataset, each model's run and evaluation, the comparison, the served model."""

    data: Path
    runs: dict[str, Path]
    reports: dict[str, EvaluationReport]
    compare: Path
    served: Path
    onnx: Path


def campaign_overrides(sensor: str = "gelsight_r15", sensor_units: int = 1) -> dict[str, Any] | None:
    """The demo campaign's fields for another simulated sensor and several sensor units (drawn
    from :meth:`~gripforce.sim.config.UnitRange.typical`); None for the shipped campaign."""
    if sensor == "gelsight_r15" and sensor_units == 1:
        return None
    from gripforce.experiment.campaign import Campaign
    from gripforce.sim.config import UnitRange

    rig = Campaign.load(shipped("gripforce.campaigns", "demo.yaml")).rig.model_dump()
    name = "demo" + ("" if sensor == "gelsight_r15" else f"-{sensor.replace('_', '-')}")
    rig["sensor"] = sensor
    if sensor_units > 1:
        name += f"-{sensor_units}-units"
        optics = {**rig["sim"].get("optics", {}), "units": UnitRange.typical().model_dump(mode="json")}
        rig.update(sensor_units=sensor_units, sim={**rig["sim"], "optics": optics})
    return {"name": name, "rig": rig}


def run_demo(
    out: Path,
    say: Callable[[str], None],
    progress_factory: Callable[[], Any],
    campaign_overrides: dict[str, Any] | None = None,
    train_overrides: dict[str, Any] | None = None,
) -> DemoResult:
    """Run every step into ``out``; ``say`` prints a line, ``progress_factory`` gives a rich Progress.
    The overrides (fields of the campaign and of both training configs) scale it down for tests."""
    from gripforce.deploy.export import export_onnx
    from gripforce.evaluation.evaluate import evaluate_run
    from gripforce.evaluation.report import compare_runs, write_report
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.runner import run_campaign
    from gripforce.runs import Run
    from gripforce.training.config import TrainConfig
    from gripforce.training.run import train_run

    data = out / "data"
    campaign = Campaign.load(shipped("gripforce.campaigns", "demo.yaml"))
    if campaign_overrides:
        source = campaign.source  # the shipped part files are found beside it
        campaign = Campaign.model_validate({**campaign.model_dump(), **campaign_overrides})
        campaign.source = source
    say(f"[1/4] acquiring the '{campaign.name}' campaign on the simulated rig -> {data}")
    with progress_factory() as bar:
        task = bar.add_task("acquiring", total=None, part="")
        report = run_campaign(
            campaign,
            data,
            progress=lambda t, s, k, n: bar.update(
                task, completed=k, total=n, part=f"{t.grip.part} {t.grip.face} F_G={t.grip.grip_force_n:g} N"
            ),
        )
    rec = report.recorded
    say(
        f"      {report.planned} trials ({report.already_done} from before); new: {rec['ok']} ok, "
        f"{rec['no-slip-before-cap']} censored, {rec['failed']} failed (grips the pad cannot make)"
    )

    runs: dict[str, Path] = {}
    for step, name in ((2, "snn"), (3, "resnet18")):
        cfg = load_config(TrainConfig, shipped("gripforce.configs", f"demo-{name}.yaml"))
        if train_overrides:
            cfg = TrainConfig.model_validate({**cfg.model_dump(), **train_overrides})
        run = out / "runs" / name
        say(
            f"[{step}/4] training {name} at {cfg.input_size[0]}x{cfg.input_size[1]}, {cfg.folds} folds x "
            f"{cfg.epochs} epochs -> {run}"
        )
        with progress_factory() as bar:
            task = bar.add_task(f"{name}", total=None, part="")

            def on_epoch(r, name=name, bar=bar, cfg=cfg):
                bar.console.print(
                    f"      fold {r.fold + 1}/{cfg.folds} epoch {r.epoch + 1}/{r.epochs}: "
                    f"held-out A ± P = {r.accuracy_n:+.2f} ± {r.precision_n:.2f} N"
                )

            train_run(
                data,
                cfg,
                run,
                on_epoch=on_epoch,
                on_batch=lambda b, n, bar=bar, task=task: bar.update(
                    task, completed=b, total=n, part="batches"
                ),
            )
        runs[name] = run

    say("[4/4] evaluating both on the unseen parts, writing the reports, exporting the served model")
    reports = {}
    for name, run in runs.items():
        reports[name] = write_report(evaluate_run(run, data), Run(run).report_dir).report
    compare = out / "compare.md"
    compare.write_text(compare_runs([(n, r) for n, r in reports.items()]).markdown())
    served = runs["snn"]  # its whole fold ensemble decides within one camera frame (docs/service.md)
    onnx, _ = export_onnx(served)
    return DemoResult(data, runs, reports, compare, served, onnx)


def summary_lines(result: DemoResult) -> list[str]:
    """What the demo prints at the end: per model, the held-out folds and the unseen parts,
    each beside the baselines (what the robot knows without the sensor) and the noise floor."""
    from gripforce.evaluation.render import ap, verdict

    out = []
    for name, rep in result.reports.items():
        held, unseen = rep.split(SplitKind.HELD_OUT), rep.split(SplitKind.UNSEEN)
        if unseen is None:
            raise GripforceError(f"{name}: the evaluation has no unseen parts to summarise")
        floor = unseen.label_noise_floor.precision_n if unseen.label_noise_floor else float("nan")
        per_part = ", ".join(
            f"{part} {v.accuracy_n:+.1f} ± {v.precision_n:.1f}" for part, v in unseen.per_part.items()
        )
        if held is not None:
            out.append(f"{name:9s} held-out folds {ap(held)} N; {verdict(held, name)}")
        out.append(
            f"{'':9s} unseen parts {ap(unseen)} N (label noise floor ± {floor:.2f} N); "
            f"{verdict(unseen, name)}"
        )
        out.append(f"{'':9s} per unseen part: {per_part}")
        if unseen.coverage is not None:
            inside = ", ".join(
                f"{part} {100 * c.inside:.0f} % (below the safe force {100 * c.below_safe:.0f} %)"
                for part, c in unseen.coverage.per_part.items()
                if part != "all"
            )
            out.append(f"{'':9s} inside the nominal 95 % interval: {inside}")
    return out
