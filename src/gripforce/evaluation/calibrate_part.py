"""Calibrating a run to one part from a few labelled pulls, and measuring what that buys.

``calibrate_part`` fits :func:`gripforce.scale_fit.fit_scale` on the first K pulls (by trial
id, as a campaign with ``--limit K`` records them) of a part, predicted by the run's fold
ensemble; ``calibration_curve`` measures, per unseen part, the error on that part's other
pulls after K = 0, 3, 10, 30 calibration pulls (random draws of K, seeded).
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from gripforce.data.cache import build_cache
from gripforce.data.preprocess import PreprocessSpec
from gripforce.data.store import Dataset
from gripforce.errors import GripforceError
from gripforce.labels import LabelParams
from gripforce.metrics import accuracy_precision
from gripforce.runs import PartCalibration, Run
from gripforce.scale_fit import fit_scale, pull_noise_sd
from gripforce.training.trainer import predict_rows, resolve_device

__all__ = ["PartPulls", "calibrate_part", "calibration_curve", "part_pulls"]


@dataclass(frozen=True)
class PartPulls:
    """One part's labelled pulls in a dataset, with the run's ensemble prediction of each (N)."""

    part: str
    ids: np.ndarray
    labels_n: np.ndarray
    predicted_n: np.ndarray


def part_pulls(
    run: Run, data: Path, parts: list[str] | None = None, device: str = "auto"
) -> dict[str, PartPulls]:
    """The pulls of ``parts`` (default: every part of split 'validation') in ``data``, in trial
    id order, each predicted by the mean of the run's fold models.

    Raises:
        GripforceError: a lever run (a part's calibration scales a capacity; a lever is a length).
    """
    if run.record.target == "lever":
        raise GripforceError(
            f"{run.root}: a lever run (target lever); a part's calibration scales a capacity, not where "
            "it acts"
        )
    models, infos = run.load_models()
    spec = PreprocessSpec.model_validate(infos[0]["preprocess"])
    labels = LabelParams.model_validate(infos[0]["labels"])
    dev = resolve_device(device)
    with Dataset.open(data) as ds:
        cache = build_cache(ds, tuple(spec.input_size), pull=run.record.pull)
    if parts is None:
        parts = sorted({cache.parts[r] for r in cache.rows("validation")})
    have = set(cache.parts)
    unknown = [p for p in parts if p not in have]
    if unknown:
        raise GripforceError(
            f"{data}: no labelled pulls of part(s) {', '.join(unknown)} (parts there: "
            f"{', '.join(sorted(have))})"
        )
    for m in models:
        m.to(dev)
    out = {}
    for part in parts:
        rows = np.array(
            sorted((r for r, p in enumerate(cache.parts) if p == part), key=lambda r: int(cache.ids[r])),
            np.int64,
        )
        pred = np.mean([predict_rows(m, cache, rows, spec, dev) for m in models], axis=0)
        out[part] = PartPulls(
            part,
            cache.ids[rows].astype(np.int64),
            cache.labels[rows] * labels.scale_n + labels.f_min_n,
            pred * labels.scale_n + labels.f_min_n,
        )
    return out


def _noise(run: Run) -> tuple[tuple[float, float] | None, float]:
    """The run's noise line (None for a run trained before it) and its CV precision, N."""
    cv = run.cv()
    if cv is None or not cv.precision_n:
        raise GripforceError(
            f"{run.root}: no cross-validated precision (cv.json); finish training the run first"
        )
    return cv.residual_sd, float(cv.precision_n)


def calibrate_part(
    run_path: Path, data: Path, part: str, pulls: int | None = None, device: str = "auto"
) -> PartCalibration:
    """Fit ``part``'s scale on its first ``pulls`` labelled pulls in ``data`` (all of them by
    default) and store it in the run; returns it."""
    run = Run.open(run_path)
    got = part_pulls(run, data, [part], device)[part]
    k = got.ids.size if pulls is None else pulls
    if not 1 <= k <= got.ids.size:
        raise GripforceError(
            f"pulls = {pulls}: {data} has {got.ids.size} labelled pulls of '{part}'; give 1..{got.ids.size}"
        )
    scale, sd = fit_scale(
        got.predicted_n[:k], got.labels_n[:k], pull_noise_sd(got.predicted_n[:k], *_noise(run))
    )
    with Dataset.open(data) as ds:
        fingerprint = ds.fingerprint()
    cal = PartCalibration(
        part=part,
        scale=scale,
        scale_sd=sd,
        pulls=k,
        trial_ids=got.ids[:k].tolist(),
        dataset=str(Path(data).resolve()),
        data_fingerprint=fingerprint,
        created=datetime.now(UTC).isoformat(timespec="seconds"),
    )
    run.add_calibration(cal)
    return cal


def calibration_curve(
    run_path: Path,
    data: Path,
    ks: tuple[int, ...] = (0, 3, 10, 30),
    draws: int = 200,
    seed: int = 0,
    device: str = "auto",
) -> list[dict[str, Any]]:
    """Per unseen part and K: the mean over ``draws`` random sets of K calibration pulls of
    |A| and P on the part's other pulls (never the ones calibrated on), and of the scale."""
    run = Run.open(run_path)
    noise = _noise(run)
    rng = np.random.default_rng(seed)
    rows = []
    for part, got in part_pulls(run, data, None, device).items():
        n = got.ids.size
        for k in ks:
            if k >= n:
                continue
            acc, prec, scales = [], [], []
            for _ in range(draws if k else 1):
                pick = rng.choice(n, size=k, replace=False) if k else np.zeros(0, np.int64)
                rest = np.setdiff1d(np.arange(n), pick)
                scale, _ = (
                    fit_scale(
                        got.predicted_n[pick],
                        got.labels_n[pick],
                        pull_noise_sd(got.predicted_n[pick], *noise),
                    )
                    if k
                    else (1.0, 0.0)
                )
                a, p = accuracy_precision(
                    got.labels_n[rest], scale * got.predicted_n[rest], scale=1.0
                )  # already N
                acc.append(abs(a))
                prec.append(p)
                scales.append(scale)
            rows.append(
                {
                    "part": part,
                    "pulls": k,
                    "scored_pulls": n - k,
                    "abs_accuracy_n": float(np.mean(acc)),
                    "precision_n": float(np.mean(prec)),
                    "scale": float(np.mean(scales)),
                    "draws": len(acc),
                }
            )
    return rows
