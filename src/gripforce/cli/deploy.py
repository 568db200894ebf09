"""Deployment: ``predict``, ``export``, ``serve``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from gripforce.cli._app import app, console, err_console
from gripforce.cli.options import LeverRunY, LeverRunZ, TwistRun, capacity_runs
from gripforce.errors import GripforceError
from gripforce.metrics import SAFETY_MARGIN_N, SAFETY_MARGIN_NM
from gripforce.wrench import CENTRE_RADIUS_MM, PullDirection, unit_digits

if TYPE_CHECKING:
    from gripforce.deploy.predictor import Prediction


@app.command()
def predict(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    left: Annotated[Path, typer.Argument(help="Left jaw's frame (PNG).")],
    right: Annotated[Path, typer.Argument(help="Right jaw's frame (PNG).")],
    theta: Annotated[
        float | None, typer.Option(help="Grip rotation theta, degrees (for models that take it).")
    ] = None,
    grip_force: Annotated[
        float | None, typer.Option(help="Commanded grip force F_G per jaw, N (for models that take it).")
    ] = None,
    surface: Annotated[
        str | None, typer.Option(help="The gripped surface, face or lateral (for models that take it).")
    ] = None,
    part: Annotated[
        str | None,
        typer.Option(
            help="The part gripped: its calibration (gripforce calibrate) is applied when the run has one."
        ),
    ] = None,
    required_force: Annotated[
        float | None,
        typer.Option(
            help="Force the next step needs, N (a torque in N m for a twist run): gives PROCEED or REGRIP."
        ),
    ] = None,
    margin: Annotated[
        float | None,
        typer.Option(
            min=0,
            max=100,
            help="Safety margin below the interval's lower end, in the run's unit "
            f"(default {SAFETY_MARGIN_N:g} N, {SAFETY_MARGIN_NM:g} N m for a twist run).",
        ),
    ] = None,
    wrench: Annotated[
        tuple[float, float, float] | None,
        typer.Option(
            metavar="FY FZ MX",
            help="The process wrench (f_y N, f_z N, m_x N m, gripper frame): PROCEED or REGRIP on the shape "
            "of three capacities; --run is then the z run, with --run-y and --run-twist, or one model of all "
            "three (train --pull z,y,twist) alone (docs/service.md).",
        ),
    ] = None,
    run_y: Annotated[Path | None, typer.Option(help="With --wrench: the run trained with --pull y.")] = None,
    run_twist: TwistRun = None,
    run_lever_z: LeverRunZ = None,
    run_lever_y: LeverRunY = None,
    centre_radius: Annotated[
        float | None,
        typer.Option(
            min=0,
            max=20,
            help="With --wrench and no lever runs: the friction centre is taken within this distance of the "
            f"closing axis, mm (default {CENTRE_RADIUS_MM:g}).",
        ),
    ] = None,
    backend: Annotated[str, typer.Option(help="torch, onnx or auto.")] = "auto",
    variant: Annotated[
        str,
        typer.Option(
            help="auto (the fastest checked variant that holds), ensemble, int8 or distilled "
            "(docs/service.md)."
        ),
    ] = "auto",
    force: Annotated[
        bool, typer.Option("--ignore-check", help="Serve a variant even where its check does not hold.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Predict the permitted force of one grip from its two frames, and decide."""
    from gripforce.data.images import read_png
    from gripforce.deploy.decision import DecisionRule, answer
    from gripforce.deploy.predictor import InputError, Predictor

    if backend not in ("torch", "onnx", "auto"):
        raise GripforceError(f"--backend {backend!r}: must be torch, onnx or auto")
    run, run_y, run_twist = capacity_runs(run, run_y, run_twist, decides_wrench=wrench is not None)
    runs = {"y": run_y, "z": run, "twist": run_twist, "lever_z": run_lever_z, "lever_y": run_lever_y}
    if (
        wrench is not None
        or centre_radius is not None
        or any(v is not None for k, v in runs.items() if k != "z")
    ):
        _predict_wrench(
            runs,
            wrench,
            centre_radius,
            left,
            right,
            (theta, grip_force, surface, part),
            required_force,
            margin,
            backend,
            variant,
            force,
            as_json,
        )
        return
    pred = Predictor.load(run, backend, variant=variant, force=force)  # type: ignore[arg-type]
    frames = (
        read_png(left, "left", pred.frame_size, InputError),
        read_png(right, "right", pred.frame_size, InputError),
    )
    p = pred.predict(*frames, theta, grip_force, surface, part)
    if p.target == "lever":
        _print_lever(p, pred.members, required_force, margin, as_json)
        return
    u = PullDirection.parse(p.pull).unit
    rule = DecisionRule.for_unit(u, margin)
    out = answer(p, rule, required_force)
    if as_json:
        print(json.dumps(out, indent=2))
        return
    d = unit_digits(u) - 1  # a tenth of a newton, a thousandth of a N m
    if p.pull == "twist":
        what = "safe torque about the closing axis (the run's twist)"
    else:
        what = "safe force" + ("" if p.pull == "z" else f" along {p.pull} (the run's pull direction)")
    console.print(
        f"{what} {out['safe_force_n']:.{d}f} {u} (the interval's lower end {p.lower_n:.{d}f} {u} less the "
        f"{rule.margin_n:g} {u} margin)"
    )
    console.print(
        f"point estimate {p.force_n:.{d}f} {u}, interval {p.lower_n:.{d}f} .. {p.upper_n:.{d}f} {u} "
        f"({pred.members} members, spread {p.spread_n:.{d + 1}f} {u}, {p.backend}, variant {pred.variant})"
    )
    if part is not None:
        c = p.calibration
        console.print(
            f"part {part}: "
            + (
                f"calibrated on {c['pulls']} pulls, scale {c['scale']:.3f} ± {c['scale_sd']:.3f}"
                if c
                else "uncalibrated (gripforce calibrate --run RUN --data DIR --part NAME)"
            ),
            highlight=False,
        )
    if "decision" in out:
        d = out["decision"]
        console.print(f"{d['action']}: {d['reason']}")


