"""The dependency graph flows one way (docs/architecture.md): no module imports a layer above its own."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "gripforce"

LAYERS = {  # bottom to top; modules of one layer may import each other, except as FORBIDDEN says
    "errors": 0,
    "config": 0,
    "legacy": 0,
    "__init__": 0,
    "labels": 1,
    "sensors": 1,
    "metrics": 1,
    "baselines": 1,
    "scale_fit": 1,
    "wrench": 1,
    "limit_surface": 1,
    "contact_map": 1,
    "photometric": 1,
    "models": 1,
    "data": 2,
    "runs": 2,
    "parts": 2,
    "monitor": 2,
    "rig": 3,
    "sim": 3,
    "experiment": 4,
    "training": 5,
    "evaluation": 6,
    "deploy": 7,
    "demo": 8,
    "cli": 9,
    "__main__": 9,
}
FORBIDDEN = {("rig", "sim")}  # the real drivers know nothing of the simulator


def _unit(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py")


def _imports(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):  # module level and function level alike: a lazy import is an import
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "gripforce" and len(parts) > 1:
                yield node.lineno, parts[1]


def test_every_unit_has_a_layer():
    units = {_unit(p) for p in PACKAGE.rglob("*.py")} | {
        p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"
    }
    units -= {"campaigns", "configs"}  # data folders (shipped YAML)
    assert units <= set(LAYERS), sorted(units - set(LAYERS))


def test_no_module_imports_a_layer_above_its_own():
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        unit = _unit(path)
        for line, target in _imports(path):
            if target not in LAYERS:
                continue  # a module imported as gripforce.<module>.<name>: its unit is the first part
            if LAYERS[target] > LAYERS[unit] or (unit, target) in FORBIDDEN:
                upward.append(
                    f"{path.relative_to(PACKAGE)}:{line}: {unit} (layer {LAYERS[unit]}) imports {target} "
                    f"(layer {LAYERS[target]})"
                )
    assert upward == []
