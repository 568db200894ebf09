"""The one home of every migration of old names (as timm keeps ``register_model_deprecations``):
what runs and checkpoints recorded by earlier releases call by another name.

- ``fg_prior`` (a bool: correct the F_G line, or not) became ``prior`` (``none``, ``fg_line``,
  ``configuration``) in a model's arguments and a training config.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["migrate_prior"]


def migrate_prior(args: Mapping[str, Any]) -> dict[str, Any]:
    """``args`` (a model's arguments or a training config) with ``fg_prior`` read as ``prior``."""
    out = dict(args)
    if "fg_prior" in out:
        legacy = out.pop("fg_prior")
        out.setdefault("prior", "fg_line" if legacy else "none")
    return out
