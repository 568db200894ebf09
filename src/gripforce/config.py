"""Configuration: pydantic models loaded from YAML, with errors a person can act on.

Every config in gripforce is a :class:`ConfigModel`. :func:`load_config` reads a YAML file into
one and turns every validation problem into a single :class:`~gripforce.errors.ConfigError`
whose lines read like::

    campaign.yaml: grip.forces_n[3] = 75: must be within 20..60 (line 12)

naming the file, the field, the value and the rule broken.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar

import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, Strict, ValidationError

from gripforce.errors import ConfigError, not_a_file

__all__ = [
    "ConfigModel",
    "kind_of",
    "FieldError",
    "within",
    "positive",
    "StrictBool",
    "Seed",
    "load_config",
    "parse_config",
    "parse_yaml_value",
    "line_in_file",
    "validate_part",
    "parse_wxh",
    "dump_config",
    "check_ordered",
]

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
    """An annotated number type that must lie in the closed range ``lo..hi``. Strict: a
    boolean or a string is not a number (``repeats: true`` is refused, not read as 1), and
    an integer field takes integers only."""
    return Annotated[kind, Strict(), AfterValidator(_check_within(lo, hi))]


def _check_positive(value: float) -> float:
    if not value > 0:
        raise ValueError("must be > 0")
    return value


def positive(kind: type = float) -> Any:
    """An annotated number type that must be strictly positive (strict, as :func:`within`)."""
    return Annotated[kind, Strict(), AfterValidator(_check_positive)]


StrictBool = Annotated[bool, Strict()]
"""A boolean that must be written true or false (not 1, "yes" or "on")."""

Seed = Annotated[int, Strict(), AfterValidator(_check_within(0, 2**32 - 1))]
"""A random seed: an integer within 0..2^32-1 (what numpy's generators take)."""


class FieldError(ValueError):
    """A rule broken at a field below the model being validated, raised by a model validator
    that checks several fields together: the error names ``loc`` (relative to the model) and its
    line in the file, not the model's top level."""

    def __init__(self, loc: tuple[Any, ...], rule: str) -> None:
        super().__init__(rule)
        self.loc = tuple(loc)
        self.rule = rule


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a mapping that names a key twice (PyYAML keeps the last),
    and reading ``1e300`` and ``1.0e300`` as numbers, as YAML 1.2 does (PyYAML's YAML 1.1
    resolver reads them as strings, wanting a dot and a signed exponent)."""

    yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    None, None, f"a mapping key must be a plain value, not {key!r}", key_node.start_mark
                ) from None
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} appears twice (first on line {seen[key]})", key_node.start_mark
                )
            seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


# After PyYAML's own resolvers (so "12" stays an int): numbers with an exponent, signed or not.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def parse_yaml_value(text: str) -> Any:
    """One value written as YAML (a ``--set key=value`` on the command line), read as a config
    file's value is read."""
    return yaml.load(text, Loader=_UniqueKeyLoader)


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


def _drop_tags(loc: tuple[Any, ...], data: Any) -> tuple[Any, ...]:
    """``loc`` without the tags pydantic inserts for tagged unions (``rig.simulated.seed`` is
    ``rig.seed`` in the file): a step that names no key of the data there, but its ``kind``."""
    out, node = [], data
    for i, part in enumerate(loc):
        if (
            i < len(loc) - 1
            and isinstance(node, dict)
            and isinstance(part, str)
            and part not in node
            and node.get("kind", part) == part
        ):
            continue
        out.append(part)
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            node = None
    return tuple(out)


def _error_lines(
    exc: ValidationError,
    model: type[BaseModel],
    source: str,
    root: yaml.Node | None,
    prefix: tuple[Any, ...] = (),
    data: Any = None,
    overridden: Mapping[str, Any] | None = None,
    overrides_source: str = "",
) -> list[str]:
    """One line per error; ``prefix`` is where ``data`` (and the model) sit inside the file. An
    error at a top-level field in ``overridden`` (set on the command line) names
    ``overrides_source`` instead of the file, and no line of it."""
    lines = []
    for err in exc.errors():
        raised = (err.get("ctx") or {}).get("error")
        if isinstance(raised, FieldError):  # a model validator's error at one of its fields
            loc = _drop_tags(tuple(err["loc"]) + raised.loc, data)
            value, rule = _value_at(data, loc), raised.rule
        else:
            loc = _drop_tags(tuple(err["loc"]), data)
            value, rule = err.get("input"), _rule(err, model, loc)
        where = _format_loc(prefix + loc)
        shown = (
            ""
            if err["type"] == "missing" or isinstance(value, (dict, list, _Absent))
            else f" = {_short(value)}"
        )
        from_flag = bool(overridden) and bool(loc) and loc[0] in overridden
        line = _line_of(root, prefix + loc) if root is not None and not from_flag else None
        at = f" (line {line})" if line is not None else ""
        lines.append(f"{overrides_source if from_flag else source}: {where}{shown}: {rule}{at}")
    return lines


class _Absent:
    """No value at a location (the field is not in the data)."""


def _value_at(data: Any, loc: tuple[Any, ...]) -> Any:
    for part in loc:
        try:
            data = data[part]
        except (KeyError, IndexError, TypeError):
            return _Absent()
    return data


def validate_part(model: type[M], data: Any, source: str | Path | None, loc: tuple[Any, ...]) -> M:
    """Validate ``data``, found at ``loc`` inside the config file ``source``, as ``model``:
    for the parts of a config that are checked after loading (a campaign's pose overrides,
    ``rig.sim``). Errors read like :func:`load_config`'s, with the full field path and line."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        path = Path(source) if source is not None else None
        root = _compose_file(path)
        name = path.name if path is not None else "<config>"
        raise ConfigError("\n".join(_error_lines(exc, model, name, root, prefix=loc, data=data))) from None


def _compose_file(path: Path | None) -> yaml.Node | None:
    """The node tree of a YAML file (for line numbers), or None where it cannot be read."""
    if path is None or not path.is_file():
        return None
    try:
        return yaml.compose(path.read_text(encoding="utf-8"), Loader=_UniqueKeyLoader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None


def line_in_file(source: Path | None, loc: tuple[Any, ...]) -> str:
    """`` (line N)``: where the field at ``loc`` is written in the YAML file ``source``, for an
    error found after loading; empty where the file or the field cannot be read."""
    root = _compose_file(source)
    line = _line_of(root, loc) if root is not None else None
    return f" (line {line})" if line is not None else ""


def parse_config(model: type[M], data: Any, source: str = "<config>") -> M:
    """Validate already-loaded data (a dict) as ``model``; errors name ``source``."""
    try:
        return model.model_validate(data if data is not None else {})
    except ValidationError as exc:
        raise ConfigError("\n".join(_error_lines(exc, model, source, None, data=data))) from None


def load_config(
    model: type[M],
    path: str | Path,
    overrides: Mapping[str, Any] | None = None,
    overrides_source: str = "the command line",
) -> M:
    """Read the YAML file at ``path`` as a ``model``, with ``overrides`` (top-level fields, set
    on the command line) taking the place of the file's values before anything is validated,
    so a flag overrides the file whatever the file holds there.

    Raises:
        ConfigError: the file is missing, a folder, unreadable or empty, is not valid YAML, is
            not a mapping, or breaks a rule of the model; the message names the file (or, for an
            overridden field, ``overrides_source``), the field, its line and the rule.
    """
    path = Path(path)
    data, root = read_yaml(path)
    overrides = dict(overrides or {})
    data.update(overrides)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        lines = _error_lines(
            exc, model, path.name, root, data=data, overridden=overrides, overrides_source=overrides_source
        )
        raise ConfigError("\n".join(lines)) from None


def read_yaml(path: Path) -> tuple[dict[str, Any], yaml.Node]:
    """The mapping a YAML config file holds, and its node tree (for line numbers).

    Raises:
        ConfigError: the file is missing, a folder, unreadable or empty, is not valid YAML or
            is not a mapping.
    """
    name = path.name
    if not path.is_file():
        raise ConfigError(f"{path}: config file: {not_a_file(path)}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read config file: {exc}") from None
    try:
        root = yaml.compose(text, Loader=_UniqueKeyLoader)
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        if isinstance(exc, yaml.constructor.ConstructorError) and "appears twice" in problem:
            problem = f"duplicate key: {problem}"
        raise ConfigError(f"{name}: not valid YAML: {problem}{at}") from None
    if data is None:
        raise ConfigError(f"{name}: the file is empty (no fields set): a config file sets at least one field")
    if not isinstance(data, dict):
        raise ConfigError(
            f"{name}: the top level must be a mapping of field: value, not {type(data).__name__}"
        )
    return data, root


def dump_config(config: ConfigModel, path: str | Path) -> Path:
    """Write ``config`` as YAML that :func:`load_config` reads back to an equal model."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False), encoding="utf-8")
    return path


def check_ordered(model: BaseModel, *names: str) -> None:
    """Raise ValueError (a validation error inside a validator) unless each named (low, high)
    field of ``model`` has low <= high."""
    for name in names:
        lo, hi = getattr(model, name)
        if lo > hi:
            raise ValueError(f"{name}: lower bound {lo:g} above upper bound {hi:g}")


def parse_wxh(text: str) -> tuple[int, int] | None:
    """``"640x480"`` -> (640, 480); None where ``text`` is not two positive integers joined by x.
    The one reader of the WxH form (CLI sizes, a search space's input sizes); bounds are the caller's."""
    parts = text.strip().lower().split("x")
    if len(parts) != 2 or not all(p.isdigit() and int(p) > 0 for p in parts):
        return None
    return int(parts[0]), int(parts[1])


def kind_of(value: Any, default: str | None = None) -> str:
    """A tagged union's tag (pydantic's ``Discriminator``): ``kind`` of a mapping or a model,
    ``default`` where a mapping leaves it out, ``"?"`` where it is not a string."""
    kind = value.get("kind", default) if isinstance(value, dict) else getattr(value, "kind", None)
    return kind if isinstance(kind, str) else "?"
