"""Parsers of the CLI's own option forms (WxH sizes, campaign names): the library
takes the typed values, and its errors speak of those, not of flags."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated

import typer

from gripforce.config import parse_wxh
from gripforce.errors import ConfigError, GripforceError

__all__ = ["LeverRunY", "LeverRunZ", "TwistRun", "capacity_runs", "parse_size", "campaign_path"]

TwistRun = Annotated[
    Path | None,
    typer.Option(help="The run trained with --pull twist: the wrench decision's M_x (with --run-y)."),
]
"""The twist run of a wrench decision (``predict``, ``serve``, ``bench predict``)."""

LeverRunZ = Annotated[
    Path | None,
    typer.Option(
        help="The run trained with --pull z --target lever: the friction centre's y_c for the wrench "
        "decision (with --run-lever-y)."
    ),
]
"""The z pull's lever run of a wrench decision (``predict``, ``serve``, ``evaluate-wrench``)."""

LeverRunY = Annotated[
    Path | None,
    typer.Option(
        help="The run trained with --pull y --target lever: minus the friction centre's z_c (with "
        "--run-lever-z)."
    ),
]
"""The y pull's lever run of a wrench decision."""


def parse_size(
    text: str, flag: str, low: tuple[int, int] = (1, 1), high: tuple[int, int] = (4096, 4096)
) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480); the error names ``flag`` and the bounds broken."""
    size = parse_wxh(text)
    if size is None:
        raise ConfigError(f"{flag} {text!r}: must be WIDTHxHEIGHT, for example 640x480")
    w, h = size
    if not (low[0] <= w <= high[0] and low[1] <= h <= high[1]):
        raise ConfigError(
            f"{flag} {text!r}: width must be within {low[0]}..{high[0]} and height within {low[1]}..{high[1]}"
        )
    return w, h


def campaign_path(name: str) -> Path:
    """A campaign file: a path, or the name of a shipped campaign (quick, demo, paper)."""
    path = Path(name)
    if path.is_file():
        return path
    if path.is_dir():
        raise ConfigError(
            f"campaign {name!r}: is a folder, not a campaign file (a campaign is one YAML file; "
            "the dataset it records goes to --out)"
        )
    shipped = resources.files("gripforce.campaigns") / f"{name}.yaml"
    if shipped.is_file():
        return Path(str(shipped))
    names = sorted(
        p.name.removesuffix(".yaml")
        for p in resources.files("gripforce.campaigns").iterdir()
        if p.name.endswith(".yaml")
    )
    raise GripforceError(
        f"campaign {name!r}: no such file, and no shipped campaign of that name (shipped: {', '.join(names)})"
    )


def capacity_runs(
    run: Path, run_y: Path | None, run_twist: Path | None, decides_wrench: bool
) -> tuple[Path, Path | None, Path | None]:
    """``(run, run_y, run_twist)`` as given, or, where ``run`` is one model of the z, y and twist
    capacities (``train --pull z,y,twist``), its three outputs' runs; a run of several pulls
    serves no single force alone, and its outputs are not given twice."""
    from gripforce.runs import Run

    if not (run / Run.RECORD).is_file():
        return run, run_y, run_twist  # what loads it says what is wrong
    heads = Run.open(run).heads()
    if not heads:
        return run, run_y, run_twist
    outputs = ", ".join(str(h.root) for h in heads.values())
    if not decides_wrench:
        raise GripforceError(
            f"--run {run}: one model of several pulls' capacities ({', '.join(heads)}); predict one of them "
            f"with its output's run ({outputs}), or decide on a process wrench with --wrench"
        )
    missing = [p for p in ("z", "y", "twist") if p not in heads]
    if missing:
        raise GripforceError(
            f"--run {run}: its model has no output along {', '.join(missing)}; the wrench decision takes the "
            "z, y and twist capacities"
        )
    given = [n for n, v in (("--run-y", run_y), ("--run-twist", run_twist)) if v is not None]
    if given:
        raise GripforceError(
            f"{', '.join(given)}: --run {run} is one model of the z, y and twist capacities and gives "
            "them all; leave them out"
        )
    return heads["z"].root, heads["y"].root, heads["twist"].root
