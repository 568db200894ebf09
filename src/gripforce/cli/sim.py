"""``sim render|census|gallery``: the simulated rig."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from gripforce.cli._app import console, err_console, progress_bar, sim_app
from gripforce.cli.options import parse_size
from gripforce.errors import GripforceError
from gripforce.wrench import FITTED_EXPONENT

if TYPE_CHECKING:
    from gripforce.sim.shapes import PartSpec


def _render_as(
    size: str | None, sensor: str | None, run: Path | None, data: Path | None
) -> tuple[tuple[int, int], str]:
    """The frame size and sensor to render: as given, else the --run's or --data's, else the
    R1.5 at 640 x 480."""
    from gripforce.sensors import sensor_spec

    own_size, own_sensor = (640, 480), "gelsight_r15"
    if run is not None:
        from gripforce.runs import Run

        record = Run.open(run).record
        own_size, own_sensor = record.frame_size, record.jaw_sensors["left"]
    elif data is not None:
        from gripforce.data import Dataset

        with Dataset.open(data) as ds:
            own_size, own_sensor = (ds.meta.image_width, ds.meta.image_height), ds.meta.sensors.left
    chosen = sensor or own_sensor
    sensor_spec(chosen)  # a clear error for a name that is none
    return (parse_size(size, "--size", (16, 12)) if size is not None else own_size), chosen


# One grip on the simulated rig, as render, wrench and pull take it.
SurfaceOption = Annotated[str, typer.Option(help="The gripped surface: face or lateral (the part's own).")]
GripForceOption = Annotated[float, typer.Option(help="Grip force F_G per jaw, N.")]
PartOption = Annotated[str | None, typer.Option(help="Built-in part name, or a part YAML file.")]
MeshOption = Annotated[Path | None, typer.Option(help="A mesh file (STL, OBJ) instead of --part.")]
YOption = Annotated[
    float | None, typer.Option(help="Grip position y, mm (default: the middle of the surface's range).")
]
ZOption = Annotated[
    float | None, typer.Option(help="Grip position z, mm (default: the middle of the surface's range).")
]
ThetaOption = Annotated[float, typer.Option(help="Grip rotation theta, degrees.")]


def _part(part: str | None, mesh: Path | None) -> PartSpec:
    """The part of --part or --mesh (exactly one)."""
    from gripforce.sim.snapshot import resolve_part

    if (part is None) == (mesh is None):
        raise GripforceError("give exactly one of --part NAME|FILE.yaml and --mesh FILE")
    return resolve_part(part, mesh)


@sim_app.command("render")
def sim_render(
    out: Annotated[Path, typer.Option(help="Folder for left.png, right.png and grip.json.")],
    surface: SurfaceOption,
    grip_force: GripForceOption,
    part: PartOption = None,
    mesh: MeshOption = None,
    y: YOption = None,
    z: ZOption = None,
    theta: ThetaOption = 0.0,
    size: Annotated[
        str | None,
        typer.Option(help="Image size WxH (default: the --run's or --data's frames, else 640x480)."),
    ] = None,
    run: Annotated[
        Path | None, typer.Option(help="Render at the frame size this trained run predicts from.")
    ] = None,
    data: Annotated[Path | None, typer.Option(help="Render at this dataset's image size.")] = None,
    seed: Annotated[int, typer.Option(help="Rig seed.")] = 0,
    shadow: Annotated[bool, typer.Option(help="Render taxim's shadows.")] = False,
    sensor: Annotated[
        str | None,
        typer.Option(
            help="gelsight_r15 or gelsight_mini on both jaws (default: the --run's or --data's, else the "
            "R1.5).",
        ),
    ] = None,
) -> None:
    """Render one grip's image pair on the simulated rig, with its contact and slip force."""
    from gripforce.sim.config import OpticsConfig, SimConfig
    from gripforce.sim.snapshot import render_grip, write_snapshot

    spec = _part(part, mesh)
    cfg = SimConfig(optics=OpticsConfig(shadow=shadow))
    frame_size, chosen = _render_as(size, sensor, run, data)
    left, right, summary = render_grip(spec, surface, y, z, theta, grip_force, frame_size, seed, cfg, chosen)
    paths = write_snapshot(out, left, right, summary)
    console.print(
        f"{spec.name} {surface} on the {chosen} y={summary['y_mm']:g} z={summary['z_mm']:g} theta={theta:g} "
        f"F_G={grip_force:g} N: "
        f"indentation {summary['left']['indentation_mm']:.2f} / {summary['right']['indentation_mm']:.2f} mm, "
        f"contact {summary['left']['contact_area_mm2']:.1f} / {summary['right']['contact_area_mm2']:.1f} mm² "
        f"(left / right), true slip force {summary['slip_force_n']:.2f} N"
    )
    for path in paths:
        console.print(f"  wrote {path}")


