"""Training runs: the folder layout and its typed records (:class:`Run`), and the
self-describing fold checkpoints (:mod:`gripforce.runs.checkpoint`, imported on use: it needs torch)."""

from gripforce.runs.folder import CVSummary, FoldFiles, PartCalibration, Run, RunRecord

__all__ = ["CVSummary", "FoldFiles", "PartCalibration", "Run", "RunRecord"]
