"""``gripforce depth``: a GelSight frame's depth map, by photometric stereo calibrated on ball
presses (:mod:`gripforce.photometric`; docs/sensors.md, "Depth from the frames")."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from gripforce.cli._app import app, console, progress_bar
from gripforce.cli.options import parse_size
from gripforce.errors import ConfigError, GripforceError

depth_app = typer.Typer(
    help="Depth maps from GelSight frames: photometric stereo calibrated on ball presses.",
    no_args_is_help=True,
)
app.add_typer(depth_app, name="depth")


@depth_app.command("calibrate")
def depth_calibrate(
    out: Annotated[Path, typer.Option(help="Where to write the depth model (.npz).")],
    sensor: Annotated[
        str, typer.Option(help="The sensor model: gelsight_r15 or gelsight_mini.")
    ] = "gelsight_r15",
    source: Annotated[
        str,
        typer.Option(
            help="real: the presses of the pack (taxim's shipped one, or --pack); simulated: the simulated "
            "sensor's rendering of the same presses."
        ),
    ] = "real",
    pack: Annotated[
        Path | None,
        typer.Option(
            help="Your own unit's presses, in taxim's dataPack.npz format (f0, imgs, touch_center, "
            "touch_radius)."
        ),
    ] = None,
    size: Annotated[str, typer.Option(help="The frame size WxH the model works at.")] = "128x96",
    epochs: Annotated[int, typer.Option(min=1, help="Training epochs of the colour-to-slope network.")] = 200,
    seed: Annotated[int, typer.Option(help="Seed of the fit and of the simulated presses' noise.")] = 0,
) -> None:
    """Fit a depth model on the pack's even presses and score it on its odd ones, which it never
    saw: the reconstruction's cap (its centre above the contact circle) and its depth at the
    centre, each over the ball's cap depth, per depth bin; write the model."""
    from gripforce.photometric import fit_depth_model, press_errors
    from gripforce.sensors import sensor_spec
    from gripforce.sim.validate import ball_presses, depth_bins

    spec = sensor_spec(sensor)
    if spec.ball_radius_mm is None:
        raise ConfigError(f"--sensor {sensor}: no calibration pack is known for it (its ball radius is not)")
    frame = parse_size(size, "--size", (16, 12))
    presses = ball_presses(spec, frame, source, seed=seed, pack_path=pack)
    if len(presses) < 2:
        raise GripforceError(
            f"depth calibration: {len(presses)} press; at least 2 (one to fit, one to score)"
        )
    fit, held = presses[0::2], presses[1::2]
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("epochs", total=epochs)
        model = fit_depth_model(
            fit, sensor, epochs=epochs, seed=seed, progress=lambda k, n: bar.update(task, completed=k)
        )
    errors = press_errors(model, held)
    table = Table(
        "cap depth (mm)",
        "presses",
        "cap reconstructed / ball's (median ± std)",
        "depth at the centre / ball's cap (median ± std)",
        title=f"{spec.title} at {frame[0]} x {frame[1]}, {source} presses: fitted on {len(fit)}, "
        f"scored on the {len(held)} it never saw",
    )
    for group in depth_bins(errors, lambda e: e.cap_depth_mm):
        caps = np.array([e.cap_ratio for e in group])
        depths = np.array([e.depth_ratio for e in group])
        table.add_row(
            f"{group[0].cap_depth_mm:.2f}-{group[-1].cap_depth_mm:.2f}",
            str(len(group)),
            f"{np.median(caps):.2f} ± {caps.std():.2f}",
            f"{np.median(depths):.2f} ± {depths.std():.2f}",
        )
    console.print(table)
    out.parent.mkdir(parents=True, exist_ok=True)
    model.save(out)
    console.print(f"wrote {out}")


@depth_app.command("map")
def depth_map(
    model: Annotated[Path, typer.Option(help="A depth model (gripforce depth calibrate).")],
    frame: Annotated[Path, typer.Option(help="The frame, an 8-bit RGB PNG at the model's size.")],
    background: Annotated[Path, typer.Option(help="The same unit's frame with nothing touching.")],
    out: Annotated[Path, typer.Option(help="The depth map drawn (PNG); the array beside it (.npy, mm).")],
) -> None:
    """One frame's depth map: the gel's indentation in mm, drawn, and as an array."""
    from gripforce.data.images import read_png
    from gripforce.photometric import DepthModel

    m = DepthModel.load(model)
    img = read_png(frame, "--frame", m.size, error=GripforceError)
    ref = read_png(background, "--background", m.size, error=GripforceError)
    depth = m.depth(img, ref)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.save(out.with_suffix(".npy"), depth)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    axes[0].imshow(img)
    axes[0].set_title(frame.name, fontsize=9)
    shown = axes[1].imshow(depth, cmap="viridis")
    axes[1].set_title(f"depth (mm), deepest {depth.max():.3f}", fontsize=9)
    fig.colorbar(shown, ax=axes[1])
    for ax in axes:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    console.print(f"deepest {depth.max():.3f} mm; wrote {out} and {out.with_suffix('.npy')}")
