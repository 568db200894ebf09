"""Training runs: the folder layout and its typed records (:class:`Run`), and the
self-describing fold checkpoints (:mod:`gripforce.runs.checkpoint`, imported on use: it needs torch)."""

from gripforce.runs.folder import CVSummary, FoldFiles, PartCalibration, Run, RunRecord
from gripforce.runs.results import EvaluationReport, SplitKind, SplitResult

__all__ = [
    "CVSummary",
    "EvaluationReport",
    "FoldFiles",
    "PartCalibration",
    "Run",
    "RunRecord",
    "SplitKind",
    "SplitResult",
]