def _print_lever(
    p: Prediction, members: int, required_force: float | None, margin: float | None, as_json: bool
) -> None:
    """``predict`` with a lever run: where its pull's resistance acts, with the interval; no decision."""
    if required_force is not None or margin is not None:
        raise GripforceError(
            "--required-force, --margin: a lever run predicts where the pull's resistance acts, not a "
            "capacity; it decides nothing alone (give it to --wrench as --run-lever-z or --run-lever-y)"
        )
    if as_json:
        print(json.dumps({"lever_mm": p.force_n, "unit": "mm", "prediction": p.to_dict()}, indent=2))
        return
    what = "the friction centre's y_c" if p.pull == "z" else "minus the friction centre's z_c"
    console.print(
        f"lever of the {p.pull} pull ({what}) {p.force_n:+.2f} mm, interval {p.lower_n:+.2f} .. "
        f"{p.upper_n:+.2f} mm ({members} members, spread {p.spread_n:.3f} mm, {p.backend})"
    )


def _predict_wrench(
    runs: dict[str, Path | None],
    wrench: tuple[float, float, float] | None,
    centre_radius: float | None,
    left: Path,
    right: Path,
    grip: tuple[float | None, float | None, str | None, str | None],
    required_force: float | None,
    margin: float | None,
    backend: str,
    variant: str,
    force: bool,
    as_json: bool,
) -> None:
    """``predict --wrench``: the three capacities and the decision on the process wrench."""
    from gripforce.data.images import read_png
    from gripforce.deploy.predictor import InputError
    from gripforce.deploy.wrench_decision import WrenchPredictor, WrenchRule, wrench_answer

    if wrench is None or runs["y"] is None or runs["twist"] is None:
        missing = [
            n
            for n, v in (("--wrench", wrench), ("--run-y", runs["y"]), ("--run-twist", runs["twist"]))
            if v is None
        ]
        raise GripforceError(
            f"{', '.join(missing)}: a decision on a process wrench takes --wrench FY FZ MX with the three "
            "capacity runs (--run for z, --run-y, --run-twist)"
        )
    if required_force is not None or margin is not None:
        raise GripforceError(
            "--required-force and --margin decide on one force; with --wrench the wrench decides (leave them "
            "out)"
        )
    given = {k: v for k, v in runs.items() if v is not None}
    wp = WrenchPredictor.load(given, backend, variant, force)  # type: ignore[arg-type]
    frames = (
        read_png(left, "left", wp.frame_size, InputError),
        read_png(right, "right", wp.frame_size, InputError),
    )
    caps = wp.predict(*frames, *grip)
    rule = WrenchRule() if centre_radius is None else WrenchRule(centre_radius_mm=centre_radius)
    out = wrench_answer(caps, rule, wrench)
    if as_json:
        print(json.dumps(out, indent=2))
        return
    shown = (
        ("y", "F_y", "N", 2),
        ("z", "F_z", "N", 2),
        ("twist", "M_x", "N m", 4),
        ("lever_z", "lever of the z pull (y_c)", "mm", 2),
        ("lever_y", "lever of the y pull (-z_c)", "mm", 2),
    )
    for name, label, unit, d in shown:
        p = getattr(caps, name)
        if p is None:
            continue
        console.print(
            f"{label} {p.force_n:.{d}f} {unit}, interval {p.lower_n:.{d}f} .. {p.upper_n:.{d}f} {unit} "
            f"(spread {p.spread_n:.{d + 1}f} {unit}; {wp.predictors[name].run})",
            highlight=False,
        )
    dec = out["decision"]
    scale = dec["safe_scale"]
    console.print(
        f"{dec['action']}: wrench ({wrench[0]:g} N, {wrench[1]:g} N, {wrench[2]:g} N m): {dec['reason']}"
        + (f"; it would proceed up to {scale:.2f} x this wrench" if scale is not None else ""),
        highlight=False,
    )


