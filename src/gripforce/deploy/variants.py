"""A run's fast variants, checked against the ensemble they came from (docs/service.md, "Fast
variants").

A variant answers what the run's fold ensemble answers, faster: ``int8`` is the ensemble's
graph quantised (:mod:`gripforce.deploy.quantize`), ``distilled`` a student trained on the
ensemble's mean and spread (:mod:`gripforce.training.distill`). Neither is served on trust:
:func:`check_variant` scores it on the unseen parts of a dataset beside the ensemble, the
training mean and the line in F_G (the same trials, the run's own interval rule), times a
decision of each on this machine, and records the verdict in ``RUN/variants.json``. A variant
*holds* when its unseen-part RMSE is at most :data:`MAX_RMSE_LOSS_N` above the ensemble's and
its interval keeps at least :data:`MIN_COVERAGE` of the labels on every unseen part; the
predictor and the service refuse one that does not unless forced, and ``auto`` takes the
fastest that holds and is faster than the ensemble.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from gripforce.errors import GripforceError
from gripforce.metrics import INTERVAL_K_SIGMA, SAFETY_MARGIN_N, coverage_by_group, interval_half_width, rmse
from gripforce.runs import Run
from gripforce.wrench import quantity_unit, unit_digits

__all__ = [
    "VARIANTS",
    "FAST_VARIANTS",
    "MAX_RMSE_LOSS_N",
    "MAX_RMSE_LOSS_NM",
    "MAX_RMSE_LOSS_MM",
    "MIN_COVERAGE",
    "VariantCheck",
    "VariantRefused",
    "variant_file",
    "check_variant",
    "chosen_variant",
    "require_holds",
    "time_decisions",
]

VARIANTS: tuple[str, ...] = ("ensemble", "int8", "distilled")
"""``ensemble`` is the run's fold ensemble itself (PyTorch, or ``model.onnx``)."""
FAST_VARIANTS: tuple[str, ...] = ("int8", "distilled")
MAX_RMSE_LOSS_N = 0.1
"""A variant may lose at most this much unseen-part RMSE against its ensemble, N."""
MAX_RMSE_LOSS_NM = 0.0006
"""... and for a twist run, N m: to its 0.2 N m label unit what 0.1 N is to the pull's 35 N."""
MAX_RMSE_LOSS_MM = 0.06
"""... and for a lever run, mm: to its 20 mm label unit (:data:`gripforce.labels.LEVER_LABELS`)
what 0.1 N is to the pull's 35 N."""
MIN_COVERAGE = 0.90
"""... and its interval must keep at least this share of the labels on every unseen part."""


class VariantRefused(GripforceError):
    """A variant that has not been checked, or whose check does not hold."""


class VariantCheck(BaseModel):
    """One variant against its ensemble, on the same unseen trials and on the same machine."""

    model_config = ConfigDict(extra="ignore")

    variant: str
    file: str = Field(description="The variant's graph, relative to the run.")
    sha256: str = Field(description="The graph's hash when it was checked: a changed file is unchecked.")
    data: str = Field(description="The dataset whose unseen parts ('validation') it was scored on.")
    data_fingerprint: str
    trials: int
    unit: str = Field(
        "N",
        description="The unit of every RMSE, floor and loss here: the run's (N; N m a twist; mm a lever).",
    )
    rmse_n: float = Field(description="The variant's unseen-part RMSE against the labels, in ``unit``.")
    ensemble_rmse_n: float = Field(description="The ensemble's, on the same trials, in ``unit``.")
    baselines_rmse_n: dict[str, float] = Field(
        default_factory=dict, description="Each baseline's RMSE on the same trials, N (fitted at training)."
    )
    floor_n: float | None = Field(
        None, description="The label noise floor on these trials (simulated rig), N."
    )
    coverage: dict[str, float] = Field(
        description="Per unseen part: the share of labels inside its interval."
    )
    ensemble_coverage: dict[str, float]
    p50_ms: float = Field(description="One decision from two raw frames, median, ms (this machine).")
    p99_ms: float
    ensemble_p50_ms: float
    ensemble_p99_ms: float
    ensemble_backend: str = Field(
        description="What the ensemble was timed on: ONNX Runtime, its fastest form (a scratch export where "
        "the run has none)."
    )
    max_rmse_loss_n: float = Field(MAX_RMSE_LOSS_N, description="The loss allowed, in ``unit``.")
    min_coverage: float = MIN_COVERAGE
    holds: bool
    why: list[str] = Field(default_factory=list, description="What fails, where it does not hold.")

    @property
    def faster(self) -> bool:
        """Faster than the ensemble at both the median and p99, as timed in the check."""
        return self.p50_ms < self.ensemble_p50_ms and self.p99_ms < self.ensemble_p99_ms


