"""Hyperparameter search with Optuna's hyperband pruner (the paper found the SNN this way).

A trial draws a training config from the declared space, trains ``folds`` cross-validation
models side by side one epoch at a time, and reports their mean held-out RMSE in N after every
epoch: hyperband's budget is epochs, and it stops unpromising trials early. The objective is
the cross-validated RMSE after the last epoch (or the pruned trial's last value). The
validation parts are never read.

Storage is SQLite by default; give several workers on any machines the same ``--storage`` URL
(PostgreSQL for many machines) and ``--study`` name and they share one study.
"""

from __future__ import annotations

import importlib.util
import math
import os
import socket
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gripforce.data.cache import target_rule
from gripforce.data.store import Dataset
from gripforce.errors import ConfigError
from gripforce.training.heads import LABEL_UNITS
from gripforce.training.run import plan_run
from gripforce.training.space import SearchRun, SearchSpace, suggest_config
from gripforce.training.trainer import FoldTrainer, resolve_device

__all__ = ["run_search", "storage_url", "summarize_study"]


def _objective(
    data: Path, space: SearchSpace, device: str, on_epoch: Callable[[int, int, float], None] | None
):
    import optuna

    def objective(trial: Any) -> float:
        cfg = suggest_config(trial, space)
        trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")
        trial.set_user_attr("config", cfg.model_dump(mode="json"))
        with Dataset.open(data) as ds:
            plan = plan_run(ds, cfg)
            labels = LABEL_UNITS if len(cfg.pulls) > 1 else target_rule(ds, cfg.pull, cfg.target)
        dev = resolve_device(device)
        trainers = []
        for k in range(cfg.folds):
            train_rows, held_rows = plan.split(k)
            trainers.append(FoldTrainer(plan.cache, train_rows, held_rows, cfg, plan.spec, labels, k, dev))
        value = math.inf
        for epoch in range(cfg.epochs):
            scores = []
            for t in trainers:
                t.train_epoch(epoch)
                scores.append(t.evaluate()["held_mse"])
            scale = labels.scale_n
            value = float(math.sqrt(np.mean(scores)) * scale)  # cross-validated RMSE, N
            if not math.isfinite(value):
                raise optuna.TrialPruned("diverged")
            trial.report(value, epoch + 1)
            if on_epoch is not None:
                on_epoch(trial.number, epoch + 1, value)
            if trial.should_prune():
                raise optuna.TrialPruned()
        return value

    return objective


def storage_url(url: str) -> str:
    """``url`` with PostgreSQL's driver named: ``postgresql://`` (and ``postgres://``) means
    psycopg 3 (the ``postgres`` extra) whichever SQLAlchemy is installed (2.0 would take
    psycopg2, 2.1 psycopg); a URL that names its driver is kept as given."""
    for scheme in ("postgresql://", "postgres://"):
        if url.startswith(scheme):
            if importlib.util.find_spec("psycopg") is None:
                raise ConfigError(
                    f"storage {scheme}...@{url.split('@')[-1]}: PostgreSQL needs psycopg 3; "
                    "pip install 'gripforce[postgres]'"
                )
            return "postgresql+psycopg://" + url[len(scheme) :]
    return url


