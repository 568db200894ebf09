"""Training curves for TensorBoard: each fold's epochs as event files under ``RUN/tensorboard``,
so that ``tensorboard --logdir RUN`` shows them as PyTorch users expect. Needs the optional
``tensorboard`` package (``pip install 'gripforce[tensorboard]'``); the same curves are always
in each fold's ``history.csv`` and in the report's figure."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gripforce.errors import MissingPackageError
from gripforce.training.trainer import EpochReport

__all__ = ["TensorBoardLog"]

SCALARS = {
    "train_loss": "loss/train",
    "held_mse": "loss/held_out",
    "select_mse": "loss/inner_validation",
    "rmse_n": "rmse_n/held_out",
    "select_rmse_n": "rmse_n/inner_validation",
    "accuracy_n": "accuracy_n/held_out",
    "precision_n": "precision_n/held_out",
    "lr": "lr",
}
"""History field -> TensorBoard tag."""


class TensorBoardLog:
    """An ``on_epoch`` callback writing every epoch's scalars to ``RUN/tensorboard/fold-<k>``;
    a context manager that closes its writers."""

    def __init__(self, run: Path) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            raise MissingPackageError(
                "TensorBoard logging needs the tensorboard package: pip install 'gripforce[tensorboard]'"
            ) from None
        self._writer_class = SummaryWriter
        self.root = Path(run) / "tensorboard"
        self._writers: dict[int, Any] = {}

    def __call__(self, report: EpochReport) -> None:
        writer = self._writers.get(report.fold)
        if writer is None:
            writer = self._writers[report.fold] = self._writer_class(str(self.root / f"fold-{report.fold}"))
        for key, tag in SCALARS.items():
            value = report.row.get(key)
            if value is not None:
                writer.add_scalar(tag, float(value), report.epoch + 1)
        writer.flush()

    def close(self) -> None:
        for writer in self._writers.values():
            writer.close()
        self._writers.clear()

    def __enter__(self) -> TensorBoardLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
