"""A run of several pulls' capacities with one model (``TrainConfig.pull`` naming several, as
``z,y,twist``), and each of its outputs served as a run of one pull.

The model has an output per pull and one trunk. A pull destroys its grip, so a trial labels one
direction alone: each trial's loss is on its own direction's output (a masked multi-task loss),
its label on that direction's scale (an N m twist weighs as an N pull). The folds are the run's
folds over all of its trials, so a part is held out of every output together.

    RUN/run.json, RUN/fold-<k>/...     the shared model (an output per pull), as any run's
    RUN/heads/<pull>/run.json          a record of that pull alone: the config with ``pull`` that
                                       pull and ``model_args`` its output, the label rule its own
    RUN/heads/<pull>/fold-<k>/model.pt the fold's model answering that output alone: what
                                       evaluate, predict, export and the decision load
    RUN/heads/<pull>/cv.json           that output's cross-validated error beside its baselines

Every head holds the whole model (a fold's checkpoint once per head): reading a head needs
nothing of the others, and each answers with one pass of the trunk.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from gripforce.data.cache import build_cache, target_rule
from gripforce.data.store import Dataset
from gripforce.labels import LabelParams
from gripforce.runs import CVSummary, Run, RunRecord
from gripforce.runs.checkpoint import atomic_torch_save, checkpoint_info
from gripforce.training.config import TrainConfig

if TYPE_CHECKING:
    from gripforce.training.run import RunPlan

__all__ = ["LABEL_UNITS", "head_config", "write_heads"]

LABEL_UNITS = LabelParams(epsilon_n=1.0, f_min_n=0.0, f_max_norm_n=1.0)
"""The scale a run of several pulls reports its shared epochs in: each label's own pull's label
unit (its fraction of that pull's F_max_norm - F_min), not newtons."""


def head_config(cfg: TrainConfig, k: int) -> TrainConfig:
    """The config of output ``k`` of ``cfg``'s model served alone: its pull, and the model
    arguments that build the whole model answering that output
    (:class:`~gripforce.models.layers.Interpreter`)."""
    return TrainConfig.model_validate(
        {
            **cfg.model_dump(mode="json"),
            "pull": cfg.pulls[k],
            "model_args": {**cfg.model_args, "outputs": len(cfg.pulls), "output": k},
        }
    )


def write_heads(run: Run, record: RunRecord, plan: RunPlan, cfg: TrainConfig) -> dict[str, CVSummary]:
    """Write a run per output of ``run``'s trained folds (its record, its fold models, its
    cross-validated error on the trials of its own pull) and return each one's error by pull.

    ``plan`` is the shared run's (its cache of every pull's rows,
    :func:`~gripforce.data.cache.build_heads_cache`). Written again, identically, on a resumed run."""
    from gripforce.training.run import RunPlan, cross_validation

    cache, rows, folds = plan.cache, plan.rows, plan.folds
    assert cache.heads is not None
    out: dict[str, CVSummary] = {}
    shared = {  # each fold's model, read once for every head
        j: torch.load(run.fold(j).checkpoint, map_location="cpu", weights_only=True)
        for j in run.trained_folds()
    }
    with Dataset.open(record.dataset) as ds:
        for k, pull in enumerate(cfg.pulls):
            hcfg = head_config(cfg, k)
            view = run.head(pull)
            own = build_cache(ds, cache.size, pull=pull, check_labels=False)  # built and checked by the run
            where = {int(i): n for n, i in enumerate(own.ids)}
            fold_ids = [cache.ids[rows[f]][cache.heads[rows[f]] == k] for f in folds]
            view_rows = np.sort(np.asarray([where[int(i)] for f in fold_ids for i in f], dtype=np.int64))
            at = {int(r): n for n, r in enumerate(view_rows)}
            view_folds = [
                np.sort(np.asarray([at[where[int(i)]] for i in f], dtype=np.int64)) for f in fold_ids
            ]
            rule = target_rule(ds, pull)
            view.write_record(
                record.model_copy(
                    update={
                        "config": hcfg.model_dump(mode="json"),
                        "labels": rule.model_dump(mode="json"),
                        "fold_trials": [f.tolist() for f in fold_ids],
                    }
                )
            )
            for j, blob in shared.items():
                info = dict(blob["info"])
                info.update(
                    checkpoint_info(
                        arch=info["arch"],
                        arch_args=hcfg.arch_args(),
                        preprocess=plan.spec,
                        labels=rule,
                        data_fingerprint=info["data_fingerprint"],
                        train_config=hcfg.model_dump(mode="json"),
                        fold=j,
                        metrics=info["metrics"],
                        **hcfg.inputs,
                    )
                )
                view.fold(j).folder.mkdir(parents=True, exist_ok=True)
                atomic_torch_save({"info": info, "state_dict": blob["state_dict"]}, view.fold(j).checkpoint)
            out[pull] = cross_validation(view, RunPlan(own, view_rows, view_folds, plan.spec), hcfg)
    return out