def _census_row(r: dict) -> list[str]:
    q, e, m = r["f_max_percentiles_n"], r["label_error_vs_truth_n"], r["truth_vs_expected_material_n"]
    b = r["blind_oracle_vs_truth_n"]
    ok, censored = r["by_status"]["ok"], r["by_status"]["no-slip-before-cap"]
    return [
        str(r["trials"]),
        str(ok),
        str(censored + r["by_status"]["failed"]),
        f"{q['5']:.1f}-{q['95']:.1f}" if q else "-",
        f"{100 * r['within_label_range']:.0f}%",
        f"{e['mean']:+.2f}±{e['std']:.2f}" if e else "-",
        f"{m['std']:.2f}" if m else "-",
        f"{b['mean']:+.2f}±{b['std']:.2f}" if b else "-",
        f"{r['fg_line_residual_n']:.2f}",
        f"{100 * r['deformation_share']:.0f}%",
        f"{r['stick_travel_p95_mm']:.2f}",
    ]


def _lever_row(r: dict) -> list[str]:
    lv, tl = r["lever_error_vs_truth_mm"], r["true_lever_mm"]
    return [
        f"{lv['mean']:+.2f}±{lv['std']:.2f}" if lv else "-",
        f"{tl['mean']:+.2f}±{tl['std']:.2f}" if tl else "-",
    ]


_LEVER_COLUMNS = ("lever label - truth (mm)", "true lever (mm)")

_UNSEEN_COLUMNS = ("z (N)", "y (N)", "twist (N m)")
_UNSEEN_TITLE = (
    "what no image shows per direction: std of the capacity less its value at the expected material"
)


def _unseen_row(r: dict) -> list[str]:
    """Per direction: truth less expected, its std and its std as a share of the capacity."""
    u = r.get("unseen_by_direction", {})
    cells = []
    for direction, digits in (("z", 2), ("y", 2), ("twist", 4)):
        d = u.get(direction)
        cells.append(f"{d['std']:.{digits}f} ({100 * d['share']:.1f}%)" if d else "-")
    return cells


_CENSUS_COLUMNS = (
    "trials",
    "ok",
    "cens./failed",
    "F_max p5-p95",
    "in 0..35",
    "label-truth",
    "unseen",
    "blind oracle",
    "F_G line",
    "deform.",
    "stick p95",
)


