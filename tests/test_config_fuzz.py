"""Random mutations of the shipped YAML files: every loader answers with a config or a
GripforceError naming the problem, never a traceback."""

import copy
import math
import random
import re
import zlib
from importlib import resources
from pathlib import Path

import pytest
import yaml

from gripforce.errors import GripforceError

ROOT = Path(__file__).resolve().parents[1]
VALUES = [
    -4,
    0,
    1,
    0.001,
    1e9,
    -1e9,
    True,
    False,
    "64by48",
    "",
    None,
    [],
    {},
    [1, 2, 3],
    {"x": 1},
    math.nan,
    math.inf,
    "lateral",
    "gear",
    [0.0, 0.0],
    [5, -5],
    2.5,
    "x" * 300,
]


def _value(rng: random.Random):
    return copy.deepcopy(rng.choice(VALUES))  # a fresh object: later mutations must not reach VALUES


def _shipped(package: str) -> list[Path]:
    return sorted(Path(str(p)) for p in resources.files(package).iterdir() if p.name.endswith(".yaml"))


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _mutate(doc, rng: random.Random):
    doc = copy.deepcopy(doc)
    for _ in range(rng.choice([1, 1, 2, 3])):
        paths = [p for p in _paths(doc) if p]
        if not paths:
            return _value(rng)
        path = rng.choice(paths)
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        op = rng.random()
        if op < 0.6:
            parent[path[-1]] = _value(rng)
        elif op < 0.75 and isinstance(parent, dict):
            del parent[path[-1]]
        elif op < 0.9 and isinstance(parent, dict):
            parent[rng.choice(["unknown_field", "kind", "y_step_mm", "materials", "stem"])] = _value(rng)
        elif isinstance(parent, list):
            parent.append(copy.deepcopy(rng.choice(parent)) if parent else _value(rng))
    return doc


def _load_campaign(path: Path) -> None:
    from gripforce.experiment.campaign import Campaign

    Campaign.load(path).plan()


def _load_train(path: Path) -> None:
    from gripforce.config import load_config
    from gripforce.training.config import TrainConfig

    load_config(TrainConfig, path).check_model(path.name)


def _load_part(path: Path) -> None:
    from gripforce.sim.shapes import load_part

    load_part(path)


def _load_space(path: Path) -> None:
    from gripforce.config import load_config
    from gripforce.training.space import SearchSpace

    load_config(SearchSpace, path)


def _space_file(tmp: Path) -> Path:
    from gripforce.training.space import default_space

    path = tmp / "space.yaml"
    path.write_text(yaml.safe_dump(default_space("snn").model_dump(mode="json", exclude_defaults=False)))
    return path


CASES = [(p, _load_campaign) for p in _shipped("gripforce.campaigns")] + [
    (ROOT / "docs/examples/real-rig.yaml", _load_campaign),
    (ROOT / "docs/examples/real-rig-robotiq.yaml", _load_campaign),
]
CASES += [(p, _load_train) for p in _shipped("gripforce.configs")]
CASES += [(p, _load_part) for p in sorted((ROOT / "src/gripforce/parts/builtin").glob("*.yaml"))]


def _unsigned_exponents(text: str) -> str:
    """Every plain number with a fraction written as ``<digits>e<n>`` (``2.5`` -> ``25e-1``): the
    YAML 1.2 form PyYAML alone would read as a string."""

    def rewrite(m: re.Match) -> str:
        whole, frac = m.group(1), m.group(2)
        return f"{int(whole + frac)}e-{len(frac)}"

    return re.sub(r"(?<![\w.'\"-])(\d+)\.(\d+)(?![\w.'\"])", rewrite, text)


def _fuzz(
    source: Path, load, tmp_path: Path, n: int, seed: int, counts: dict[str, int] | None = None
) -> list[str]:
    """``n`` mutations of ``source`` through ``load``; returns the tracebacks (there must be
    none), counting in ``counts`` how many were refused with a GripforceError and how many loaded."""
    rng = random.Random(seed)
    doc = yaml.safe_load(source.read_text())
    tracebacks = []
    counts = counts if counts is not None else {}
    for i in range(n):
        target = tmp_path / f"m{i}-{source.name}"
        if rng.random() < 0.15:  # text-level: a key twice, a truncated file, an empty one, exponents unsigned
            lines = source.read_text().splitlines(keepends=True)
            k = rng.randrange(len(lines))
            text = rng.choice(
                [
                    "".join(lines[: k + 1] + lines[k:]),
                    "".join(lines)[: rng.randrange(1, 200)],
                    rng.choice(["", "# only a comment\n", "\n\n"]),
                    _unsigned_exponents(yaml.safe_dump(_mutate(doc, rng), sort_keys=False)),
                ]
            )
        else:
            text = yaml.safe_dump(_mutate(doc, rng), sort_keys=False)
        target.write_text(text)
        try:
            load(target)
            counts["loaded"] = counts.get("loaded", 0) + 1
        except GripforceError:
            counts["refused"] = counts.get("refused", 0) + 1
        except Exception as exc:
            tracebacks.append(f"{source.name} #{i}: {type(exc).__name__}: {str(exc)[:200]}\n{text[:400]}")
    return tracebacks


@pytest.mark.parametrize("source, load", CASES, ids=[f"{c[1].__name__[6:]}-{c[0].name}" for c in CASES])
def test_mutated_shipped_configs_never_give_a_traceback(tmp_path, source, load):
    assert _fuzz(source, load, tmp_path, n=60, seed=zlib.crc32(source.name.encode())) == []


def test_mutated_search_spaces_never_give_a_traceback(tmp_path):
    assert _fuzz(_space_file(tmp_path), _load_space, tmp_path, n=60, seed=7) == []


@pytest.mark.parametrize("source, load", CASES, ids=[f"{c[1].__name__[6:]}-{c[0].name}" for c in CASES])
def test_numbers_written_with_unsigned_exponents_load_as_the_same_config(tmp_path, source, load):
    """1.0e300 is a number, as YAML 1.2 has it, not a string (issue 33): every shipped config
    with its fractions written as exponents loads as it does written plainly."""
    from gripforce.config import load_config

    text = yaml.safe_dump(yaml.safe_load(source.read_text()), sort_keys=False)
    rewritten = _unsigned_exponents(text)
    plain, exp = tmp_path / f"plain-{source.name}", tmp_path / f"exp-{source.name}"
    plain.write_text(text)
    exp.write_text(rewritten)
    model = _MODEL[load.__name__]()
    if "e-" in rewritten:
        assert load_config(model, exp) == load_config(model, plain)
    else:
        pytest.skip(f"{source.name} has no fractions")


def test_empty_and_comment_only_files_are_refused_by_every_loader(tmp_path):
    for load in {c[1] for c in CASES} | {_load_space}:
        for text in ("", "# comment\n", "\n"):
            path = tmp_path / "empty.yaml"
            path.write_text(text)
            with pytest.raises(GripforceError, match="empty.yaml: the file is empty"):
                load(path)


def _campaign_model():
    from gripforce.experiment.campaign import Campaign

    return Campaign


def _train_model():
    from gripforce.training.config import TrainConfig

    return TrainConfig


def _part_model():
    from gripforce.parts.catalog import Part

    return Part


_MODEL = {"_load_campaign": _campaign_model, "_load_train": _train_model, "_load_part": _part_model}
