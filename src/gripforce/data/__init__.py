"""The dataset store, splits, and (later) the torch Dataset with its cache."""

from gripforce.data.records import GripConfig, PullLog, TrialOutcome, TrialRow
from gripforce.data.schema import SCHEMA_VERSION, DatasetMeta
from gripforce.data.store import Dataset

__all__ = ["SCHEMA_VERSION", "Dataset", "DatasetMeta", "GripConfig", "PullLog", "TrialOutcome", "TrialRow"]
