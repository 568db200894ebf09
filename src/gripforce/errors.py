"""The typed errors of gripforce.

Every error a user can cause (a bad file, a bad value, a device that answers nonsense) is a
:class:`GripforceError`. The CLI prints its message, without a traceback, and exits with
code 1. Messages name the input, the place and the rule broken.
"""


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
