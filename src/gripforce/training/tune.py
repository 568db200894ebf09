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

import difflib
import importlib.util
import math
import os
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator

from gripforce.config import ConfigModel, FieldError, StrictBool, parse_wxh, within
from gripforce.data.store import Dataset
from gripforce.errors import ConfigError
from gripforce.training.config import ModelName, TrainConfig
from gripforce.training.run import plan_run
from gripforce.training.trainer import FoldTrainer, resolve_device

__all__ = [
    "Param",
    "SearchSpace",
    "default_space",
    "suggest_config",
    "run_search",
    "storage_url",
    "summarize_study",
]


class Param(ConfigModel):
    """One dimension of the space."""

    type: Literal["int", "float", "categorical"]
    low: float | None = None
    high: float | None = None
    log: StrictBool = False
    step: float | None = None
    choices: list[Any] | None = None

    @model_validator(mode="after")
    def _complete(self) -> Param:
        if self.type == "categorical":
            if not self.choices:
                raise FieldError(("choices",), "a categorical parameter needs choices")
            if not all(c is None or isinstance(c, (bool, int, float, str)) for c in self.choices):
                raise FieldError(("choices",), "choices must be plain values (numbers, strings, booleans)")
        elif (
            self.low is None
            or self.high is None
            or not (math.isfinite(self.low) and math.isfinite(self.high))
        ):
            raise FieldError(
                ("low" if self.low is None or not math.isfinite(self.low) else "high",),
                f"an {self.type} parameter needs finite low and high",
            )
        elif self.low > self.high:
            raise FieldError(("low",), f"low ({self.low:g}) must not exceed high ({self.high:g})")
        elif self.log and self.low <= 0:
            raise FieldError(("low",), f"a log range needs low > 0, got {self.low:g}")
        elif self.step is not None and not (math.isfinite(self.step) and self.step > 0):
            raise FieldError(("step",), f"step must be > 0, got {self.step}")
        elif self.log and self.step is not None:
            raise FieldError(("step",), "a log range takes no step (Optuna refuses both)")
        return self


class SearchSpace(ConfigModel):
    """What a study searches. Parameter names are TrainConfig fields, ``model_args.<arg>``,
    or the SNN's shorthands ``width`` (stem filters; the encoder doubles from it),
    ``encoder_blocks`` and ``dense_width`` (first dense layer; the rest halve)."""

    model: ModelName = "snn"
    params: dict[str, Param]
    fixed: dict[str, Any] = Field(default_factory=dict, description="TrainConfig fields every trial shares.")
    max_epochs: within(1, 1000, int) = Field(8, description="Hyperband's largest budget: epochs per trial.")
    min_epochs: within(1, 1000, int) = Field(1, description="Hyperband's smallest budget.")
    folds: within(2, 20, int) = Field(3, description="Cross-validation folds per trial.")

    @model_validator(mode="after")
    def _consistent(self) -> SearchSpace:
        if not self.params:
            raise FieldError(("params",), "name at least one parameter to search")
        if self.min_epochs > self.max_epochs:
            raise FieldError(
                ("min_epochs",),
                f"min_epochs ({self.min_epochs}) must not exceed max_epochs ({self.max_epochs})",
            )
        fields = set(TrainConfig.model_fields) - {"model", "model_args", "epochs", "folds"}
        shorthands = {"width", "encoder_blocks", "dense_width"}
        for name, p in self.params.items():
            if not (
                name in fields or name in shorthands or (name.startswith("model_args.") and len(name) > 11)
            ):
                raise FieldError(
                    ("params", name),
                    f"not a TrainConfig field, model_args.<arg> or one of {sorted(shorthands)}",
                )
            if name == "input_size":
                for i, c in enumerate(p.choices or []):
                    if not (isinstance(c, str) and parse_wxh(c)):
                        raise FieldError(
                            ("params", name, "choices", i),
                            f"choice {c!r} is not WIDTHxHEIGHT (for example 64x48)",
                        )
        for name in sorted(set(self.fixed) - set(TrainConfig.model_fields)):
            hint = difflib.get_close_matches(name, list(TrainConfig.model_fields), n=1)
            raise FieldError(
                ("fixed", name), "not a TrainConfig field" + (f" (did you mean '{hint[0]}'?)" if hint else "")
            )
        taken = {"model": "model", "epochs": "max_epochs", "folds": "folds"}
        for name in sorted(set(self.fixed) & set(taken)):
            raise FieldError(("fixed", name), f"the space's own '{taken[name]}' sets it; set that instead")
        for name, p in self.params.items():  # every end of every range must make a valid training config
            for value in p.choices if p.type == "categorical" else (p.low, p.high):
                value = int(value) if p.type == "int" else value
                try:
                    config_from_params({name: value}, self)
                except ValidationError as exc:
                    err = exc.errors()[0]
                    where = ".".join(str(x) for x in err["loc"])
                    raise FieldError(
                        ("params", name),
                        f"{value!r} (with fixed {self.fixed}) gives a training config that "
                        f"breaks {where}: {err['msg']}",
                    ) from None
                except (TypeError, ValueError, OverflowError) as exc:  # a width of inf, a size of None, ...
                    raise FieldError(("params", name), f"{value!r}: not usable ({exc})") from None
        return self


