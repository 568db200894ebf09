"""The decision rule: proceed with the next process step in this grip, or regrip."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

from pydantic import Field

from gripforce.config import ConfigModel, within
from gripforce.deploy.predictor import InputError, Prediction
from gripforce.metrics import SAFETY_MARGIN_N

__all__ = ["DecisionRule", "Decision", "decide", "safe_force", "answer"]


class DecisionRule(ConfigModel):
    """PROCEED only when the *lower* end of the prediction's interval, less a safety margin,
    still covers the force the next step needs."""

    margin_n: within(0, 100) = Field(
        SAFETY_MARGIN_N, description="Safety margin kept below the interval's lower end, N."
    )
    max_spread_n: within(0, 100) = Field(
        5.0, description="Regrip whenever the fold models disagree by more (std), N."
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


def decide(pred: Prediction, required_force_n: float, rule: DecisionRule | None = None) -> Decision:
    """PROCEED if ``lower - margin >= required`` and the members agree; REGRIP otherwise.

    Raises:
        InputError: ``required_force_n`` is not a finite number >= 0.
    """
    rule = rule or DecisionRule()
    if not (
        isinstance(required_force_n, (int, float))
        and math.isfinite(required_force_n)
        and required_force_n >= 0
    ):
        raise InputError(f"required_force_n = {required_force_n}: must be a finite force >= 0 N")
    interval = (pred.lower_n, pred.upper_n)
    if pred.spread_n > rule.max_spread_n:
        return Decision(
            "REGRIP",
            required_force_n,
            pred.force_n,
            interval,
            rule.margin_n,
            f"the fold models disagree: spread {pred.spread_n:.1f} N > {rule.max_spread_n:g} N",
        )
    usable = pred.lower_n - rule.margin_n
    if usable >= required_force_n:
        return Decision(
            "PROCEED",
            required_force_n,
            pred.force_n,
            interval,
            rule.margin_n,
            f"lower bound {pred.lower_n:.1f} N - margin {rule.margin_n:g} N = {usable:.1f} N >= "
            f"{required_force_n:g} N",
        )
    return Decision(
        "REGRIP",
        required_force_n,
        pred.force_n,
        interval,
        rule.margin_n,
        f"lower bound {pred.lower_n:.1f} N - margin {rule.margin_n:g} N = {usable:.1f} N < "
        f"{required_force_n:g} N",
    )


def safe_force(pred: Prediction, rule: DecisionRule | None = None) -> float:
    """The force this grip may be asked to take, N: the interval's lower end less the margin,
    never below zero. What PROCEED compares the required force with."""
    rule = rule or DecisionRule()
    return max(0.0, pred.lower_n - rule.margin_n)


def answer(pred: Prediction, rule: DecisionRule, required_force_n: float | None = None) -> dict[str, Any]:
    """What ``gripforce predict --json`` and the service return, the safe force first: a
    robot that reads one number should read that one, not the point estimate."""
    out: dict[str, Any] = {
        "safe_force_n": safe_force(pred, rule),
        "margin_n": rule.margin_n,
        "prediction": pred.to_dict(),
    }
    if required_force_n is not None:
        out["decision"] = decide(pred, required_force_n, rule).to_dict()
    return out
