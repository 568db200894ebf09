"""What a hyperband study searches (:class:`SearchSpace`) and how one worker runs it
(:class:`SearchRun`): light, so the CLI declares ``gripforce tune``'s flags from their fields
without importing the training machinery.
"""

from __future__ import annotations

import difflib
import math
from typing import Any, Literal

from pydantic import Field, ValidationError, model_validator

from gripforce.config import ConfigModel, FieldError, Seed, StrictBool, parse_wxh, within
from gripforce.training.config import ModelName, TrainConfig

__all__ = ["Param", "SearchSpace", "SearchRun", "default_space", "suggest_config", "config_from_params"]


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

    model: ModelName = Field(
        "snn", description="The registered model searched (snn, snn_narrow or resnet18)."
    )
    params: dict[str, Param] = Field(
        description="The searched dimensions, by parameter name (docs/tuning.md)."
    )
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


class SearchRun(ConfigModel):
    """How one worker of a study runs: its share of trials, the shared storage, the study's name."""

    budget: within(1, 100_000, int) = Field(
        description="Search trials (configurations trained) this worker runs."
    )
    storage: str = Field(
        "sqlite:///gripforce-tune.sqlite",
        description="Optuna storage URL: SQLite (default) or PostgreSQL, shared by every worker.",
    )
    study: str | None = Field(
        None, description="Study name (default: the model and the dataset's fingerprint)."
    )
    seed: Seed | None = Field(None, description="Sampler seed (default: none, each worker draws its own).")
    device: Literal["auto", "cpu", "cuda"] = Field("auto", description="Where to train.")
    heartbeat_s: within(1, 3600) = Field(
        60.0,
        description="Seconds between a running trial's heartbeats; a trial silent for twice as long "
        "(its worker killed) is failed and retried once.",
    )
    wait_s: within(0, 86_400) = Field(
        600.0,
        description="A worker whose trials are done before any trial of the shared study has completed "
        "(its own all pruned) waits up to this long for the other workers' running trials, then reports.",
    )
