"""Models built by name (as timm does): ``create_model("snn", theta=True)``.

A name is an architecture or a variant of one (timm's entrypoints: ``snn`` is the paper's
widths, ``snn_narrow`` the demo's). Its arguments are typed: ``create_model`` validates them
against the factory's signature (pydantic), so a config's ``model_args`` fail with the
argument, the value and the rule, before anything is built.
"""

from __future__ import annotations

import inspect
import typing
from collections.abc import Callable
from functools import cache
from typing import Any

import pydantic
import torch.nn as nn

from gripforce.errors import ConfigError
from gripforce.legacy import migrate_prior

__all__ = ["register_model", "create_model", "list_models", "registered_name", "model_arguments"]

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
    args = migrate_prior(args)  # runs recorded before the prior had a choice
    try:
        typed = _arguments(name).model_validate(args)
    except pydantic.ValidationError as exc:
        rules = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
        raise ConfigError(
            f"model '{name}': {rules} (its arguments: {', '.join(_arguments(name).model_fields)})"
        ) from None
    try:
        return _REGISTRY[name](**{k: getattr(typed, k) for k in args})
    except (
        TypeError,
        ValueError,
        RuntimeError,
        OverflowError,
        IndexError,
    ) as exc:  # widths too small for the input
        shown = {k: v for k, v in args.items() if k not in ("input_size", "theta", "grip_force", "prior")}
        raise ConfigError(f"model '{name}': model_args {shown}: {exc}") from None


@cache
def _arguments(name: str) -> type[pydantic.BaseModel]:
    """A pydantic model of the factory's keyword arguments, from its signature and type hints."""
    factory = _REGISTRY[name]
    target = factory.__init__ if isinstance(factory, type) else factory
    hints = typing.get_type_hints(target)
    fields = {
        p.name: (hints.get(p.name, Any), p.default if p.default is not inspect.Parameter.empty else ...)
        for p in inspect.signature(target).parameters.values()
        if p.name != "self"
    }
    return pydantic.create_model(
        f"{name}_arguments", __config__=pydantic.ConfigDict(extra="forbid"), **fields
    )


def model_arguments(name: str) -> dict[str, Any]:
    """The registered model's arguments and their defaults (None: required)."""
    registered_name(name)
    return {k: (None if f.is_required() else f.default) for k, f in _arguments(name).model_fields.items()}


def list_models() -> list[str]:
    """Names of the registered models."""
    return sorted(_REGISTRY)


def registered_name(name: str) -> str:
    """``name`` if a model is registered under it, else a ValueError naming the registered
    ones: the check configs use, so the registry stays the only list of model names."""
    if name not in _REGISTRY:
        raise ValueError(f"not a registered model (have: {', '.join(list_models())})")
    return name
