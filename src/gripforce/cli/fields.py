"""Command-line options declared once, by the config models' fields.

``@field_options(TrainConfig)`` gives a command one option per scalar field of the model: its
flag (``--batch-size`` for ``batch_size``), its type, its choices (a ``Literal``), its help (the
field's description) and its default (the field's) all come from the field, so a setting is
declared in one place and the command line, the YAML file and the docs cannot drift apart. The
command receives the flags that were given as ``settings`` (field name -> value) and passes them
to :func:`gripforce.config.load_config` as overrides, so a flag overrides a config file whatever
the file holds, and the model checks every value once, whichever way it came.

Fields that hold a mapping or a list (``model_args``) are set in the config file only; a
command names them in ``file_only`` with the reason, and a test checks that every field is a
flag or named there.
"""

from __future__ import annotations

import enum
import functools
import inspect
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

import typer
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from gripforce.config import parse_wxh
from gripforce.errors import ConfigError

__all__ = ["field_options", "flag_of", "option_fields"]

F = TypeVar("F", bound=Callable[..., Any])


def flag_of(name: str) -> str:
    """The flag of a field: ``batch_size`` -> ``--batch-size``."""
    return "--" + name.replace("_", "-")


def _strip(annotation: Any) -> tuple[Any, bool]:
    """The annotation without ``Annotated`` metadata and without ``| None``; whether None was allowed."""
    optional = False
    while True:
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(annotation) if a is not type(None)]
            optional = optional or len(args) < len(typing.get_args(annotation))
            if len(args) != 1:
                return annotation, optional
            annotation = args[0]
        else:
            return annotation, optional


def _is_size(annotation: Any) -> bool:
    """A (width, height) pair of integers, written WxH on the command line."""
    if typing.get_origin(annotation) is not tuple:
        return False
    args = typing.get_args(annotation)
    return len(args) == 2 and all(_strip(a)[0] is int for a in args)


def _cli_type(field: FieldInfo) -> tuple[Any, dict[str, Any]] | None:
    """(the option's Python type, extra typer.Option arguments), or None: not a flag."""
    base, _ = _strip(field.annotation)
    if typing.get_origin(base) is Literal:
        choices = [str(v) for v in typing.get_args(base)]  # Typer shows and checks an Enum's values
        return enum.Enum(f"{field.title or 'Choice'}", {c: c for c in choices}, type=str), {}
    if _is_size(base):
        return str, {"metavar": "WxH"}
    if base in (bool, int, float, str, Path):
        return base, {}
    return None


def option_fields(model: type[BaseModel], exclude: tuple[str, ...] = ()) -> list[str]:
    """The fields of ``model`` that become flags (scalars, sizes and choices), in declaration order."""
    return [
        n
        for n, f in model.model_fields.items()
        if n not in exclude and not f.exclude and _cli_type(f) is not None
    ]


def _help(field: FieldInfo, name: str) -> str:
    text = (field.description or name.replace("_", " ")).rstrip()
    if field.is_required() or "(default" in text:  # a description that says its default says it best
        return text
    default = field.get_default(call_default_factory=True)
    if _is_size(_strip(field.annotation)[0]) and isinstance(default, tuple):
        shown = f"{default[0]}x{default[1]}"
    elif isinstance(default, bool):
        shown = "on" if default else "off"
    else:
        shown = "none" if default is None else str(default)
    return f"{text} (default {shown})"


def _convert(field: FieldInfo, name: str, value: Any) -> Any:
    """A flag's value as the field takes it (WxH -> (w, h), a choice -> its string); the field
    checks its bounds."""
    if isinstance(value, enum.Enum):
        return value.value
    if _is_size(_strip(field.annotation)[0]):
        size = parse_wxh(str(value))
        if size is None:
            raise ConfigError(f"{flag_of(name)} {value!r}: must be WIDTHxHEIGHT, for example 64x48")
        return size
    return value


def field_options(
    model: type[BaseModel],
    *,
    into: str = "settings",
    exclude: tuple[str, ...] = (),
    panel: str | None = None,
    aliases: Mapping[str, tuple[str, ...]] | None = None,
    convert: Mapping[str, Callable[[Any], Any]] | None = None,
) -> Callable[[F], F]:
    """Add an option per field of ``model`` (but ``exclude``) to a Typer command.

    The command declares a parameter named ``into`` (``settings: dict[str, Any]``); it receives
    the fields whose flags were given, converted (``convert`` maps a field to a function of its
    value, for example a path made absolute). A field without a default is a required option.
    ``aliases`` gives a field further flag names (old ones kept working). Stacked decorators give
    a command the fields of several models, each into its own parameter.
    """
    names = option_fields(model, exclude)
    aliases, convert = dict(aliases or {}), dict(convert or {})

    def decorate(command: F) -> F:
        sig = inspect.signature(command, eval_str=True)
        if into not in sig.parameters:
            raise TypeError(f"{command.__name__}: a command with field options takes a {into!r} parameter")
        clash = (set(sig.parameters) - {into}) & set(names)
        if clash:
            raise TypeError(
                f"{command.__name__}: parameters {sorted(clash)} are also fields of {model.__name__}"
            )
        params = [p for p in sig.parameters.values() if p.name != into]
        for name in names:
            field = model.model_fields[name]
            kind, extra = _cli_type(field)  # type: ignore[misc]
            flags = (f"{flag_of(name)}/--no-{name.replace('_', '-')}",) if kind is bool else (flag_of(name),)
            option = typer.Option(
                *flags,
                *aliases.get(name, ()),
                help=_help(field, name),
                show_default=False,
                rich_help_panel=panel,
                **extra,
            )
            required = field.is_required()
            params.append(
                inspect.Parameter(
                    name,
                    inspect.Parameter.KEYWORD_ONLY,
                    default=... if required else None,
                    annotation=Annotated[kind if required else kind | None, option],
                )
            )

        @functools.wraps(command)
        def run(**kwargs: Any) -> Any:
            settings = {}
            for name in names:
                value = kwargs.pop(name, None)
                if value is None:
                    continue
                value = _convert(model.model_fields[name], name, value)
                settings[name] = convert[name](value) if name in convert else value
            return command(**kwargs, **{into: settings})

        run.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
        run.__annotations__ = {p.name: p.annotation for p in params}
        run.__field_options__ = {**getattr(command, "__field_options__", {}), into: (model, tuple(names))}  # type: ignore[attr-defined]
        return run  # type: ignore[return-value]

    return decorate