def variant_file(run: Run, name: str) -> Path:
    """Where a variant's graph lives in its run."""
    if name == "int8":
        return run.int8_path
    if name == "distilled":
        return run.distilled_dir / "model.onnx"
    if name == "ensemble":
        return run.onnx_path
    raise GripforceError(f"variant {name!r}: must be one of {', '.join(VARIANTS)}")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _records(run: Run) -> dict[str, VariantCheck]:
    return {k: VariantCheck.model_validate(v) for k, v in run.read_variants().items()}


def _current(run: Run, check: VariantCheck) -> bool:
    path = run.root / check.file
    return path.is_file() and _sha256(path) == check.sha256


def require_holds(run: Run, name: str, force: bool = False) -> VariantCheck | None:
    """The variant's check, refused (:class:`VariantRefused`) where there is none, its file has
    changed since, or it does not hold; ``force`` lets it through (None where unchecked)."""
    check = _records(run).get(name)
    why = None
    if check is None:
        why = "it has not been checked against the ensemble"
    elif not _current(run, check):
        why = f"{check.file} has changed since it was checked"
    elif not check.holds:
        why = "its check does not hold: " + "; ".join(check.why)
    if why is not None and not force:
        raise VariantRefused(
            f"{run.root}: variant {name!r} refused: {why} (check it: 'gripforce variants --run {run.root} "
            f"--check {name}'; --ignore-check, force=True in Python, serves it anyway)"
        )
    return check


def chosen_variant(run: Run) -> str:
    """``auto``'s choice: the checked variant that holds, is unchanged and is fastest at p99, where
    it is faster than the ensemble on ONNX Runtime (as its check timed both); else ``ensemble``
    (``model.onnx`` where exported, else PyTorch: export a run before serving it)."""
    good = [c for c in _records(run).values() if c.holds and c.faster and _current(run, c)]
    return min(good, key=lambda c: c.p99_ms).variant if good else "ensemble"


