"""The training config: every value of the paper's "Training Parameters" is a field."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, model_validator

from gripforce.config import ConfigModel, Seed, StrictBool, positive, within
from gripforce.data.preprocess import FRAME_NORM_HELP, FrameNorm
from gripforce.errors import ConfigError
from gripforce.wrench import PullDirection, PullNames, Target, pull_heads, quantity_unit

__all__ = ["ModelName", "TrainConfig"]


def _registered(name: str) -> str:
    from gripforce.models import registered_name  # imports torch: only when a config is checked

    return registered_name(name)


ModelName = Annotated[str, AfterValidator(_registered)]
"""A model name, checked against the registry (the one list of them)."""


class TrainConfig(ConfigModel):
    """How to train one model with K-fold cross-validation (defaults: the paper's)."""

    model: ModelName = Field("snn", description="A registered model's name (gripforce.models.list_models()).")
    model_args: dict[str, Any] = Field(
        default_factory=dict, description="Extra constructor arguments (widths, dropout, ...)."
    )
    theta: StrictBool = Field(
        False, description="Also give the model the grip rotation theta (the paper's 'also using theta')."
    )
    grip_force: StrictBool = Field(
        False, description="Also give the model the commanded grip force F_G as an input."
    )
    prior: Literal["none", "fg_line", "configuration"] = Field(
        "none",
        description="Predict a correction over a baseline fitted on the fold's training trials, so the model "
        "starts as "
        "that baseline: 'fg_line', a line in F_G (needs F_G at prediction time); 'configuration', F_G, the "
        "surface and theta (needs all three); 'none', the paper's plain output.",
    )
    input_size: tuple[within(32, 640, int), within(24, 480, int)] = Field(
        (160, 120), description="Model input (w, h), px."
    )
    folds: within(2, 50, int) = Field(
        10, description="K of K-fold cross-validation over the training parts (paper: 1:10)."
    )
    fold_by: Literal["trial", "part"] = Field(
        "trial",
        description="Folds of random trials (the paper's), or of whole parts, so that each fold's held-out "
        "error, and "
        "the interval sized on it, is an error on parts its model never saw (needs at least `folds` training "
        "parts).",
    )
    epochs: within(1, 1000, int) = Field(30, description="Epochs per fold.")
    batch_size: within(1, 4096, int) = Field(16, description="Batch size (paper: 16).")
    optimizer: Literal["sgd", "adamw"] = Field(
        "sgd", description="SGD with momentum (paper) or AdamW, inside SAM when sam is on."
    )
    lr: within(1e-6, 10) = Field(
        0.1, description="Learning rate eta (paper, SGD: 0.1; AdamW wants about 1e-3)."
    )
    momentum: within(0, 0.999) = Field(0.9, description="SGD momentum (paper: 0.9).")
    weight_decay: within(0, 0.1) = Field(0.0, description="SGD weight decay.")
    lr_schedule: Literal["constant", "cosine"] = Field(
        "constant", description="Learning-rate schedule over the epochs (paper: not stated, so constant)."
    )
    warmup_epochs: within(0, 100) = Field(
        0.0,
        description="Linear learning-rate warm-up from lr/100 over this many epochs (stepped every batch), "
        "then the schedule.",
    )
    grad_clip_norm: within(1e-6, 1e6) | None = Field(
        None, description="Clip each step's gradient to this global L2 norm (None: no clipping)."
    )
    ema_decay: within(0.5, 0.99999) | None = Field(
        None,
        description="Keep an exponential moving average of the weights (and batch-norm statistics) with this "
        "decay per step; it is what is scored, kept and exported (None: the weights as trained).",
    )
    sam: StrictBool = Field(True, description="Sharpness-aware minimisation around SGD (paper: yes).")
    rho: within(0, 1) = Field(0.05, description="SAM's neighbourhood size (paper: 0.05).")
    bf16: StrictBool = Field(False, description="bfloat16 autocast for the forward passes.")
    device: Literal["auto", "cpu", "cuda"] = Field("auto", description="Where to train.")
    workers: within(0, 64, int) = Field(
        0, description="DataLoader worker processes (0: in the main process)."
    )
    seed: Seed = Field(0, description="Seed of fold assignment, initialisation and shuffling.")
    train_split: str = Field("train", description="The dataset split holding the training parts.")
    pull: PullNames = Field(
        "z",
        description="The pull direction whose capacity the run learns, from the dataset's trials along it: z "
        "(the paper's pull), y, twist, or an angle in degrees from +y towards +z (docs/campaign.md). Several "
        "(z,y,twist): one model learns each one's capacity, an output each, from the dataset's trials along "
        "all of them; each output is served as a run of its own, OUT/heads/<pull> (docs/training.md).",
    )
    target: Target = Field(
        "capacity",
        description="What the run learns of those trials: 'capacity', the load at slip (N; N m for the "
        "twist), or 'lever', where that load's resultant acts across the pull (mm, from each log's wrist "
        "torque; a translation only): the friction centre the wrench decision needs (docs/training.md).",
    )
    frame_norm: FrameNorm = Field("dataset", description=FRAME_NORM_HELP)
    max_trials: positive(int) | None = Field(
        None, description="Use at most this many training trials (seeded sample)."
    )
    selection: Literal["inner", "last"] = Field(
        "inner",
        description="How a fold's kept epoch is chosen: 'inner', the lowest error on an inner validation "
        "split carved "
        "from the fold's training trials; 'last', the last epoch (a fixed schedule). Never on the held-out "
        "fold.",
    )
    select_share: within(0.05, 0.5) = Field(
        0.15, description="Share of each fold's training trials held back for 'inner' selection."
    )
    init_run: str | None = Field(
        None,
        description="Start each fold from this trained run's fold model (fold k from its fold k, modulo its "
        "folds): "
        "fine-tuning. Same model, model arguments, inputs and input size, checked; the baseline a prior "
        "corrects is refitted on the new training trials. Recorded in the new run.",
    )
    freeze_encoder: StrictBool = Field(
        False,
        description="With init_run: train only the dense head (the interpreter); the image encoder's weights "
        "stay as the init run left them (its batch-norm statistics still follow the new images).",
    )

    @model_validator(mode="after")
    def _lever_of_a_translation(self) -> TrainConfig:
        if len(self.pulls) > 1:
            if self.target != "capacity":
                raise ValueError(
                    f"target {self.target}: a run of several pulls ({self.pull}) learns capacities"
                )
            if {"outputs", "output"} & set(self.model_args):
                raise ValueError(
                    f"model_args outputs/output: set by pull {self.pull} (an output each), not by hand"
                )
        elif "outputs" in self.model_args and "output" not in self.model_args:
            raise ValueError(
                f"model_args outputs {self.model_args['outputs']}: a run of one pull ({self.pull}) serves "
                "one output; name it (output), or name several pulls"
            )
        elif self.target == "lever" and PullDirection.parse(self.pull).twist:
            raise ValueError(
                "target lever: a twist has no lever (its load is the torque itself); pull z or y"
            )
        return self

    @property
    def pulls(self) -> tuple[str, ...]:
        """The directions whose capacities the run learns: one, or one per output."""
        return pull_heads(self.pull)

    @property
    def unit(self) -> str:
        """The unit of what the run learns (:func:`gripforce.wrench.quantity_unit`); a run of
        several pulls' is ``label units``, each pull's own (its heads' are theirs)."""
        return "label units" if len(self.pulls) > 1 else quantity_unit(self.pull, self.target)

    def arch_args(self) -> dict[str, Any]:
        """The registered model's constructor arguments."""
        return {
            "input_size": list(self.input_size),
            "theta": self.theta,
            "grip_force": self.grip_force,
            "prior": self.prior,
            **({"outputs": len(self.pulls)} if len(self.pulls) > 1 else {}),
            **self.model_args,
        }

    @property
    def inputs(self) -> dict[str, bool]:
        """Which of the robot's grip parameters the model needs at prediction time (recorded in
        each checkpoint, asked for by the predictor and the service)."""
        return {
            "theta": self.theta or self.prior == "configuration",
            "grip_force": self.grip_force or self.prior != "none",
            "surface": self.prior == "configuration",
        }

    def check_model(self, source: str = "training config") -> None:
        """Build the model on PyTorch's meta device (no memory, no compute), so that bad
        ``model_args`` fail now, as a ConfigError naming ``source``, not after the cache is built."""
        import warnings

        import torch

        from gripforce.models import create_model

        with torch.device("meta"), warnings.catch_warnings():
            warnings.simplefilter(
                "ignore", UserWarning
            )  # "zero-element tensors": the error that follows says more
            try:
                create_model(self.model, **self.arch_args())
            except ConfigError as exc:
                raise ConfigError(f"{source}: {exc}") from None
