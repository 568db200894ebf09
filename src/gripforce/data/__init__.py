"""Datasets: the store on disk (index, trials, splits), its records, image and label checks, the
image cache; the torch Dataset over the cache is the trainer's (:mod:`gripforce.training.trainer`)."""

from gripforce.data.records import GripConfig, PullLog, TrialOutcome, TrialRow
from gripforce.data.schema import SCHEMA_VERSION, DatasetMeta
from gripforce.data.store import Dataset

__all__ = ["SCHEMA_VERSION", "Dataset", "DatasetMeta", "GripConfig", "PullLog", "TrialOutcome", "TrialRow"]
