"""The one home of every migration of old names (as timm keeps ``register_model_deprecations``):
what runs and checkpoints recorded by earlier releases call by another name.

- ``fg_prior`` (a bool: correct the F_G line, or not) became ``prior`` (``none``, ``fg_line``,
  ``configuration``) in a model's arguments and a training config.
- A campaign's fingerprint (what a dataset resumes on) still hashes the fields that earlier
  campaigns had: ``grip.width_mm`` (always 30 mm; it decided nothing, and went when the
  simulated gripper came to close on the geometry), and no ``rig.part_files`` on a real rig
  that names none (the field came later), so that datasets recorded before still resume.
- ``report.json`` keyed its splits by their titles: :func:`gripforce.runs.results.read_report`
  reads those (it knows the titles).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["migrate_prior", "campaign_as_hashed"]


def migrate_prior(args: Mapping[str, Any]) -> dict[str, Any]:
    """``args`` (a model's arguments or a training config) with ``fg_prior`` read as ``prior``."""
    out = dict(args)
    if "fg_prior" in out:
        legacy = out.pop("fg_prior")
        out.setdefault("prior", "fg_line" if legacy else "none")
    return out


def campaign_as_hashed(data: dict[str, Any]) -> dict[str, Any]:
    """A campaign's JSON (``Campaign.model_dump(mode="json")``) as its fingerprint hashes it."""
    out = {**data, "grip": {**data["grip"], "width_mm": 30.0}, "rig": dict(data["rig"])}
    if out["rig"].get("kind") == "real" and not out["rig"].get("part_files"):
        out["rig"].pop("part_files", None)
    return out