@sim_app.command("census")
def sim_census(
    per_surface: Annotated[
        int, typer.Option(min=1, help="Random grid poses per part surface (each at 9 grip forces).")
    ] = 30,
    seed: Annotated[int, typer.Option(help="Rig seed.")] = 0,
    materials: Annotated[
        str, typer.Option(help="Material track: shared (one prior for every part) or per-part.")
    ] = "shared",
    vary: Annotated[
        str | None,
        typer.Option(
            help="NAME=v1,v2,...: rerun the census over all parts once per value of one simulator constant "
            "(a dotted SimConfig field, e.g. slip.hysteresis_alpha=0,0.1,0.2)."
        ),
    ] = None,
    wrench: Annotated[
        bool,
        typer.Option(
            "--wrench",
            help="Also what no image shows along y and for the twist (each grip's limit surface with its "
            "material and at the expected one; about 0.2 s more a grip).",
        ),
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The distribution of labels per part over the paper's grid (no images rendered), beside
    the label noise floor, what no image shows, and a line in F_G alone."""
    from rich.progress import Progress

    from gripforce.config import parse_config
    from gripforce.errors import ConfigError
    from gripforce.experiment.census import FORCES, census
    from gripforce.experiment.census import vary as vary_census
    from gripforce.sim.config import SimConfig
    from gripforce.sim.shapes import builtin_parts

    cfg = parse_config(SimConfig, {"materials": materials}, source="--materials")
    parts = builtin_parts()
    per_pass = sum(len(p.faces) for p in parts.values()) * per_surface * len(FORCES)
    if vary is not None:
        name, _, raw = vary.partition("=")
        values = [v.strip() for v in raw.split(",") if v.strip()]
        if not name or not values:
            raise ConfigError(
                f"--vary {vary!r}: expected NAME=v1,v2,... (e.g. slip.hysteresis_alpha=0,0.1,0.2)"
            )
    with Progress(console=err_console, transient=True) as bar:
        task = bar.add_task("pulling", total=per_pass * (len(values) if vary is not None else 1))
        step = lambda n: bar.advance(task, n)  # noqa: E731
        if vary is not None:
            result = vary_census(parts, name, values, per_surface, seed, cfg, progress=step, wrench=wrench)
        else:
            result = census(parts, per_surface, seed, cfg, progress=step, wrench=wrench)
    if as_json:
        print(json.dumps(result, indent=2))
        return
    if vary is not None:
        table = Table(
            name, *_CENSUS_COLUMNS, title=f"sensitivity to {name}, all parts, {materials} materials"
        )
        levers = Table(name, *_LEVER_COLUMNS, title="the z pull's lever about the closing axis, all parts")
        unseen = Table(name, *_UNSEEN_COLUMNS, title=_UNSEEN_TITLE + ", all parts")
        for value, r in result.items():
            table.add_row(value, *_census_row(r))
            levers.add_row(value, *_lever_row(r))
            unseen.add_row(value, *_unseen_row(r))
    else:
        table = Table(
            "part", "role", *_CENSUS_COLUMNS, title=f"labels per part, simulated rig, {materials} materials"
        )
        levers = Table("part", "role", *_LEVER_COLUMNS, title="the z pull's lever about the closing axis")
        unseen = Table("part", "role", *_UNSEEN_COLUMNS, title=_UNSEEN_TITLE)
        for part, r in result.items():
            table.add_row(part, r["role"], *_census_row(r))
            levers.add_row(part, r["role"], *_lever_row(r))
            unseen.add_row(part, r["role"], *_unseen_row(r))
    console.print(table)
    console.print(levers)
    if wrench:
        console.print(unseen)


@sim_app.command("gallery")
def sim_gallery(
    out: Annotated[
        Path, typer.Option(help="PNG file to write (default: gallery.png in the working folder).")
    ] = Path("gallery.png"),
    grip_force: Annotated[float, typer.Option(help="Grip force F_G per jaw, N.")] = 40.0,
    size: Annotated[str, typer.Option(help="Image size WxH.")] = "640x480",
) -> None:
    """Image pairs of every built-in part's surfaces, side by side, in one PNG."""
    from gripforce.sim.snapshot import gallery

    path = gallery(out, grip_force, parse_size(size, "--size", (16, 12)))
    console.print(f"wrote {path}")


SensorOption = Annotated[
    str,
    typer.Option(
        "--sensor",
        help="The sensor whose calibration pack to use: gelsight_r15 or gelsight_mini (the DIGIT has no "
        "simulator).",
    ),
]


@sim_app.command("validate")
def sim_validate(
    frames: Annotated[
        str | None, typer.Option(help="Comma-separated press indices (default: all of the pack).")
    ] = None,
    sensor: SensorOption = "gelsight_r15",
    seed: Annotated[int, typer.Option(help="Seed of the rendered frames' noise.")] = 0,
    plot: Annotated[
        Path | None,
        typer.Option(
            help="Also draw one press per depth bin, real beside rendered, with both radial profiles (PNG)."
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Render taxim's real ball presses of a sensor (48 of the R1.5, 24 of the Mini) at their
    annotated centre and depth and measure contact radius (per depth bin), halo and background
    noise at two scales on real and rendered frames with one detector."""
    from dataclasses import asdict

    from gripforce.errors import ConfigError
    from gripforce.sensors import sensor_spec
    from gripforce.sim.validate import summary, validate

    spec = sensor_spec(sensor)
    chosen = None
    if frames is not None:
        try:
            chosen = [int(v) for v in frames.split(",") if v.strip()]
        except ValueError:
            raise ConfigError(
                f"--frames {frames!r}: expected comma-separated integers, e.g. 0,8,16"
            ) from None
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task(
            f"rendering taxim's {spec.title} ball presses", total=len(chosen) if chosen is not None else None
        )
        checks = validate(
            chosen, seed=seed, sensor=spec, progress=lambda k, n: bar.update(task, completed=k, total=n)
        )
    s = summary(checks)
    if plot is not None:
        from gripforce.sim.validate import plot_presses

        plot_presses(checks, plot, seed=seed, sensor=spec)
    if as_json:
        print(
            json.dumps({"sensor": spec.name, "frames": [asdict(c) for c in checks], "summary": s}, indent=2)
        )
        return
    table = Table(
        "frame",
        "depth (mm)",
        "r real (px)",
        "r rendered",
        "r error",
        "halo real",
        "halo rendered",
        "fine noise real",
        "rendered",
        "coarse noise real",
        "rendered",
        title=f"taxim's real {spec.title} ball presses against their rendering",
    )
    for c in checks:
        table.add_row(
            str(c.index),
            f"{c.depth_mm:.2f}",
            f"{c.real.radius_px:.0f}",
            f"{c.rendered.radius_px:.0f}",
            f"{100 * c.radius_error:+.1f} %",
            f"{c.real.halo:.1f}",
            f"{c.rendered.halo:.1f}",
            f"{c.real.noise.fine:.2f}",
            f"{c.rendered.noise.fine:.2f}",
            f"{c.real.noise.coarse:.2f}",
            f"{c.rendered.noise.coarse:.2f}",
        )
    console.print(table)
    console.print(
        f"{spec.title}, {s['frames']} presses: contact radius {100 * s['radius_error_mean']:+.1f} % ± "
        f"{100 * s['radius_error_std']:.1f} % (goal: within 5 % in every depth bin):"
    )
    for b in s["radius_bins"]:
        console.print(
            f"  depth {b['depth_mm'][0]:.2f}-{b['depth_mm'][1]:.2f} mm ({b['frames']} presses): radius "
            f"{b['radius_real_px']:.1f} px real (± {100 * b['radius_real_spread']:.0f} % press to press), "
            f"{b['radius_rendered_px']:.1f} rendered (median error {100 * b['radius_error_median']:+.1f} %"
            + (
                f"; even presses {100 * b['radius_error_median_even']:+.0f} %, "
                f"odd {100 * b['radius_error_median_odd']:+.0f} %)"
                if b["radius_error_median_even"] is not None and b["radius_error_median_odd"] is not None
                else ")"
            )
        )
    n = s["noise"]
    console.print(
        f"halo {100 * s['halo_error_mean']:+.0f} %; background noise on the {s['noise_frames']} odd presses "
        f"(the noise fit's held-out half), goal within 20 %: fine {n['fine']['rendered']:.2f} against "
        f"{n['fine']['real']:.2f} grey levels ({100 * n['fine']['error']:+.0f} %), coarse "
        f"{n['coarse']['rendered']:.2f} against {n['coarse']['real']:.2f} "
        f"({100 * n['coarse']['error']:+.0f} %)"
    )
    if plot is not None:
        console.print(f"plot: {plot}")


@sim_app.command("fit-noise")
def sim_fit_noise(
    sensor: SensorOption = "gelsight_r15",
    seed: Annotated[int, typer.Option(help="Seed of the noise draws the fit measures.")] = 0,
) -> None:
    """Fit a sensor's frame noise (white and smooth, at the calibration's size) on the even
    presses of its calibration pack, and print the values that gripforce.sensors holds."""
    from gripforce.sensors import sensor_spec
    from gripforce.sim.validate import fit_sensor_noise

    spec = sensor_spec(sensor)
    model, real, own = fit_sensor_noise(spec, seed)
    console.print(
        f"{spec.title}, even presses: real noise fine {real.fine:.3f}, coarse {real.coarse:.3f}, overall "
        f"{real.total:.3f} grey levels; the fitted model gives {own.fine:.3f}, {own.coarse:.3f}, "
        f"{own.total:.3f}"
    )
    print(
        f"NoiseModel(white_sigma={model.white_sigma:.5f}, smooth_sigma={model.smooth_sigma:.5f}, "
        f"smooth_length_px={model.smooth_length_px:g})"
    )
    console.print(f"gripforce.sensors holds {spec.noise} for {spec.name}")


@sim_app.command("wrench")
def sim_wrench(
    surface: SurfaceOption,
    grip_force: GripForceOption,
    part: PartOption = None,
    mesh: MeshOption = None,
    y: YOption = None,
    z: ZOption = None,
    theta: ThetaOption = 0.0,
    seed: Annotated[int, typer.Option(help="Rig seed (the trial's material is drawn from it).")] = 0,
    exponent: Annotated[
        float,
        typer.Option(
            min=1.0, max=4.0, help="n of the closed shape (default: the one fitted, docs/simulator.md)."
        ),
    ] = FITTED_EXPONENT,
    directions: Annotated[
        int, typer.Option(min=1, help="Wrench directions the closed shape is scored along.")
    ] = 40,
    plot: Annotated[Path | None, typer.Option(help="Write the surface's two slices to this PNG.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """One grip's permitted wrench on the simulated rig: each pull's capacity (along y, z, at
    45 degrees, a twist), the friction centre, and the closed shape's error against the
    integrated limit surface (docs/simulator.md, "The permitted wrench")."""
    import numpy as np

    from gripforce.sim.snapshot import grip_on_rig
    from gripforce.sim.wrench_census import plot_slices, shape_errors

    spec = _part(part, mesh)
    _, grip = grip_on_rig(spec, surface, y, z, theta, grip_force, seed=seed)
    ls = grip.limit_surface()
    ellipsoid, centred, by_exponent, from_pulls, approx = shape_errors(ls, directions)
    approx = approx.model_copy(update={"exponent": exponent})
    from gripforce.sim.wrench_census import EXPONENTS, TORQUE_EXPONENTS
    from gripforce.wrench import TORQUE_EXPONENT

    k = min(range(len(EXPONENTS)), key=lambda i: abs(EXPONENTS[i] - exponent))
    j = min(range(len(TORQUE_EXPONENTS)), key=lambda i: abs(TORQUE_EXPONENTS[i] - TORQUE_EXPONENT))
    m = TORQUE_EXPONENTS[j]
    pulls = {
        "y_n": approx.f_y_n,
        "z_n": approx.f_z_n,
        "45deg_n": ls.constrained(45.0),
        "twist_nm": ls.constrained("twist") / 1000.0,
    }
    result = {
        "part": spec.name,
        "face": surface,
        "pose": {"y_mm": grip.pose.y_mm, "z_mm": grip.pose.z_mm, "theta_deg": theta},
        "grip_force_n": grip_force,
        "slip_force_n": grip.slip_force_n,
        "pulls": pulls,
        "shape": approx.model_dump(),
        "error": {
            "ellipsoid_max": float(abs(ellipsoid).max()),
            "centred_max": float(abs(centred).max()),
            f"n{EXPONENTS[k]:g}_max": float(abs(by_exponent[k]).max()),
            f"from_pulls_n{EXPONENTS[k]:g}_m{m:g}_max": (
                None if np.isnan(from_pulls[k, j]).any() else float(abs(from_pulls[k, j]).max())
            ),
        },
    }
    where = f"y {grip.pose.y_mm:g} z {grip.pose.z_mm:g} theta {theta:g}"
    if plot is not None:
        title = f"{spec.name} {surface}, {where}, F_G {grip_force:g} N"
        result["plot"] = str(plot_slices(ls, approx, plot, title))
    if as_json:
        print(json.dumps(result, indent=2))
        return
    table = Table(
        "pull (the other axes held)",
        "capacity",
        title=f"{spec.name} {surface}, {where}, F_G {grip_force:g} N",
    )
    table.add_row("along +z (today's pull)", f"{pulls['z_n']:.2f} N")
    table.add_row("along +y", f"{pulls['y_n']:.2f} N")
    table.add_row("at 45 degrees in y-z", f"{pulls['45deg_n']:.2f} N")
    table.add_row("twist about the closing axis", f"{pulls['twist_nm']:.4f} N m")
    console.print(table)
    console.print(
        f"friction centre ({approx.y_c_mm:.2f}, {approx.z_c_mm:.2f}) mm, torque about it "
        f"{approx.m_c_nm:.4f} N m; closed shape's largest error over {len(centred)} wrench directions: "
        f"ellipsoid through the pulls {result['error']['ellipsoid_max']:.1%}, moved to the friction centre "
        f"{result['error']['centred_max']:.1%}, with n = {EXPONENTS[k]:g} {abs(by_exponent[k]).max():.1%}"
    )
    made = result["error"][f"from_pulls_n{EXPONENTS[k]:g}_m{m:g}_max"]
    console.print(
        f"from what the pulls measure (their capacities and the levers {approx.y_c_mm:+.2f}, "
        f"{-approx.z_c_mm:+.2f} mm), with n = {EXPONENTS[k]:g} and m = {m:g}: "
        + ("not of one contact" if made is None else f"largest error {made:.1%}")
    )
    if plot is not None:
        console.print(f"  wrote {plot}")


@sim_app.command("wrench-census")
def sim_wrench_census(
    per_surface: Annotated[int, typer.Option(min=1, help="Random grid poses per part surface.")] = 3,
    grip_force: Annotated[float, typer.Option(help="Grip force F_G per jaw, N.")] = 40.0,
    seed: Annotated[int, typer.Option(help="Rig seed.")] = 0,
    bounds: Annotated[
        bool,
        typer.Option(
            "--bounds",
            help="Also each part's floors: half the surface's own asymmetry, and the superellipsoid fitted "
            "to each grip's own surface (about twice the time).",
        ),
    ] = False,
    contact_map: Annotated[
        bool,
        typer.Option(
            "--contact-map",
            help="Also the shape of another kind: the surface from both jaws' indentation maps, weighted "
            "to the three pulls, at the physics grid and at 128x96 (about five times the time).",
        ),
    ] = False,
    from_frames: Annotated[
        bool,
        typer.Option(
            "--from-frames",
            help="With it (implies --contact-map), that surface from the maps a rig would have: each grip's "
            "frames at 128x96 turned into depth by photometric stereo, calibrated on the simulated "
            "sensor's ball presses (docs/simulator.md).",
        ),
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """The closed forms of circular patches, then how far each closed shape of the permitted
    wrench lies from the integrated limit surface on every built-in part (the exponents fitted
    on the training parts only); with --contact-map, the surface from the contact maps beside,
    and with --from-frames, from the maps the grips' frames give."""
    from gripforce.sim.shapes import builtin_parts
    from gripforce.sim.wrench_census import wrench_census

    parts = builtin_parts()
    total = sum(len(p.faces) for p in parts.values()) * per_surface
    with progress_bar(detail=False, transient=True) as bar:
        task = bar.add_task("grips", total=total)
        result = wrench_census(
            parts,
            per_surface,
            grip_force,
            seed,
            progress=lambda n: bar.advance(task, n),
            bounds=bounds,
            contact_map=contact_map or from_frames,
            from_frames=from_frames,
        )
    contact_map = contact_map or from_frames
    if as_json:
        print(json.dumps(result, indent=2))
        return
    closed = Table(
        "patch",
        "closed form (N mm)",
        "integrated (N mm)",
        "error",
        "pull / mu N",
        title="torque capacity of a circular patch, mu 0.3, N 40 N, a 4 mm",
    )
    for r in result["closed_forms"]:
        closed.add_row(
            str(r["patch"]),
            f"{r['closed_form_nmm']:.3f}",
            f"{r['integrated_nmm']:.3f}",
            f"{r['error']:+.2%}",
            f"{r['pull_n'] / r['mu_n']:.6f}",
        )
    console.print(closed)
    n, n_fp, m = result["exponent"], result["from_pulls_exponent"], result["torque_exponent"]
    table = Table(
        "part",
        "role",
        "grips",
        "ellipsoid through the pulls",
        "moved to the friction centre",
        f"and n = {n:g}",
        f"n = {n:g}: median",
        f"n = {n:g}: most outside",
        f"from the pulls and levers, n = {n_fp:g}, m = {m:g}",
        "its most outside",
        title=f"largest error of each closed shape over {result['directions']} wrench directions, "
        f"F_G {grip_force:g} N (n, and n and m, fitted on {', '.join(result['exponent_fitted_on'])})",
    )
    for name, r in result["parts"].items():
        table.add_row(
            name,
            r["role"],
            str(r["grips"]),
            f"{r['ellipsoid_max']:.1%}",
            f"{r['centred_max']:.1%}",
            f"{r['fitted_max']:.1%}",
            f"{r['fitted_median']:.1%}",
            f"{r['fitted_outside']:+.1%}",
            "n/a" if r["from_pulls_max"] is None else f"{r['from_pulls_max']:.1%}",
            "n/a" if r["from_pulls_outside"] is None else f"{r['from_pulls_outside']:+.1%}",
        )
    console.print(table)
    failed = sum(r["from_pulls_failed"] for r in result["parts"].values())
    if failed:
        console.print(
            f"{failed} grips' pulls were not of one contact at n = {n_fp:g}, m = {m:g} (no shape made; left "
            "out above)"
        )
    if bounds:
        floors = Table(
            "part",
            "role",
            f"from the pulls, n = {n_fp:g}, m = {m:g}",
            "any centrally symmetric shape, at least",
            "the superellipsoid fitted to each grip's own surface",
            title="what no shape of this family beats: the largest error on each part",
        )
        for name, r in result["parts"].items():
            floors.add_row(
                name,
                r["role"],
                "n/a" if r["from_pulls_max"] is None else f"{r['from_pulls_max']:.1%}",
                f"{r['symmetric_floor_max']:.1%}",
                f"{r['best_fit_max']:.1%}",
            )
        console.print(floors)
    if contact_map:
        sizes = list(next(iter(result["parts"].values()))["contact_map_max"])
        maps = Table(
            "part",
            "role",
            f"from the pulls, n = {n_fp:g}, m = {m:g}",
            *(c for k in sizes for c in (f"from the contact maps, {_map_label(k)}", "its most outside")),
            title="a shape of another kind: the surface from both jaws' indentation maps, weighted to the "
            "three pulls (largest error on each part)",
        )
        for name, r in result["parts"].items():
            maps.add_row(
                name,
                r["role"],
                "n/a" if r["from_pulls_max"] is None else f"{r['from_pulls_max']:.1%}",
                *(
                    c
                    for k in sizes
                    for c in (f"{r['contact_map_max'][k]:.1%}", f"{r['contact_map_outside'][k]:+.1%}")
                ),
            )
        console.print(maps)


def _map_label(key: str) -> str:
    if key == "physics":
        return "the physics grid"
    if key.startswith("frames "):
        return f"from the frames at {key.removeprefix('frames ').replace('x', ' x ')}"
    return f"at {key.replace('x', ' x ')}"


@sim_app.command("pull")
def sim_pull(
    surface: SurfaceOption,
    grip_force: GripForceOption,
    part: PartOption = None,
    mesh: MeshOption = None,
    y: YOption = None,
    z: ZOption = None,
    theta: ThetaOption = 0.0,
    direction: Annotated[
        str,
        typer.Option(
            help="z (the paper's pull), y, an angle in degrees from +y towards +z, or twist (about the "
            "closing axis)."
        ),
    ] = "z",
    torque_noise: Annotated[
        float | None,
        typer.Option(
            help="The wrist's torque noise, N m, for a twist and for a pull's lever (default: the "
            "simulator's, from the UR5e datasheet).",
            min=0.0,
            max=1.0,
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Rig seed.")] = 0,
    sensor: Annotated[
        str, typer.Option(help="With --stream: the jaws' sensor, gelsight_mini or gelsight_r15.")
    ] = "gelsight_mini",
    stream: Annotated[
        Path | None,
        typer.Option(
            help="Also record the pull's frame stream on a marker gel (25 Hz, 320 x 240), watch it with the "
            "slip monitor, and draw three of its frames with the dots' motion (PNG)."
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """One pull on the simulated rig along a direction of the contact plane, or one twist, as a
    campaign makes it (the staircase, the safety limits, the label rule), beside that direction's
    true capacity; with --stream, its tactile video on a marker gel, watched by the slip monitor."""
    from gripforce.experiment.campaign import TwistPlan
    from gripforce.experiment.pull import PullLimits, StepProfile, run_pull
    from gripforce.experiment.stream import SimStreamRecorder
    from gripforce.labels import LabelParams, label_pull, pull_lever
    from gripforce.sim.devices import SimArm
    from gripforce.sim.snapshot import grip_on_rig
    from gripforce.wrench import PullDirection

    spec = _part(part, mesh)
    pull_dir = PullDirection.parse(direction)
    if stream is not None:  # a marker gel, rendered at the monitor's size
        world, grip = grip_on_rig(spec, surface, y, z, theta, grip_force, (320, 240), seed, sensor=sensor)
        world.marker_gel = True
        recorder = SimStreamRecorder(world, 25.0, (320, 240))
    else:
        world, grip = grip_on_rig(
            spec, surface, y, z, theta, grip_force, seed=seed
        )  # the arm is there, gripping
        recorder = None
    if torque_noise is not None:
        world.cfg = world.cfg.model_copy(
            update={"pull": world.cfg.pull.model_copy(update={"torque_noise_nm": torque_noise})}
        )
    arm = SimArm(world)
    arm.connect()
    truth = grip.capacity_along(pull_dir)
    twist = TwistPlan()
    if pull_dir.twist:
        pulled = run_pull(arm, twist.profile, twist.limits, pull_dir, recorder)
    else:
        pulled = run_pull(arm, StepProfile(), PullLimits(), pull_dir, recorder)
    label = label_pull(
        pulled.log.t,
        pulled.log.f_des,
        pulled.log.f_z,
        twist.labels if pull_dir.twist else LabelParams(),
        passed_dz=pulled.stopped_by == "displacement",
        unit=pull_dir.unit,
    )
    result = {
        "part": spec.name,
        "face": surface,
        "pose": {"y_mm": grip.pose.y_mm, "z_mm": grip.pose.z_mm, "theta_deg": theta},
        "grip_force_n": grip_force,
        "direction": pull_dir.name,
        "beta_deg": None if pull_dir.twist else pull_dir.beta_deg,
        "unit": pull_dir.unit,
        "true_capacity_n": truth,
        "status": label.status.value,
        "f_max_n": label.f_max_n,
        "t_slip_s": label.t_slip_s,
        "stopped_by": pulled.stopped_by,
        "samples": len(pulled.log.t),
    }
    log = pulled.log
    if log.m_x is not None:  # a translation: its lever read off the wrist's torque, beside the truth
        result["lever_mm"] = (
            None if label.t_slip_s is None else pull_lever(log.t, log.f_z, log.m_x, label.t_slip_s)
        )
        result["true_lever_mm"] = grip.lever_mm(pull_dir)
    if pulled.stream is not None and stream is not None:
        result["stream"] = _watch_stream(pulled.stream, label.t_slip_s, spec.name, surface, stream)
    if as_json:
        print(json.dumps(result, indent=2))
        return
    u, digits = pull_dir.unit, pull_dir.digits
    found = (
        f"{pull_dir.peak} {label.f_max_n:.{digits}f} {u} at T_slip {label.t_slip_s:.2f} s"
        if label.f_max_n is not None
        else ""
    )
    how = (
        f"twisted about the closing axis (torque noise {world.cfg.pull.torque_noise_nm:.3g} N m)"
        if pull_dir.twist
        else f"pulled along {pull_dir.name} (beta {pull_dir.beta_deg:g} degrees)"
    )
    stopped = "rotation" if pull_dir.twist and pulled.stopped_by == "displacement" else pulled.stopped_by
    console.print(
        f"{spec.name} {surface}, y {grip.pose.y_mm:g} z {grip.pose.z_mm:g} theta {theta:g}, "
        f"F_G {grip_force:g} N, {how}: "
        f"{label.status.value} {found} "
        f"({len(pulled.log.t)} samples, stopped by {stopped}); "
        f"that direction's true capacity {truth:.{digits}f} {u}"
    )
    if "lever_mm" in result:
        read = "none" if result["lever_mm"] is None else f"{result['lever_mm']:+.2f} mm"
        noise = world.cfg.pull.torque_noise_nm
        console.print(
            f"  lever about the closing axis from the wrist's torque (noise {noise:.3g} N m): {read}; "
            f"the contact's true lever {result['true_lever_mm']:+.2f} mm"
        )
    if "stream" in result:
        st = result["stream"]
        alarm = "never" if st["alarm_s"] is None else f"at {st['alarm_s']:.2f} s"
        console.print(
            f"  frame stream: {st['frames']} frames at 25 Hz on a marker gel; the slip monitor raised SLIP "
            f"{alarm}; wrote {st['figure']}",
            highlight=False,
        )


def _watch_stream(stream, t_slip_s, part: str, surface: str, out: Path) -> dict:  # type: ignore[no-untyped-def]
    """The classical slip monitor over a pull's stream, armed on its first frame, and the figure."""
    from gripforce.monitor.plots import plot_stream
    from gripforce.monitor.slip import SlipMonitor

    monitor = SlipMonitor(stream.rate_hz)
    monitor.arm(stream.left[0], stream.right[0])
    alarm = next((t for t, a, b in stream.pairs() if monitor.update(a, b).state == "slip"), None)
    drawn = plot_stream(stream, t_slip_s, alarm, f"{part} {surface}: the simulated marker gel in a pull", out)
    return {"frames": len(stream), "alarm_s": alarm, "figure": str(drawn)}