def random_frames(frame_size: tuple[int, int], seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Two raw frames of ``frame_size`` (W, H) of uniform noise: what the benchmarks time a
    decision on (its cost does not depend on the pixels)."""
    w, h = frame_size
    rng = np.random.default_rng(seed)
    return (
        rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
        rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
    )


def time_decisions(pred: Any, frames: tuple[np.ndarray, np.ndarray], n: int) -> dict[str, float]:
    """One decision's latency from two raw frames (resize, normalise, the graph, the decision), ms.
    A lever run decides nothing alone: its prediction is timed, what the wrench decision takes."""
    import time

    from gripforce.deploy.decision import decide

    theta = 0.0 if pred.theta else None
    for _ in range(3):
        pred.predict(*frames, theta, 40.0, "face")
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        answer = pred.predict(*frames, theta, 40.0, "face")
        if pred.target == "capacity":
            decide(answer, 10.0)
        times.append(time.perf_counter() - t0)
    ms = np.array(times) * 1e3
    return {
        "calls": n,
        "min_ms": float(ms.min()),
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "mean_ms": float(ms.mean()),
    }


def _graph_outputs(
    path: Path, pairs: np.ndarray, cache: Any, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A variant graph's mean and spread (normalised) on cache rows, in batches."""
    import onnx
    import onnxruntime as ort

    from gripforce.deploy.predictor import onnx_feeder

    props = {p.key: p.value for p in onnx.load(str(path), load_external_data=False).metadata_props}
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    feed = onnx_feeder(session)
    means, spreads = [], []
    for start in range(0, rows.size, 64):
        r = rows[start : start + 64]
        out = session.run(
            None,
            feed(
                np.ascontiguousarray(pairs[r]),
                cache.theta[r].astype(np.float32),
                cache.grip_force_n[r].astype(np.float32),
                cache.lateral[r].astype(np.float32),
            ),
        )[0]
        if props.get("output", "members") == "mean_spread":
            means.append(out[:, 0])
            spreads.append(out[:, 1])
        else:
            means.append(out.mean(1))
            spreads.append(out.std(1) if out.shape[1] > 1 else np.zeros(len(r)))
    return np.concatenate(means), np.concatenate(spreads)


def _time_both(folder: Run, name: str, repeats: int) -> tuple[dict[str, float], dict[str, float], str]:
    """One decision of the ensemble on ONNX Runtime (its fastest form: a scratch export where the
    run has none, so the run is not written) and of the variant, on the same frames."""
    import tempfile

    from gripforce.deploy.bench import _scratch_copy
    from gripforce.deploy.export import export_onnx
    from gripforce.deploy.predictor import Predictor

    fast = Predictor.load(folder.root, variant=name, force=True)
    frames = random_frames(fast.frame_size)
    with tempfile.TemporaryDirectory() as tmp:
        source_run = folder.root
        if not folder.onnx_path.is_file():
            source_run = _scratch_copy(folder.root, Path(tmp) / "run")
            export_onnx(source_run)
        source = Predictor.load(source_run, "onnx", variant="ensemble")
        t_source = time_decisions(source, frames, repeats)
    return t_source, time_decisions(fast, frames, repeats), source.backend


def check_variant(
    run: Path,
    name: str,
    data: Path | None = None,
    repeats: int = 50,
    progress: Callable[[str], None] | None = None,
) -> VariantCheck:
    """Score variant ``name`` on the unseen parts of ``data`` (default: the run's dataset) beside
    the ensemble, time both, and record the verdict in ``variants.json``."""
    import onnx

    from gripforce.baselines import design_matrix
    from gripforce.data.cache import build_cache, target_rule
    from gripforce.data.preprocess import PreprocessSpec
    from gripforce.data.store import Dataset
    from gripforce.training.trainer import predict_rows, resolve_device

    if name not in FAST_VARIANTS:
        raise GripforceError(f"variant {name!r}: a check is for a fast variant ({', '.join(FAST_VARIANTS)})")
    folder = Run.open(run)
    path = variant_file(folder, name)
    if not path.is_file():
        how = "gripforce export --run RUN --variant int8" if name == "int8" else "gripforce distill --run RUN"
        raise GripforceError(f"{path}: missing: make the {name} variant first ({how})")
    data = Path(data or folder.record.dataset)
    props = {p.key: p.value for p in onnx.load(str(path), load_external_data=False).metadata_props}
    import json

    v_spec = PreprocessSpec.model_validate(json.loads(props["gripforce_info"])["preprocess"])
    models, infos = folder.load_models()
    spec = PreprocessSpec.model_validate(infos[0]["preprocess"])
    say = progress or (lambda what: None)
    with Dataset.open(data) as ds:
        say("caching the frames")
        cache = build_cache(ds, tuple(spec.input_size), pull=folder.record.pull, target=folder.record.target)
        v_cache = (
            cache
            if v_spec.input_size == spec.input_size
            else build_cache(
                ds, tuple(v_spec.input_size), pull=folder.record.pull, target=folder.record.target
            )
        )
        label_scale = target_rule(ds, folder.record.pull, folder.record.target).scale_n
    rows = cache.rows("validation")
    if rows.size == 0:
        raise GripforceError(f"{data}: no trial of split 'validation': a variant is checked on unseen parts")
    if not np.array_equal(cache.ids, v_cache.ids):
        raise GripforceError(f"{data}: its caches at two sizes list different trials; rebuild them")
    say(f"the ensemble on {rows.size} unseen trials")
    dev = resolve_device("cpu")
    member = np.stack([predict_rows(m, cache, rows, spec, dev) for m in models])
    e_mean, e_spread = member.mean(0), (member.std(0) if len(models) > 1 else np.zeros(rows.size))
    say(f"the {name} variant on the same trials")
    v_mean, v_spread = _graph_outputs(path, v_cache.pairs, v_cache, rows)
    labels = cache.labels[rows]
    parts = [cache.parts[r] for r in rows]
    cv = folder.cv()
    cv_p = float(cv.precision_n) if cv is not None and cv.precision_n is not None else 0.0

    def covered(mean: np.ndarray, spread: np.ndarray) -> dict[str, float]:
        half = interval_half_width(spread * label_scale, cv_p, INTERVAL_K_SIGMA)
        m = mean * label_scale
        groups = coverage_by_group(labels * label_scale, m - half, m + half, SAFETY_MARGIN_N, parts)
        return {str(k): c.inside for k, c in groups.items() if k != "all"}

    baselines = {
        b: rmse(labels, design_matrix(b, cache.features(rows)) @ np.asarray(c, float), label_scale)
        for b, c in (cv.baseline_coefficients if cv is not None else {}).items()
    }
    truths = cache.true_labels[rows]
    floor = rmse(truths, labels, label_scale) if np.isfinite(truths).all() else None
    say("timing a decision of each")
    t_source, t_fast, source_backend = _time_both(folder, name, repeats)
    v_rmse, e_rmse = rmse(labels, v_mean, label_scale), rmse(labels, e_mean, label_scale)
    coverage = covered(v_mean, v_spread)
    why = []
    u = quantity_unit(folder.record.pull, folder.record.target)
    d = unit_digits(u)
    max_loss = {"N m": MAX_RMSE_LOSS_NM, "mm": MAX_RMSE_LOSS_MM}.get(u, MAX_RMSE_LOSS_N)
    if v_rmse > e_rmse + max_loss:
        why.append(
            f"unseen-part RMSE {v_rmse:.{d}f} {u} against the ensemble's {e_rmse:.{d}f} {u} (at most "
            f"{max_loss:g} {u} more)"
        )
    why += [
        f"{part}: {100 * share:.0f} % of labels inside the interval (at least {100 * MIN_COVERAGE:.0f} %)"
        for part, share in coverage.items()
        if share < MIN_COVERAGE
    ]
    check = VariantCheck(
        variant=name,
        file=str(path.relative_to(folder.root)),
        sha256=_sha256(path),
        data=str(data.resolve()),
        data_fingerprint=cache.fingerprint,
        trials=int(rows.size),
        unit=u,
        rmse_n=v_rmse,
        ensemble_rmse_n=e_rmse,
        baselines_rmse_n=baselines,
        floor_n=floor,
        coverage=coverage,
        ensemble_coverage=covered(e_mean, e_spread),
        p50_ms=t_fast["p50_ms"],
        p99_ms=t_fast["p99_ms"],
        ensemble_p50_ms=t_source["p50_ms"],
        ensemble_p99_ms=t_source["p99_ms"],
        ensemble_backend=source_backend,
        max_rmse_loss_n=max_loss,
        holds=not why,
        why=why,
    )
    folder.write_variant(name, check.model_dump(mode="json"))
    return check
