"""``gripforce bench learn``: a learning curve. One training config at several training-set
sizes (a seeded sample of the training trials each), every run scored on the same unseen
parts beside the baselines fitted on the same trials and the label noise floor: would more
trials close the gap?"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gripforce.evaluation.evaluate import evaluate_run, summarize
from gripforce.evaluation.plots import learning_plot
from gripforce.runs.results import SplitKind
from gripforce.training.config import TrainConfig
from gripforce.training.run import train_run
from gripforce.training.trainer import EpochReport

__all__ = ["learning_curve"]


def learning_curve(
    data: Path,
    cfg: TrainConfig,
    sizes: list[int],
    out: Path,
    say: Callable[[str], None] = lambda _: None,
    on_epoch: Callable[[EpochReport], None] | None = None,
) -> list[dict[str, Any]]:
    """Train ``cfg`` with ``max_trials`` = each of ``sizes`` into ``out/trials-<n>`` (resumable),
    evaluate each on the unseen parts; writes ``learning.json`` and ``learning.png``.
    ``on_epoch`` is called after every epoch of every run (progress)."""
    if not sizes or any(n < cfg.folds for n in sizes):
        raise ValueError(f"sizes {sizes}: give at least one size, each at least the {cfg.folds} folds")
    rows, todo = [], sorted(set(sizes))
    for i, n in enumerate(todo):
        run = out / f"trials-{n}"
        say(f"[{i + 1}/{len(todo)}] {cfg.model}: {n} training trials -> {run}")
        cv = train_run(data, cfg.model_copy(update={"max_trials": n}), run, on_epoch=on_epoch)
        unseen = summarize(evaluate_run(run, data)).split(SplitKind.UNSEEN)
        if unseen is None:
            raise ValueError(f"{data}: no trials of split 'validation' to draw a learning curve on")
        rows.append(
            {
                "trials": int(cv.trials if cv is not None and cv.trials is not None else n),
                "model": cfg.model,
                "rmse_n": unseen.rmse_n,
                "baselines": {b: v.rmse_n for b, v in unseen.baselines.items()},
                "baseline_names": {b: v.what for b, v in unseen.baselines.items()},
                "noise_floor_rmse_n": unseen.label_noise_floor.rmse_n if unseen.label_noise_floor else None,
                "unseen_trials": unseen.trials,
                "run": str(run),
            }
        )
    out.mkdir(parents=True, exist_ok=True)
    (out / "learning.json").write_text(json.dumps(rows, indent=1))
    learning_plot(
        rows, f"{cfg.model}: RMSE on the unseen parts against training trials", out / "learning.png"
    )
    return rows
