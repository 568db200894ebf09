"""Datasets: ``label``, ``data info|show|gallery|verify|merge|compare|export|import``, ``plot trial``."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from gripforce.cli._app import app, console, data_app, err_console, plot_app, progress_bar
from gripforce.errors import GripforceError


@app.command()
def label(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder.")],
    epsilon: Annotated[
        float | None, typer.Option(help="Tracking band epsilon in N (default: the dataset's).")
    ] = None,
    f_max_norm: Annotated[
        float | None, typer.Option(help="Force that maps to label 1, in N (default: the dataset's).")
    ] = None,
    dry_run: Annotated[bool, typer.Option(help="Report what would change; write nothing.")] = False,
) -> None:
    """Recompute every label from the stored force logs; images and logs are not touched."""
    from gripforce.config import parse_config
    from gripforce.data.relabel import relabel
    from gripforce.data.store import Dataset
    from gripforce.labels import LabelParams

    with Dataset.open(dataset, writable=not dry_run) as ds:
        update = {k: v for k, v in (("epsilon_n", epsilon), ("f_max_norm_n", f_max_norm)) if v is not None}
        params = parse_config(
            LabelParams, {**ds.meta.labels.model_dump(), **update}, source="--epsilon/--f-max-norm"
        )
        report = relabel(ds, params, dry_run=dry_run)
    verb = "would change" if dry_run else "changed"
    console.print(
        f"relabelled {report.examined} trials with epsilon = {params.epsilon_n:g} N, "
        f"F_max_norm = {params.f_max_norm_n:g} N: {report.changed} labels {verb}"
        + (f"; {report.skipped_fault} trials without a usable log skipped" if report.skipped_fault else "")
    )
    if report.dz_mm is None:
        err_console.print(
            "warning: the dataset records no slip threshold dz (limits.dz_mm of its campaign): no pull "
            "counts as stopped at dz, so a slip whose last sample re-entered the band stays censored"
        )
    for transition, n in sorted(report.transitions.items()):
        console.print(f"  {transition}: {n}")


@data_app.command("info")
def data_info(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")] = False,
) -> None:
    """Counts per part, status and split, each part's role, and the labels' range and histogram in N."""
    from gripforce.data.store import Dataset
    from gripforce.sensors import describe_jaws

    with Dataset.open(dataset) as ds:
        info = ds.summary()
    if as_json:
        print(json.dumps(info, indent=2))
        return
    console.print(
        f"[bold]{info['path']}[/]: {info['trials']} trials, {info['rig']} rig, "
        f"{describe_jaws(info['sensors'])}, "
        f"images {info['image_size'][0]}x{info['image_size'][1]}, schema v{info['schema_version']}"
    )
    if set(info["by_pull"]) != {"z"} and info["by_pull"]:  # the paper's pull alone goes unsaid
        console.print(
            "pulls: " + ", ".join(f"{n} along {d}" for d, n in info["by_pull"].items()), highlight=False
        )
    if info["streams"]:
        st = info["streams"]
        console.print(
            f"frame streams: {st['trials']} pulls, {st['rate_hz']:g} Hz, {st['size'][0]}x{st['size'][1]}",
            highlight=False,
        )
    if info["grip_force_map"] is not None:  # F_G went through a register table: say which
        console.print(
            f"grip force F_G set through {info['gripper']}'s force map: {info['grip_force_map']['source']}",
            highlight=False,
            markup=False,
        )
    statuses = list(info["by_status"])
    table = Table("part", "role (splits)", *statuses, "total", title="trials per part and status")
    for part, counts in info["by_part"].items():
        table.add_row(
            part,
            ", ".join(info["roles"].get(part, [])) or "none",
            *(str(counts[s]) for s in statuses),
            str(sum(counts.values())),
        )
    table.add_row("[bold]all[/]", "", *(str(info["by_status"][s]) for s in statuses), str(info["trials"]))
    console.print(table)
    if info["by_split"]:
        splits = Table("split", "trials", title="splits")
        for name, n in info["by_split"].items():
            splits.add_row(name, str(n))
        console.print(splits)
    else:
        console.print("no splits defined")
    rng, twists = info["label_range_n"], info["twist_range_nm"]
    if twists:
        console.print(
            f"M_max of ok twists: {twists['min']:.4f} .. {twists['max']:.4f} N m "
            f"(mean {twists['mean']:.4f} N m, n = {twists['n']})"
        )
    if rng:
        console.print(
            f"F_max of ok {'pulls' if twists else 'trials'}: {rng['min']:.2f} .. {rng['max']:.2f} N "
            f"(mean {rng['mean']:.2f} N, n = {rng['n']})"
        )
        most = max(b["trials"] for b in info["label_histogram"])
        hist = Table(
            "F_max [N]", "trials", "", title=f"labels of ok {'pulls' if twists else 'trials'}", box=None
        )
        for b in info["label_histogram"]:
            hist.add_row(
                f"{b['from_n']:5.1f} .. {b['to_n']:5.1f}",
                str(b["trials"]),
                "█" * max(1, round(40 * b["trials"] / most)),
            )
        console.print(hist)
    elif not twists:
        console.print("no labelled trials")
    console.print(f"fingerprint {info['fingerprint'][:16]}")


@data_app.command("verify")
def data_verify(dataset: Annotated[Path, typer.Argument(help="Dataset folder.")]) -> None:
    """Check every stored file against the sha256 in the index, and every label against its log."""
    from gripforce.data.relabel import label_problems
    from gripforce.data.store import Dataset

    with Dataset.open(dataset) as ds:
        problems = ds.verify() + label_problems(ds)
        n = len(ds)
    for line in problems:
        err_console.print(line, highlight=False, markup=False)
    if problems:
        raise GripforceError(f"{dataset}: {len(problems)} problems in {n} trials")
    console.print(f"{dataset}: all files of {n} trials match their checksums, and every label its pull log")


@data_app.command("merge")
def data_merge(
    out: Annotated[Path, typer.Argument(help="New dataset folder.")],
    shards: Annotated[list[Path], typer.Argument(help="Shard dataset folders of one campaign.")],
) -> None:
    """Join dataset shards of one campaign into one dataset; refuses overlapping or inconsistent shards."""
    from rich.progress import Progress

    from gripforce.data.merge import merge_datasets

    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task("merging", total=None)
        n = merge_datasets(out, shards, progress=lambda k: bar.advance(task, k))
    console.print(f"merged {len(shards)} shards: {n} trials -> {out}")


@data_app.command("compare")
def data_compare(
    first: Annotated[Path, typer.Argument(help="Dataset folder (the source).")],
    second: Annotated[Path, typer.Argument(help="Dataset folder (the copy: imported, merged).")],
    without_files: Annotated[
        bool,
        typer.Option(
            help="Leave out the first's trials that failed before their images and log (not exported)."
        ),
    ] = False,
) -> None:
    """Whether two datasets hold the same trials: metadata, configurations, labels and splits,
    every image byte for byte, every log sample; exits 1 naming what differs."""
    from gripforce.data.compare import LOG_ARRAYS, compare_datasets
    from gripforce.data.store import Dataset

    with Dataset.open(first) as ds:
        total = len(ds)
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("comparing trials", total=total)
        c = compare_datasets(first, second, without_files, progress=lambda k: bar.advance(task, k))
    for line in c.differences[:20]:
        err_console.print(line, highlight=False, markup=False)
    if not c.same:
        more = " (the first 20 shown)" if len(c.differences) > 20 else ""
        raise GripforceError(f"{first} and {second}: {len(c.differences)} differences{more}")
    console.print(
        f"{first} and {second}: the same {c.trials} trials: {c.images} images byte-equal, "
        f"{c.samples} log samples equal in {', '.join(LOG_ARRAYS)}, every configuration, label and split, "
        "the metadata" + (f"; {c.left_out} failed trials without files left out" if c.left_out else ""),
        highlight=False,
    )


class DataFormat(StrEnum):
    """The formats `data export` writes and `data import` reads."""

    lerobot = "lerobot"


@data_app.command("export")
def data_export(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder.")],
    out: Annotated[Path, typer.Option(help="New folder for the exported dataset.")],
    fmt: Annotated[DataFormat, typer.Option("--format", help="The format to write.")] = DataFormat.lerobot,
    repo_id: Annotated[
        str | None, typer.Option(help="The dataset's Hub name, OWNER/NAME (default: local/<out's name>).")
    ] = None,
    push: Annotated[
        str | None,
        typer.Option(
            help="After writing, upload to the Hugging Face Hub as this OWNER/NAME (needs a login)."
        ),
    ] = None,
) -> None:
    """Write the dataset as a LeRobotDataset, an episode per trial and a frame per log sample."""
    del fmt  # one format so far: typer has checked the choice
    from gripforce.data.lerobot_format import export_lerobot
    from gripforce.data.store import Dataset

    if push is not None and repo_id is not None and push != repo_id:
        raise GripforceError(f"--push {push!r} and --repo-id {repo_id!r}: name the Hub dataset once")
    with Dataset.open(dataset) as ds:
        total = sum(1 for r in ds.trials() if r.complete)
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("exporting episodes", total=total)
        report = export_lerobot(dataset, out, push or repo_id, progress=lambda k: bar.advance(task, k))
    console.print(
        f"wrote {report.episodes} episodes, {report.frames} frames -> {out} (LeRobot)"
        + (f"; {len(report.skipped)} failed trials without images and log left out" if report.skipped else "")
    )
    if push is not None:
        from gripforce.data.lerobot_format import push_lerobot

        push_lerobot(out, push)
        console.print(f"pushed {out} to the Hugging Face Hub as {push}")


@data_app.command("import")
def data_import(
    source: Annotated[Path, typer.Argument(help="A LeRobot dataset's folder (with meta/info.json).")],
    out: Annotated[Path, typer.Option(help="New gripforce dataset folder.")],
    fmt: Annotated[DataFormat, typer.Option("--format", help="The format to read.")] = DataFormat.lerobot,
) -> None:
    """Read a LeRobot dataset of pulls (as `data export` writes it) into a new gripforce dataset."""
    del fmt  # one format so far: typer has checked the choice
    from gripforce.data.lerobot_format import import_lerobot

    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("importing episodes", total=None)
        report = import_lerobot(source, out, progress=lambda k: bar.advance(task, k))
    console.print(
        f"imported {report.trials} trials -> {out}; metadata from {report.meta_from}", highlight=False
    )


@data_app.command("show")
def data_show(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder.")],
    trial_id: Annotated[
        int | None, typer.Argument(help="Trial id (with --rerun: default every trial).")
    ] = None,
    out: Annotated[Path | None, typer.Option(help="PNG file (default: trial-ID.png here).")] = None,
    rerun: Annotated[
        str | None,
        typer.Option(
            help="Log to Rerun instead of a figure: a new FILE.rrd, 'viewer' (a viewer running here) or "
            "a viewer's rerun+http:// address."
        ),
    ] = None,
) -> None:
    """One trial: its grip configuration and label, and a figure of its image pair and its pull;
    with --rerun, the trial (or every trial) as a Rerun recording."""
    from gripforce.data.store import Dataset
    from gripforce.experiment.plots import plot_trial as draw

    if rerun is not None:
        _show_rerun(dataset, trial_id, rerun)
        return
    if trial_id is None:
        raise GripforceError("data show: name a trial id (or log every trial with --rerun FILE.rrd)")
    with Dataset.open(dataset) as ds:
        row = ds.trial(trial_id)
        g, o = row.grip, row.outcome
        console.print(
            f"trial {row.id}: {g.part} {g.face}, y {g.y_mm:g} mm, z {g.z_mm:g} mm, theta {g.theta_deg:g}°, "
            f"F_G {g.grip_force_n:g} N (repeat {g.repeat})"
            + ("" if g.pull == "z" else f", {g.direction.phrase}")
            + f"; splits {', '.join(row.splits) or 'none'}",
            highlight=False,
        )
        u, d, peak = g.direction.unit, g.direction.digits, g.direction.peak
        truth = "true slip torque" if g.direction.twist else "true slip force"
        label = f"{peak} {o.f_max_n:.{d}f} {u} (label {o.label:.4f})" if o.label is not None else "no label"
        extra = f"; {truth} {o.true_slip_force_n:.{d}f} {u}" if o.true_slip_force_n is not None else ""
        console.print(
            f"{o.status.value}: {label}{extra}"
            + (f"; {o.fault or o.reason}" if (o.fault or o.reason) else ""),
            highlight=False,
        )
        path = draw(ds, trial_id, out or Path(f"trial-{trial_id}.png"))
    console.print(f"wrote {path}")


def _show_rerun(dataset: Path, trial_id: int | None, target: str) -> None:
    from gripforce.data.rerun_log import TrialRecorder, log_stored_trial
    from gripforce.data.store import Dataset

    with Dataset.open(dataset) as ds:
        rows = [ds.trial(trial_id)] if trial_id is not None else ds.trials()
        with TrialRecorder(target) as rec, progress_bar(detail=False, transient=True) as bar:
            task = bar.add_task("logging to Rerun", total=len(rows))
            for row in rows:
                log_stored_trial(rec, ds, row)
                bar.advance(task)
    console.print(f"logged {len(rows)} trials to Rerun -> {target}")


@data_app.command("gallery")
def data_gallery(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder.")],
    out: Annotated[Path, typer.Option(help="HTML file (self-contained).")] = Path("gallery.html"),
    part: Annotated[str | None, typer.Option(help="Only this part's trials.")] = None,
    status: Annotated[
        str | None, typer.Option(help="Only trials of this status: ok, no-slip-before-cap or failed.")
    ] = None,
    limit: Annotated[int, typer.Option(min=1, help="At most this many trials, in id order.")] = 200,
) -> None:
    """The trials' image pairs with their labels on one HTML page, filterable by part, surface and status."""
    from gripforce.data.gallery import write_gallery
    from gripforce.data.store import Dataset
    from gripforce.labels import TrialStatus

    statuses = [s.value for s in TrialStatus]
    if status is not None and status not in statuses:
        raise GripforceError(f"--status {status!r}: must be one of {', '.join(statuses)}")
    with Dataset.open(dataset) as ds:
        parts = sorted(ds.summary()["by_part"])
        if part is not None and part not in parts:
            raise GripforceError(
                f"--part {part!r}: {dataset} has no trials of it (parts: {', '.join(parts)})"
            )
        path, n = write_gallery(ds, out, part, status, limit)
    console.print(f"wrote {path}: {n} trials")


# `plot trial` is `data show` under the name the plots go by: one command, two names.
plot_app.command("trial")(data_show)