def _open_storage(url: str, heartbeat_s: float | None = None, attempts: int = 8) -> Any:
    """The study storage. Workers started together race to create a new database's schema
    (optuna/alembic give the loser an IntegrityError, or PostgreSQL's DuplicateTable); the loser
    waits and opens it again.

    With ``heartbeat_s`` every running trial beats that often; a trial whose worker stopped
    beating for twice as long (killed, its machine gone) is marked failed by the next worker
    that starts a trial, and retried once with the parameters it had drawn."""
    import optuna
    import sqlalchemy.exc

    url = storage_url(url)
    kwargs: dict[str, Any] = (
        {"engine_kwargs": {"connect_args": {"timeout": 60}}} if url.startswith("sqlite") else {}
    )
    with (
        warnings.catch_warnings()
    ):  # heartbeats and retries are stable in use; Optuna still labels them experimental
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if heartbeat_s is not None:
            kwargs.update(
                heartbeat_interval=max(1, round(heartbeat_s)), grace_period=max(2, round(2 * heartbeat_s))
            )
            if hasattr(optuna.storages, "RetryHeartbeatStaleTrialCallback"):  # Optuna >= 4.9 names it so
                kwargs["heartbeat_stale_trial_callback"] = optuna.storages.RetryHeartbeatStaleTrialCallback(
                    max_retry=1
                )
            else:
                kwargs["failed_trial_callback"] = optuna.storages.RetryFailedTrialCallback(max_retry=1)
        for attempt in range(attempts):
            try:
                return optuna.storages.RDBStorage(url, **kwargs)
            # the loser of the race to create the schema: a unique key taken, or on PostgreSQL a
            # table another worker created between optuna's check and its CREATE (DuplicateTable)
            except (
                sqlalchemy.exc.IntegrityError,
                sqlalchemy.exc.OperationalError,
                sqlalchemy.exc.ProgrammingError,
            ):
                if attempt == attempts - 1:
                    raise
                time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def run_search(
    data: Path,
    space: SearchSpace,
    run: SearchRun,
    study_name: str,
    on_epoch: Callable[[int, int, float], None] | None = None,
) -> Any:
    """Run ``run.budget`` trials in this process on the shared study ``study_name`` (created if
    new); a trial of a worker that died is failed and retried once (``run.heartbeat_s``, see
    :func:`_open_storage`)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    store = _open_storage(run.storage, run.heartbeat_s)
    pruner = optuna.pruners.HyperbandPruner(min_resource=space.min_epochs, max_resource=space.max_epochs)
    study = optuna.create_study(
        study_name=study_name,
        storage=store,
        direction="minimize",
        load_if_exists=True,
        pruner=pruner,
        sampler=optuna.samplers.TPESampler(seed=run.seed),
    )
    study.optimize(_objective(data, space, run.device, on_epoch), n_trials=run.budget, catch=(RuntimeError,))
    _wait_for_a_completed_trial(study, run.wait_s)
    return study


def _wait_for_a_completed_trial(study: Any, wait_s: float, poll_s: float = 1.0) -> None:
    """Where this worker's trials were all pruned, the study's best may yet come from another
    worker's running trial (hyperband prunes on the others' reports): wait for one to complete,
    or for none to run any more (a dead worker's trial fails by its heartbeat), within ``wait_s``."""
    import optuna

    state = optuna.trial.TrialState
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        trials = study.get_trials(deepcopy=False)
        if any(t.state == state.COMPLETE for t in trials) or not any(
            t.state == state.RUNNING for t in trials
        ):
            return
        with warnings.catch_warnings():  # experimental since Optuna 2.9, and what heartbeats are for
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            optuna.storages.fail_stale_trials(study)
        time.sleep(poll_s)


def summarize_study(study: Any, space: SearchSpace, top: int = 5) -> dict[str, Any]:
    """Best trials, counts per state, the importance of each parameter."""
    import optuna

    states = [t.state for t in study.trials]
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    out: dict[str, Any] = {
        "study": study.study_name,
        "model": space.model,
        "trials": len(states),
        "complete": states.count(optuna.trial.TrialState.COMPLETE),
        "pruned": states.count(optuna.trial.TrialState.PRUNED),
        "failed": states.count(optuna.trial.TrialState.FAIL),
        "workers": sorted({t.user_attrs.get("worker", "?") for t in study.trials}),
        "best": [
            {"number": t.number, "cv_rmse_n": t.value, "params": t.params}
            for t in sorted(done, key=lambda t: t.value)[:top]
        ],
    }
    if len(done) >= 2:
        try:
            out["importance"] = {
                k: float(v) for k, v in optuna.importance.get_param_importances(study).items()
            }
        except (RuntimeError, ValueError) as exc:
            out["importance_error"] = str(exc)
    if not done:
        raise ConfigError(
            f"study '{study.study_name}': no trial completed (all {len(states)} pruned or failed)"
        )
    return out
