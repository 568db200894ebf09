"""Self-describing checkpoints: one file rebuilds the model with no other input.

Stored: architecture name and arguments, the preprocessing (input size, normalisation),
whether theta is an input, the label normalisation, the training data's fingerprint, the
training config, the fold and its metrics, and the package version.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch
import torch.nn as nn

from gripforce import __version__
from gripforce.data.preprocess import PreprocessSpec
from gripforce.errors import GripforceError
from gripforce.labels import LabelParams
from gripforce.models import create_model

__all__ = ["CHECKPOINT_FORMAT", "checkpoint_info", "save_checkpoint", "load_checkpoint", "atomic_torch_save"]

CHECKPOINT_FORMAT = 1


def checkpoint_info(
    arch: str,
    arch_args: dict[str, Any],
    preprocess: PreprocessSpec,
    theta: bool,
    labels: LabelParams,
    data_fingerprint: str,
    train_config: dict[str, Any],
    fold: int | None,
    metrics: dict[str, Any],
    grip_force: bool = False,
    surface: bool = False,
) -> dict[str, Any]:
    """The self-description of a checkpoint; ``theta``, ``grip_force`` and ``surface`` say
    which inputs beside the image pair the model takes."""
    return {
        "format": CHECKPOINT_FORMAT,
        "gripforce": __version__,
        "arch": arch,
        "arch_args": arch_args,
        "preprocess": preprocess.model_dump(mode="json"),
        "theta": theta,
        "grip_force": grip_force,
        "surface": surface,
        "labels": labels.model_dump(mode="json"),
        "data_fingerprint": data_fingerprint,
        "train_config": train_config,
        "fold": fold,
        "metrics": metrics,
    }


def atomic_torch_save(obj: Any, path: Path) -> None:
    """Write to a temporary file and rename: a crash never leaves half a checkpoint."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def save_checkpoint(path: Path, model: nn.Module, info: dict[str, Any]) -> None:
    atomic_torch_save({"info": info, "state_dict": model.state_dict()}, path)


def load_checkpoint(path: str | Path, map_location: str = "cpu") -> tuple[nn.Module, dict[str, Any]]:
    """Rebuild the model of a checkpoint (in eval mode) and return it with its info."""
    path = Path(path)
    if not path.is_file():
        raise GripforceError(f"{path}: checkpoint not found")
    try:
        blob = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:
        raise GripforceError(f"{path}: not a readable checkpoint: {exc}") from None
    info = blob.get("info") if isinstance(blob, dict) else None
    if not info or info.get("format") != CHECKPOINT_FORMAT:
        raise GripforceError(f"{path}: not a gripforce checkpoint of format {CHECKPOINT_FORMAT}")
    args = dict(info["arch_args"])
    try:
        model = create_model(info["arch"], **args)
        model.load_state_dict(blob["state_dict"])
    except (TypeError, ValueError, RuntimeError, KeyError) as exc:
        # RuntimeError: a state dict whose tensors are not this release's model of that name
        # (another layer layout, another width); TypeError: arguments it no longer takes
        said = " ".join(str(exc).split())
        first = said if len(said) <= 240 else said[:240] + "..."
        raise GripforceError(
            f"{path}: its weights do not fit this release's {info['arch']!r} model with the arguments it "
            f"records ({type(exc).__name__}: {first}): it was saved by a gripforce whose model differs "
            f"(it says {info.get('gripforce', 'no version')}; this is {__version__}): train the run again, "
            "or load it with the gripforce that saved it"
        ) from None
    model.eval()
    return model, info
