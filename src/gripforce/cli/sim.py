"""``sim render|census|gallery``: the simulated rig."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from gripforce.cli._app import console, err_console, sim_app


@sim_app.command("render")
def sim_render(
    out: Annotated[Path, typer.Option(help="Folder for left.png, right.png and grip.json.")],
    face: Annotated[str, typer.Option(help="Surface: face or lateral.")],
    force: Annotated[float, typer.Option(help="Grip force F_G per jaw, N.")],
    part: Annotated[str | None, typer.Option(help="Built-in part name, or a part YAML file.")] = None,
    mesh: Annotated[Path | None, typer.Option(help="A mesh file (STL, OBJ) instead of --part.")] = None,
    y: Annotated[float, typer.Option(help="Grip position y, mm.")] = 0.0,
    z: Annotated[float, typer.Option(help="Grip position z, mm.")] = 0.0,
    theta: Annotated[float, typer.Option(help="Grip rotation theta, degrees.")] = 0.0,
    size: Annotated[str, typer.Option(help="Image size WxH.")] = "640x480",
    seed: Annotated[int, typer.Option(help="Rig seed.")] = 0,
    shadow: Annotated[bool, typer.Option(help="Render taxim's shadows.")] = False,
) -> None:
    """Render one grip's image pair on the simulated rig, with its contact and slip force."""
    from gripforce.sim.config import OpticsConfig, SimConfig
    from gripforce.sim.snapshot import (
        parse_size,
        render_grip,
        resolve_part,
        write_snapshot,
    )

    spec = resolve_part(part, mesh)
    cfg = SimConfig(optics=OpticsConfig(shadow=shadow))
    left, right, summary = render_grip(spec, face, y, z, theta, force, parse_size(size), seed, cfg)
    paths = write_snapshot(out, left, right, summary)
    console.print(
        f"{spec.name} {face} y={y:g} z={z:g} theta={theta:g} F_G={force:g} N: "
        f"indentation {summary['left']['indentation_mm']:.2f} / {summary['right']['indentation_mm']:.2f} mm, "
        f"contact {summary['left']['contact_area_mm2']:.1f} / {summary['right']['contact_area_mm2']:.1f} mm² (left / right), "
        f"true slip force {summary['slip_force_n']:.2f} N"
    )
    for path in paths:
        console.print(f"  wrote {path}")

@sim_app.command("census")
def sim_census(
    per_surface: Annotated[int, typer.Option(min=1, help="Random grid poses per part surface (each at 9 grip forces).")] = 30,
    seed: Annotated[int, typer.Option(help="Rig seed.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The distribution of labels per part over the paper's grid (no images rendered)."""
    from rich.progress import Progress

    from gripforce.experiment.census import FORCES, census
    from gripforce.sim.parts import builtin_parts

    parts = builtin_parts()
    total = sum(len(p.faces) for p in parts.values()) * per_surface * len(FORCES)
    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task("pulling", total=total)
        result = census(parts, per_surface, seed, progress=lambda n: bar.advance(task, n))
    if as_json:
        print(json.dumps(result, indent=2))
        return
    table = Table("part", "role", "trials", "ok", "censored", "failed", "F_max p5..p95 (N)", "median", "in 0..35 N",
                  "label - truth (N)", title="labels per part, simulated rig")
    for name, r in result.items():
        q = r["f_max_percentiles_n"]
        e = r["label_error_vs_truth_n"]
        table.add_row(name, r["role"], str(r["trials"]), str(r["by_status"]["ok"]), str(r["by_status"]["no-slip-before-cap"]),
                      str(r["by_status"]["failed"]), f"{q['5']:.1f} .. {q['95']:.1f}", f"{q['50']:.1f}",
                      f"{100 * r['within_label_range']:.0f} %", f"{e['mean']:+.2f} ± {e['std']:.2f}")
    console.print(table)

@sim_app.command("gallery")
def sim_gallery(
    out: Annotated[Path, typer.Option(help="PNG file to write.")] = Path("docs/images/gallery.png"),
    force: Annotated[float, typer.Option(help="Grip force F_G, N.")] = 40.0,
    size: Annotated[str, typer.Option(help="Image size WxH.")] = "640x480",
) -> None:
    """Image pairs of every built-in part's surfaces, side by side, in one PNG."""
    from gripforce.sim.snapshot import gallery, parse_size

    path = gallery(out, force, parse_size(size))
    console.print(f"wrote {path}")
