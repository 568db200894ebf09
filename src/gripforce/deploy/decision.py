"""The decision rule: proceed with the next process step in this grip, or regrip."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

from pydantic import Field

from gripforce.config import ConfigModel, within
from gripforce.deploy.predictor import InputError, Prediction
from gripforce.errors import GripforceError
from gripforce.metrics import SAFETY_MARGIN_N, safety_margin
from gripforce.wrench import PullDirection, unit_digits

__all__ = ["check_capacity", "DecisionRule", "Decision", "decide", "safe_force", "answer"]


class DecisionRule(ConfigModel):
    """PROCEED only when the *lower* end of the prediction's interval, less a safety margin,
    still covers the force the next step needs. In the run's unit: N, or N m for a twist run
    (:meth:`for_unit`)."""

    margin_n: within(0, 100) = Field(
        SAFETY_MARGIN_N, description="Safety margin kept below the interval's lower end, N (N m for a twist)."
    )
    max_spread_n: within(0, 100) = Field(
        5.0, description="Regrip whenever the fold models disagree by more (std), N (N m for a twist)."
    )

    @classmethod
    def for_unit(cls, unit: str, margin: float | None = None) -> DecisionRule:
        """The rule's defaults in ``unit``: for a twist (N m) the margin :data:`SAFETY_MARGIN_NM`
        and a spread of 0.03 N m, each to the twist's 0.2 N m label unit what 2 N and 5 N are to
        the pull's 35 N. ``margin`` (in that unit) replaces the default margin."""
        twist = unit == "N m"
        return cls(
            margin_n=safety_margin(unit) if margin is None else margin, max_spread_n=0.03 if twist else 5.0
        )


@dataclass(frozen=True)
class Decision:
    action: Literal["PROCEED", "REGRIP"]
    required_force_n: float
    predicted_force_n: float
    interval_n: tuple[float, float]
    margin_n: float
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def check_capacity(pred: Prediction) -> None:
    """A decision on a required force needs a capacity.

    Raises:
        GripforceError: ``pred`` is a lever run's (``TrainConfig.target: lever``).
    """
    if pred.target == "lever":
        raise GripforceError(
            f"a lever run predicts where the {pred.pull} pull's resistance acts ({pred.force_n:+.2f} mm), "
            "not a capacity: alone it decides nothing; give it to the wrench decision (predict --wrench with "
            "--run-lever-z and --run-lever-y)"
        )


def decide(pred: Prediction, required_force_n: float, rule: DecisionRule | None = None) -> Decision:
    """PROCEED if ``lower - margin >= required`` and the members agree; REGRIP otherwise.

    Raises:
        InputError: ``required_force_n`` is not a finite number >= 0.
        GripforceError: ``pred`` is a lever's (:func:`check_capacity`).
    """
    check_capacity(pred)
    u = PullDirection.parse(pred.pull).unit
    rule = rule or DecisionRule.for_unit(u)
    if not (
        isinstance(required_force_n, (int, float))
        and math.isfinite(required_force_n)
        and required_force_n >= 0
    ):
        what = "torque >= 0 N m" if u == "N m" else "force >= 0 N"
        raise InputError(f"required_force_n = {required_force_n}: must be a finite {what}")
    d = unit_digits(u) - 1  # a tenth of a newton, a thousandth of a N m
    interval = (pred.lower_n, pred.upper_n)
    if pred.spread_n > rule.max_spread_n:
        return Decision(
            "REGRIP",
            required_force_n,
            pred.force_n,
            interval,
            rule.margin_n,
            f"the fold models disagree: spread {pred.spread_n:.{d}f} {u} > {rule.max_spread_n:g} {u}",
        )
    usable = pred.lower_n - rule.margin_n
    sign = ">=" if usable >= required_force_n else "<"
    return Decision(
        "PROCEED" if usable >= required_force_n else "REGRIP",
        required_force_n,
        pred.force_n,
        interval,
        rule.margin_n,
        f"lower bound {pred.lower_n:.{d}f} {u} - margin {rule.margin_n:g} {u} = {usable:.{d}f} {u} {sign} "
        f"{required_force_n:g} {u}",
    )


def safe_force(pred: Prediction, rule: DecisionRule | None = None) -> float:
    """The force this grip may be asked to take, N: the interval's lower end less the margin,
    never below zero. What PROCEED compares the required force with."""
    rule = rule or DecisionRule.for_unit(PullDirection.parse(pred.pull).unit)
    return max(0.0, pred.lower_n - rule.margin_n)


def answer(pred: Prediction, rule: DecisionRule, required_force_n: float | None = None) -> dict[str, Any]:
    """What ``gripforce predict --json`` and the service return, the safe force first: a
    robot that reads one number should read that one, not the point estimate (a lever run's
    prediction is refused, :func:`check_capacity`)."""
    check_capacity(pred)
    out: dict[str, Any] = {
        "safe_force_n": safe_force(pred, rule),
        "unit": PullDirection.parse(pred.pull).unit,
        "margin_n": rule.margin_n,
        "prediction": pred.to_dict(),
    }
    if required_force_n is not None:
        out["decision"] = decide(pred, required_force_n, rule).to_dict()
    return out
