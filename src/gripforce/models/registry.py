"""Models built by name (as timm does): ``create_model("snn", theta=True)``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch.nn as nn

from gripforce.errors import ConfigError

__all__ = ["register_model", "create_model", "list_models", "registered_name"]

_REGISTRY: dict[str, Callable[..., nn.Module]] = {}


def register_model(name: str) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    """Class or factory decorator: make a model buildable by ``name``."""

    def wrap(factory: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        if name in _REGISTRY:
            raise ValueError(f"model '{name}' is registered twice")
        _REGISTRY[name] = factory
        return factory

    return wrap


def create_model(name: str, **args: Any) -> nn.Module:
    """Build the registered model ``name`` with its keyword arguments."""
    if name not in _REGISTRY:
        raise ConfigError(f"model '{name}': not a registered model (have: {', '.join(list_models())})")
    if "fg_prior" in args:  # runs recorded before the prior had a choice: a bool for the F_G line
        legacy = args.pop("fg_prior")
        args = {**args, "prior": "fg_line" if legacy else "none"}
    try:
        return _REGISTRY[name](**args)
    except (TypeError, ValueError, RuntimeError, OverflowError, IndexError) as exc:  # unknown names, bad widths
        shown = {k: v for k, v in args.items() if k not in ("input_size", "theta", "grip_force", "prior")}
        raise ConfigError(f"model '{name}': model_args {shown}: {exc}") from None


def list_models() -> list[str]:
    """Names of the registered models."""
    return sorted(_REGISTRY)


def registered_name(name: str) -> str:
    """``name`` if a model is registered under it, else a ValueError naming the registered
    ones: the check configs use, so the registry stays the only list of model names."""
    if name not in _REGISTRY:
        raise ValueError(f"not a registered model (have: {', '.join(list_models())})")
    return name