@app.command()
def export(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    format: Annotated[str, typer.Option("--format", help="onnx")] = "onnx",
    members: Annotated[int | None, typer.Option(help="Export only the first N fold models.")] = None,
    variant: Annotated[
        str,
        typer.Option(
            help="ensemble (the fold models as they are), or int8: quantised, calibrated on the run's "
            "training "
            "frames, then checked against the ensemble on unseen parts (docs/service.md)."
        ),
    ] = "ensemble",
    data: Annotated[
        Path | None, typer.Option(help="--variant int8: check it on this dataset's unseen parts.")
    ] = None,
    force: Annotated[
        bool,
        typer.Option("--ignore-check", help="--variant int8: keep it servable even where it loses accuracy."),
    ] = False,
) -> None:
    """Export a run's fold ensemble as one ONNX graph (checked against PyTorch within 1e-5), or
    its INT8 variant (checked against the ensemble on unseen parts)."""
    from gripforce.deploy.export import export_onnx

    if format != "onnx":
        raise GripforceError(f"--format {format!r}: only onnx is supported")
    if variant == "int8":
        from gripforce.cli.fast import check_and_report
        from gripforce.deploy.quantize import export_int8

        if members is not None:
            raise GripforceError("--members: the int8 variant quantises every member; leave it out")
        path, diff = export_int8(run)
        console.print(f"wrote {path} (largest difference to the float graph {diff:.3f} label units)")
        check_and_report(run, "int8", data, force)
        return
    if variant != "ensemble":
        raise GripforceError(
            f"--variant {variant!r}: export makes ensemble or int8 (a distilled student: gripforce distill)"
        )
    path, diff = export_onnx(run, members)
    console.print(f"wrote {path} (largest difference to PyTorch {diff:.1e})")


