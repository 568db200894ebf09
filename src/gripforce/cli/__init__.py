"""The ``gripforce`` command: one subcommand per workflow step, one module per workflow.

``_app`` holds the Typer apps, the consoles and the helpers the commands share; each module
registers its commands on import. Errors a user can cause are printed as one ``error:``
message (no traceback) with exit code 1; a step this release does not implement says so and
exits with code 3.
"""

from __future__ import annotations

import importlib

from gripforce.cli._app import EXIT_ERROR, EXIT_NOT_BUILT, app, err_console
from gripforce.errors import GripforceError, NotBuiltError

__all__ = ["main", "app", "EXIT_ERROR", "EXIT_NOT_BUILT"]

# Importing a module registers its commands; this order is the order of ``gripforce --help``.
for _module in (
    "acquire",
    "data",
    "learn",
    "calibrate",
    "deploy",
    "fast",
    "monitor",
    "depth",
    "demo",
    "sim",
    "rig",
    "bench",
):
    importlib.import_module(f"gripforce.cli.{_module}")


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit code (2 for usage errors, as click has it)."""
    try:
        app(args=argv, prog_name="gripforce", standalone_mode=True)
    except SystemExit as exc:  # standalone mode ends every run with one, usage errors included
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except NotBuiltError as exc:
        err_console.print(f"not built: {exc}", highlight=False, markup=False, soft_wrap=True)
        return EXIT_NOT_BUILT
    except GripforceError as exc:
        err_console.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        return EXIT_ERROR
    return 0
