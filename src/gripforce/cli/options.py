"""Parsers of the CLI's own option forms (WxH sizes, campaign names): the library
takes the typed values, and its errors speak of those, not of flags."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated

import typer

from gripforce.config import parse_wxh
from gripforce.errors import ConfigError, GripforceError

__all__ = ["LeverRunY", "LeverRunZ", "parse_size", "campaign_path"]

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