@app.command()
def serve(
    run: Annotated[Path, typer.Option(help="Training run folder.")],
    host: Annotated[str, typer.Option(help="Address to listen on (loopback by default).")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="Port.")] = 8000,
    token: Annotated[
        str | None,
        typer.Option(envvar="GRIPFORCE_TOKEN", help="Require this bearer token (or $GRIPFORCE_TOKEN)."),
    ] = None,
    backend: Annotated[str, typer.Option(help="torch, onnx or auto.")] = "auto",
    members: Annotated[
        int | None, typer.Option(help="Serve only the first N fold models (torch backend).")
    ] = None,
    margin: Annotated[
        float | None,
        typer.Option(
            min=0,
            max=100,
            help=f"Decision safety margin in the run's unit (default {SAFETY_MARGIN_N:g} N, "
            f"{SAFETY_MARGIN_NM:g} N m for a twist run).",
        ),
    ] = None,
    max_body_mb: Annotated[float, typer.Option(min=0.01, max=1024, help="Largest request body, MB.")] = 8.0,
    timeout: Annotated[
        float, typer.Option(min=0.1, max=600, help="Request head and body must arrive within this, s.")
    ] = 10.0,
    monitor_params: Annotated[
        Path | None, typer.Option(help="The slip monitor's settings for /v1/monitor (YAML).")
    ] = None,
    monitor_model: Annotated[
        Path | None,
        typer.Option(help="The learned slip monitor's model for /v1/monitor?method=learned (JSON)."),
    ] = None,
    variant: Annotated[
        str,
        typer.Option(
            help="auto (the fastest checked variant that holds), ensemble, int8 or distilled "
            "(docs/service.md)."
        ),
    ] = "auto",
    force: Annotated[
        bool, typer.Option("--ignore-check", help="Serve a variant even where its check does not hold.")
    ] = False,
    run_y: Annotated[
        Path | None,
        typer.Option(
            help="With --run-twist: serve /v1/predict/wrench, --run as the z run (docs/service.md); a --run "
            "of the z, y and twist capacities in one model (train --pull z,y,twist) serves it alone."
        ),
    ] = None,
    run_twist: TwistRun = None,
    run_lever_z: LeverRunZ = None,
    run_lever_y: LeverRunY = None,
    centre_radius: Annotated[
        float,
        typer.Option(
            min=0,
            max=20,
            help="/v1/predict/wrench: the friction centre's distance from the axis, at most, mm.",
        ),
    ] = CENTRE_RADIUS_MM,
) -> None:
    """Serve grip decisions over HTTP (FastAPI; OpenAPI at /docs) and the slip monitor's stream
    (WebSocket /v1/monitor)."""
    import uvicorn

    from gripforce.deploy.decision import DecisionRule
    from gripforce.deploy.predictor import Predictor
    from gripforce.deploy.service import create_app, server_config
    from gripforce.deploy.wrench_decision import WrenchRule

    if host not in ("127.0.0.1", "localhost", "::1") and token is None:
        err_console.print(
            f"warning: serving on {host} without a token: anyone who reaches it can query the model"
        )
    from gripforce.config import load_config
    from gripforce.monitor import MonitorParams
    from gripforce.monitor.learned import load_model

    run, run_y, run_twist = capacity_runs(run, run_y, run_twist, decides_wrench=True)
    watch = None if monitor_params is None else load_config(MonitorParams, monitor_params)
    learned = None if monitor_model is None else load_model(monitor_model)
    several = run_y is not None and run_twist is not None  # the wrench's runs answer in this process too
    pred = Predictor.load(run, backend, members=members, variant=variant, force=force, spin=not several)  # type: ignore[arg-type]
    err_console.print(f"serving {pred.run}: variant {pred.variant} on {pred.backend}")
    wrench = None
    if (run_y is None) != (run_twist is None):
        raise GripforceError("--run-y and --run-twist: the wrench decision takes both (with --run as z)")
    if run_y is None and (run_lever_z is not None or run_lever_y is not None):
        raise GripforceError(
            "--run-lever-z, --run-lever-y: only with the wrench decision's --run-y and --run-twist"
        )
    if run_y is not None and run_twist is not None:
        from gripforce.deploy.wrench_decision import WrenchPredictor

        others = {"y": run_y, "twist": run_twist, "lever_z": run_lever_z, "lever_y": run_lever_y}
        loaded = {
            k: Predictor.load(v, backend, members=members, variant=variant, force=force, spin=False)  # type: ignore[arg-type]
            for k, v in others.items()
            if v is not None
        }
        wrench = WrenchPredictor({"z": pred, **loaded})
        err_console.print(
            "and /v1/predict/wrench with "
            + ", ".join(f"{v} ({k})" for k, v in others.items() if v is not None)
        )
    app = create_app(
        pred,
        token,
        int(max_body_mb * 1024 * 1024),
        DecisionRule.for_unit(PullDirection.parse(pred.pull).unit, margin),
        body_timeout_s=timeout,
        monitor=watch,
        monitor_model=learned,
        wrench=wrench,
        wrench_rule=None if wrench is None else WrenchRule(centre_radius_mm=centre_radius),
    )
    uvicorn.Server(server_config(app, host, port, header_timeout_s=timeout, log_level="info")).run()