def default_space(model: str) -> SearchSpace:
    """The default space: the paper's values inside every range (docs/tuning.md says why)."""
    common = {
        "lr": Param(type="float", low=1e-3, high=0.3, log=True),
        "rho": Param(type="float", low=0.01, high=0.2, log=True),
        "batch_size": Param(type="categorical", choices=[8, 16, 32]),
        "input_size": Param(type="categorical", choices=["64x48", "96x72", "128x96"]),
        "model_args.dropout": Param(type="float", low=0.0, high=0.6),
        "dense_width": Param(type="categorical", choices=[128, 256, 512]),
    }
    if model == "snn":
        common.update(
            {
                "width": Param(type="categorical", choices=[8, 16, 32, 64]),
                "encoder_blocks": Param(type="int", low=2, high=3),
            }
        )
    return SearchSpace(model=model, params=common)  # type: ignore[arg-type]


def suggest_config(trial: Any, space: SearchSpace) -> TrainConfig:
    """Draw one training config from the space for an Optuna trial."""
    values: dict[str, Any] = {}
    for name, p in space.params.items():
        if p.type == "categorical":
            values[name] = trial.suggest_categorical(name, p.choices)
        elif p.type == "int":
            values[name] = trial.suggest_int(name, int(p.low), int(p.high), log=p.log, step=int(p.step or 1))
        else:
            values[name] = trial.suggest_float(name, p.low, p.high, log=p.log, step=p.step)
    return config_from_params(values, space)


def config_from_params(values: dict[str, Any], space: SearchSpace) -> TrainConfig:
    """A TrainConfig from a point of the space (also used to write the best one)."""
    cfg: dict[str, Any] = {
        "model": space.model,
        **space.fixed,
        "epochs": space.max_epochs,
        "folds": space.folds,
    }
    args: dict[str, Any] = dict(cfg.pop("model_args", {}))
    width, blocks, dense = values.get("width"), values.get("encoder_blocks"), values.get("dense_width")
    for name, v in values.items():
        if name.startswith("model_args."):
            args[name.split(".", 1)[1]] = v
        elif name == "input_size":
            cfg["input_size"] = parse_wxh(str(v))
        elif name not in ("width", "encoder_blocks", "dense_width"):
            cfg[name] = v
    if space.model == "snn" and width is not None:
        n = int(blocks or 3)
        args["stem"] = int(width)
        args["encoder"] = [int(width) * 2 ** (i + 1) for i in range(n)]
        args["decoder"] = [
            max(8, int(width) * 2 ** (n - 1) // 2**i) for i in range(4)
        ]  # the paper: 64 -> 256, 128, 64, 32
    if dense is not None:
        args["dense"] = [max(8, int(dense) // 2**i) for i in range(4)]
    cfg["model_args"] = args
    return TrainConfig.model_validate(cfg)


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
            labels = ds.meta.labels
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
    (optuna/alembic give the loser an IntegrityError); the loser waits and opens it again.

    With ``heartbeat_s`` every running trial beats that often; a trial whose worker stopped
    beating for twice as long (killed, its machine gone) is marked failed by the next worker
    that starts a trial, and retried once with the parameters it had drawn."""
    import time
    import warnings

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
            except (sqlalchemy.exc.IntegrityError, sqlalchemy.exc.OperationalError):
                if attempt == attempts - 1:
                    raise
                time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")


def run_search(
    data: Path,
    space: SearchSpace,
    trials: int,
    storage: str,
    study_name: str,
    device: str = "auto",
    seed: int | None = None,
    on_epoch: Callable[[int, int, float], None] | None = None,
    heartbeat_s: float | None = 60.0,
) -> Any:
    """Run ``trials`` trials in this process on the shared study (created if new); a trial
    of a worker that died is failed and retried once (``heartbeat_s``, see :func:`_open_storage`)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    store = _open_storage(storage, heartbeat_s)
    pruner = optuna.pruners.HyperbandPruner(min_resource=space.min_epochs, max_resource=space.max_epochs)
    study = optuna.create_study(
        study_name=study_name,
        storage=store,
        direction="minimize",
        load_if_exists=True,
        pruner=pruner,
        sampler=optuna.samplers.TPESampler(seed=seed),
    )
    study.optimize(_objective(data, space, device, on_epoch), n_trials=trials, catch=(RuntimeError,))
    return study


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
