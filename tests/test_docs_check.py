"""scripts/docs-check: the figures of the README and docs/ are what their commands print."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _docs_check():
    loader = importlib.machinery.SourceFileLoader("docs_check", str(ROOT / "scripts" / "docs-check"))
    spec = importlib.util.spec_from_loader("docs_check", loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules["docs_check"] = module  # dataclasses look their module up there
    loader.exec_module(module)
    return module


def _doc(tmp_path: Path, marker: str, block: str) -> Path:
    path = tmp_path / "doc.md"
    path.write_text(f"Some prose.\n\n{marker}\n{block}\nMore prose.\n")
    return path


PRINT = (
    f"{sys.executable} -c \"print('rmse 1.31 N against 1.84 N'); print('| 0 | 540 | 11.1-29.3 | 2.47 |')\""
)


@pytest.mark.parametrize(
    "marker, block, reproduced",
    [
        (f"<!-- docs-check: {PRINT} -->", "```\n$ cmd\n...\nrmse 1.31 N against 1.84 N\n```", True),
        (f"<!-- docs-check: {PRINT} -->", "```\nrmse 1.32 N against 1.84 N\n```", False),  # one digit off
        (f"<!-- docs-check within=0.02: {PRINT} -->", "```\nrmse 1.32 N against 1.84 N\n```", True),
        (
            f"<!-- docs-check within=0.02: {PRINT} -->",
            "```\nRMSE 1.32 N against 1.84 N\n```",
            False,
        ),  # words differ
        (
            f"<!-- docs-check numbers: {PRINT} -->",
            "| value | F_max | line |\n|---|---|---|\n| 0 | 11.1-29.3 | 2.47 |",
            True,
        ),
        (f"<!-- docs-check numbers: {PRINT} -->", "| value | line |\n|---|---|\n| 0 | 2.48 |", False),
        # the digits of a name are no figure: `k_mm3` holds none
        (
            f"<!-- docs-check numbers: {PRINT} -->",
            "| name | value | line |\n|---|---|---|\n| `k_mm3` | 0 | 2.47 |",
            True,
        ),
        (
            f'<!-- docs-check ignore="done in": {PRINT} -->',
            "```\nrmse 1.31 N against 1.84 N\ndone in 713 s\n```",
            True,
        ),
        (
            f"<!-- docs-check fails: {PRINT} -->",
            "```\nrmse 1.31 N against 1.84 N\n```",
            False,
        ),  # it did not fail
    ],
)
def test_a_block_is_reproduced_only_when_the_command_prints_it(tmp_path, marker, block, reproduced):
    dc = _docs_check()
    (found,) = dc.blocks([_doc(tmp_path, marker, block)])
    assert (dc.check(found) == []) is reproduced


def test_every_marker_of_the_docs_has_a_block_and_known_options():
    dc = _docs_check()
    found = dc.blocks([ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))])
    assert len(found) >= 5 and all(b.expected for b in found)
    assert any(b.cheap for b in found)


@pytest.mark.slow
def test_the_docs_figures_are_what_the_commands_print_now():
    """Every marked block but the slow ones (the census, the sensitivity runs: minutes)."""
    assert _docs_check().main([]) == 0
