"""Which trials of a campaign's plan one ``acquire`` runs (light: the CLI declares its flags
from it without loading the campaign machinery)."""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

from pydantic import Field, field_validator, model_validator

from gripforce.config import ConfigModel, FieldError, positive

if TYPE_CHECKING:
    from gripforce.experiment.campaign import PlannedTrial

__all__ = ["PlanSlice"]


class PlanSlice(ConfigModel):
    """Which trials of a campaign's plan one ``acquire`` runs: a shard, cut to its first N."""

    shard: str = Field("0/1", description="Run shard i of n (i/n): every n-th trial of the plan.")
    limit: positive(int) | None = Field(
        None,
        description="Run only the first N trials of the plan (of this shard); rerunning the same command "
        "completes exactly those.",
    )

    @field_validator("shard")
    @classmethod
    def _shard_form(cls, value: str) -> str:
        if not re.fullmatch(r"\d+/\d+", value.strip()):
            raise ValueError("must be i/n, for example 0/4")
        return value.strip()

    @model_validator(mode="after")
    def _shard_in_range(self) -> PlanSlice:
        i, n = self.shard_of
        if not (n >= 1 and 0 <= i < n):
            raise FieldError(("shard",), "needs 0 <= i < n")
        return self

    @property
    def shard_of(self) -> tuple[int, int]:
        """(i, n): this is shard i of n."""
        i, n = self.shard.split("/")
        return int(i), int(n)

    def select(self, plan: list[PlannedTrial]) -> tuple[list[PlannedTrial], int]:
        """The trials this slice runs, and how many the whole shard holds."""
        i, n = self.shard_of
        shard = [t for k, t in enumerate(plan) if k % n == i]
        # the first N of the plan, so that reruns after any kill end with exactly N
        return (shard if self.limit is None else shard[: self.limit]), len(shard)
