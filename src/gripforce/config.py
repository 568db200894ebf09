"""Configuration: pydantic models loaded from YAML, with errors a person can act on.

Every config in gripforce is a :class:`ConfigModel`. :func:`load_config` reads a YAML file into
one and turns every validation problem into a single :class:`~gripforce.errors.ConfigError`
whose lines read like::

    campaign.yaml: grip.forces_n[3] = 75: must be within 20..60 (line 12)

naming the file, the field, the value and the rule broken.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Annotated, Any, TypeVar

import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, ValidationError

from gripforce.errors import ConfigError

__all__ = ["ConfigModel", "within", "positive", "load_config", "parse_config", "dump_config"]

M = TypeVar("M", bound="ConfigModel")


class ConfigModel(BaseModel):
    """Base of every config: unknown fields are refused, values are checked on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)


def _check_within(lo: float, hi: float):
    def check(value: float) -> float:
        if not lo <= value <= hi:
            raise ValueError(f"must be within {lo:g}..{hi:g}")
        return value

    return check


def within(lo: float, hi: float, kind: type = float) -> Any:
    """An annotated number type that must lie in the closed range ``lo..hi``."""
    return Annotated[kind, AfterValidator(_check_within(lo, hi))]


def _check_positive(value: float) -> float:
    if not value > 0:
        raise ValueError("must be > 0")
    return value


def positive(kind: type = float) -> Any:
    """An annotated number type that must be strictly positive."""
    return Annotated[kind, AfterValidator(_check_positive)]


def _format_loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _rule(err: dict[str, Any], model: type[BaseModel], loc: tuple[Any, ...]) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        allowed = _allowed_fields(model, loc[:-1])
        hint = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
        return "unknown field" + (f" (did you mean '{hint[0]}'?)" if hint else "")
    if kind == "value_error":
        return str(ctx.get("error", err["msg"]))
    if kind == "greater_than_equal":
        return f"must be >= {ctx['ge']}"
    if kind == "greater_than":
        return f"must be > {ctx['gt']}"
    if kind == "less_than_equal":
        return f"must be <= {ctx['le']}"
    if kind == "less_than":
        return f"must be < {ctx['lt']}"
    msg: str = err["msg"]
    return msg[:1].lower() + msg[1:]


def _allowed_fields(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """Field names of the (nested) model at ``loc``, for 'did you mean' hints."""
    current: Any = model
    for part in loc:
        if isinstance(current, type) and issubclass(current, BaseModel) and part in current.model_fields:
            current = current.model_fields[str(part)].annotation
        else:
            return []
    if isinstance(current, type) and issubclass(current, BaseModel):
        return list(current.model_fields)
    return []


def _line_of(root: yaml.Node | None, loc: tuple[Any, ...]) -> int | None:
    """1-based line of the YAML node at ``loc``, or of its nearest existing parent."""
    node = root
    line = node.start_mark.line + 1 if node is not None else None
    for part in loc:
        nxt = None
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                if key.value == str(part):
                    nxt = value
                    break
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and part < len(node.value):
            nxt = node.value[part]
        if nxt is None:
            break
        node = nxt
        line = node.start_mark.line + 1
    return line


def _short(value: Any) -> str:
    text = repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _error_lines(exc: ValidationError, model: type[BaseModel], source: str, root: yaml.Node | None) -> list[str]:
    lines = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        where = _format_loc(loc)
        value = err.get("input")
        shown = "" if err["type"] == "missing" or isinstance(value, (dict, list)) else f" = {_short(value)}"
        line = _line_of(root, loc) if root is not None else None
        at = f" (line {line})" if line is not None else ""
        lines.append(f"{source}: {where}{shown}: {_rule(err, model, loc)}{at}")
    return lines


def parse_config(model: type[M], data: Any, source: str = "<config>") -> M:
    """Validate already-loaded data (a dict) as ``model``; errors name ``source``."""
    try:
        return model.model_validate(data if data is not None else {})
    except ValidationError as exc:
        raise ConfigError("\n".join(_error_lines(exc, model, source, None))) from None


def load_config(model: type[M], path: str | Path) -> M:
    """Read the YAML file at ``path`` as a ``model``.

    Raises:
        ConfigError: the file is missing or unreadable, is not valid YAML, is not a mapping,
            or breaks a rule of the model; the message names the file, the field and the rule.
    """
    path = Path(path)
    name = path.name
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read config file: {exc}") from None
    try:
        root = yaml.compose(text)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"{name}: not valid YAML: {problem}{at}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{name}: the top level must be a mapping of field: value, not {type(data).__name__}")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError("\n".join(_error_lines(exc, model, name, root))) from None


def dump_config(config: ConfigModel, path: str | Path) -> Path:
    """Write ``config`` as YAML that :func:`load_config` reads back to an equal model."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False), encoding="utf-8")
    return path
