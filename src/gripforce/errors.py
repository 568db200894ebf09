"""The typed errors of gripforce.

Every error a user can cause (a bad file, a bad value, a device that answers nonsense) is a
:class:`GripforceError`. The CLI prints its message, without a traceback, and exits with
code 1. Messages name the input, the place and the rule broken.
"""

from __future__ import annotations

from pathlib import Path


class GripforceError(Exception):
    """Base class of every error gripforce reports to a user."""


class ConfigError(GripforceError):
    """A configuration file or value is missing, malformed or out of range."""


class DatasetError(GripforceError):
    """A dataset folder is missing, locked, inconsistent or cannot be written."""


class SchemaVersionError(DatasetError):
    """A dataset was written with a schema version this release does not read."""


class TrialDataError(DatasetError):
    """A trial's stored file (image or force log) is missing or corrupt."""


class DuplicateTrialError(DatasetError):
    """A trial with the same grip configuration key is already recorded."""


class LabelError(GripforceError, ValueError):
    """Force logs that the labelling rule cannot be applied to."""


class NotBuiltError(GripforceError):
    """A workflow step that this release does not implement yet."""


class MissingPackageError(GripforceError):
    """An optional package that the chosen path needs is not installed; the message says
    which and how to install it."""


def not_a_file(path: Path) -> str:
    """Why ``path`` cannot be read as a file, in words: a folder, or missing."""
    return "is a folder, not a file" if path.is_dir() else "no such file"
