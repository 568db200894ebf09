"""A training run's folder: the one place that knows its layout and its records.

    RUN/run.json            :class:`RunRecord`: config, dataset and fingerprint, fold membership,
                            preprocessing, label normalisation, image size
    RUN/fold-<k>/model.pt   the fold's kept epoch (a self-describing checkpoint)
    RUN/fold-<k>/last.pt    the latest epoch with optimiser and schedule, for resume
    RUN/fold-<k>/history.json, .csv        per-epoch scores (loss, held-out and inner RMSE, lr)
    RUN/fold-<k>/fold.json                 the finished fold's summary
    RUN/cv.json             :class:`CVSummary`: the cross-validated error and the baselines
    RUN/report/             what ``gripforce evaluate`` writes (report.json, .md, .html, figures)
    RUN/model.onnx          the exported ensemble (``gripforce export``)
    RUN/calibrations.json   :class:`PartCalibration` per part (``gripforce calibrate``)
    RUN/model-int8.onnx     the ensemble quantised to INT8 (``gripforce export --variant int8``)
    RUN/distilled/          a student distilled from the ensemble (``gripforce distill``)
    RUN/variants.json       each fast variant's check against the ensemble (``deploy.variants``)
    RUN/heads/<pull>/       for a run of several pulls, each output served as a run of its own
                            (``training.heads``)

Training writes a run through :class:`Run`; evaluation, the predictor, export, the benchmarks,
the demo and the CLI read it through it. Nothing here imports torch until fold models are
loaded, so the ONNX Runtime predictor of a rig PC stays free of it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from gripforce.errors import GripforceError
from gripforce.legacy import RUN_CONFIG_ADDED
from gripforce.runs.results import EvaluationReport, read_report
from gripforce.wrench import quantity_unit

__all__ = ["CVSummary", "FoldFiles", "PartCalibration", "Run", "RunRecord"]


class RunRecord(BaseModel):
    """``run.json``: what a run was trained on and how; written once, checked on resume."""

    model_config = ConfigDict(extra="ignore")

    gripforce: str = Field("", description="Package version that trained the run.")
    dataset: str = Field("", description="The dataset folder, resolved.")
    data_fingerprint: str = Field("", description="The training cache's fingerprint (images, labels, rows).")
    config: dict[str, Any] = Field(description="The TrainConfig, as JSON.")
    preprocess: dict[str, Any] = Field(
        default_factory=dict, description="The PreprocessSpec (input size, normalisation)."
    )
    labels: dict[str, Any] = Field(default_factory=dict, description="The label normalisation (LabelParams).")
    image_size: tuple[int, int] | None = Field(None, description="The raw frames' (width, height), px.")
    sensors: dict[str, str] | None = Field(
        None,
        description="Each jaw's sensor model the dataset was recorded with (None: a run from before the "
        "choice, the R1.5).",
    )
    grip_force_map: dict[str, Any] | None = Field(
        None,
        description="How the dataset's grip forces F_G became the gripper's force setting, where it is "
        "not in newtons (a Robotiq's register table, calibrated or not); None: the gripper takes N.",
    )
    fold_trials: list[list[int]] = Field(
        default_factory=list, description="Trial ids of each fold's held-out part."
    )

    @property
    def frame_size(self) -> tuple[int, int]:
        """The raw frames a predictor of this run takes: the dataset's, else the model input's."""
        return tuple(self.image_size or self.config["input_size"])  # type: ignore[return-value]

    @property
    def jaw_sensors(self) -> dict[str, str]:
        """Each jaw's sensor model (the R1.5 for runs recorded before the choice)."""
        return dict(self.sensors or {"left": "gelsight_r15", "right": "gelsight_r15"})

    @property
    def fold_by(self) -> str:
        return str(self.config.get("fold_by", "trial"))

    @property
    def pull(self) -> str:
        """The pull direction whose capacity the run learned (z for runs from before the choice).

        Raises:
            GripforceError: the run learned several pulls' capacities with one model, whose
                outputs are served as runs of their own (``RUN/heads/<pull>``).
        """
        pull = str(self.config.get("pull", RUN_CONFIG_ADDED["pull"]))
        if "," in pull:
            heads = ", ".join(f"RUN/heads/{p}" for p in pull.split(","))
            raise GripforceError(
                f"a run of several pulls: it learned the capacities along {pull} with one model, an "
                f"output each; evaluate, predict, export and the decision take one output, a run of its "
                f"own ({heads})"
            )
        return pull

    @property
    def pulls(self) -> tuple[str, ...]:
        """Every pull direction whose capacity the run learned: one, or one per output."""
        return tuple(str(self.config.get("pull", RUN_CONFIG_ADDED["pull"])).split(","))

    @property
    def target(self) -> str:
        """What the run learned of its pull's trials: ``capacity`` (runs from before the choice)
        or ``lever`` (``TrainConfig.target``)."""
        return str(self.config.get("target", RUN_CONFIG_ADDED["target"]))

    @property
    def unit(self) -> str:
        """The unit of what it predicts: N, N m for the twist, mm for a lever."""
        return quantity_unit(self.pull, self.target)


class CVSummary(BaseModel):
    """``cv.json``: every training trial predicted by the fold model that did not train on it."""

    model_config = ConfigDict(extra="ignore")

    folds: int = Field(description="K of the run.")
    folds_done: list[int] = Field(default_factory=list, description="The folds that had a kept model.")
    baseline_coefficients: dict[str, list[float]] = Field(
        default_factory=dict,
        description="Each baseline fitted on all the run's training trials (what evaluate scores "
        "another dataset with).",
    )
    trials: int | None = Field(None, description="Trials predicted; None before any fold finished.")
    accuracy_n: float | None = None
    precision_n: float | None = Field(
        None, description="The CV precision, N: what the predictor sizes its interval with."
    )
    rmse_n: float | None = None
    baselines: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="Each baseline's A, P and RMSE on the same trials."
    )
    residual_sd: tuple[float, float] | None = Field(
        None,
        description="(a, b) of sd = a + b F, N: a held-out pull's noise about its part's own scale "
        "(gripforce.scale_fit.residual_sd_line); what a part's calibration weighs its pulls by.",
    )


class PartCalibration(BaseModel):
    """One part's calibration (``gripforce calibrate``): a scale on the run's predicted force."""

    model_config = ConfigDict(extra="ignore")

    part: str = Field(description="The part's name, as the dataset and `predict --part` spell it.")
    scale: float = Field(
        description="Posterior mean of the scale on the predicted force (gripforce.scale_fit)."
    )
    scale_sd: float = Field(
        description="Its posterior standard deviation: it widens the calibrated interval."
    )
    pulls: int = Field(description="Labelled pulls it was fitted on.")
    trial_ids: list[int] = Field(default_factory=list, description="Those pulls' trial ids in `dataset`.")
    dataset: str = Field("", description="The dataset the pulls came from.")
    data_fingerprint: str = Field(
        "", description="That dataset's fingerprint when the calibration was fitted."
    )
    created: str = Field("", description="When it was fitted (UTC, ISO 8601).")


@dataclass(frozen=True)
class FoldFiles:
    """The files of one fold, as the trainer writes them."""

    folder: Path

    @property
    def checkpoint(self) -> Path:
        return self.folder / "model.pt"

    @property
    def last(self) -> Path:
        return self.folder / "last.pt"

    @property
    def history(self) -> Path:
        return self.folder / "history.json"

    @property
    def summary(self) -> Path:
        return self.folder / "fold.json"

    @property
    def history_csv(self) -> Path:
        return self.folder / "history.csv"

    def read_history(self) -> list[dict[str, Any]]:
        """The per-epoch records ([] before the first epoch)."""
        return json.loads(self.history.read_text()) if self.history.is_file() else []

    def write_history(self, rows: list[dict[str, Any]]) -> None:
        """The per-epoch records as ``history.json`` and, for spreadsheets and pandas, ``history.csv``
        (one row an epoch; the columns are the records' keys, in the first record's order)."""
        import csv

        self.history.write_text(json.dumps(rows, indent=1))
        columns = list(dict.fromkeys(k for r in rows for k in r))
        with self.history_csv.open("w", newline="", encoding="utf-8") as f:
            out = csv.DictWriter(f, columns, restval="")
            out.writeheader()
            out.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)


class Run:
    """A run folder. :meth:`open` one that exists; construct one to train into."""

    RECORD, CV, ONNX, REPORT, REPORT_JSON = "run.json", "cv.json", "model.onnx", "report", "report.json"
    CALIBRATIONS = "calibrations.json"
    INT8_ONNX, DISTILLED, VARIANTS = "model-int8.onnx", "distilled", "variants.json"
    HEADS = "heads"

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @classmethod
    def open(cls, root: str | Path) -> Run:
        """An existing run; a clear error when ``root`` is not one."""
        run = cls(root)
        if not (run.root / cls.RECORD).is_file():
            raise GripforceError(f"{run.root}: not a training run (no {cls.RECORD})")
        return run

    def __repr__(self) -> str:
        return f"Run({str(self.root)!r})"

    # records
    @property
    def record(self) -> RunRecord:
        path = self.root / self.RECORD
        try:
            return RunRecord.model_validate_json(path.read_bytes())
        except FileNotFoundError:
            raise GripforceError(f"{self.root}: not a training run (no {self.RECORD})") from None
        except ValueError as exc:
            raise GripforceError(f"{path}: not a readable run record: {str(exc)[:300]}") from None

    def write_record(self, record: RunRecord) -> None:
        """Write ``run.json``, refusing to replace one of another config, dataset or folds. A run
        recorded before a config field existed resumes where its config differs only by fields
        it lacks that are now None (``init_run``, say) or the value they had then
        (``gripforce.legacy.RUN_CONFIG_ADDED``); its record is left as it was written."""
        self.root.mkdir(parents=True, exist_ok=True)
        path = self.root / self.RECORD
        if path.is_file():
            old = self.record
            # fields a record lacks had these values (or None)
            was, now = ({**RUN_CONFIG_ADDED, **r.config} for r in (old, record))
            fields = sorted(k for k in was.keys() | now.keys() if was.get(k) != now.get(k))
            if fields:
                changed = ", ".join(f"{k} {was.get(k)!r} -> {now.get(k)!r}" for k in fields)
                raise GripforceError(
                    f"{self.root}: holds a run with another config ({changed}); "
                    "use another output folder to start anew, or the config that made it"
                )
            for key in ("data_fingerprint", "fold_trials"):
                if getattr(old, key) != getattr(record, key):
                    raise GripforceError(
                        f"{self.root}: holds a run with another {key.replace('_', ' ')}; "
                        f"use another output folder to start anew"
                    )
            return  # the same run, resumed: what is recorded stands
        _write_json(path, record.model_dump(mode="json"))

    def cv(self) -> CVSummary | None:
        """The cross-validated error, None before cross-validation has run."""
        path = self.root / self.CV
        return CVSummary.model_validate_json(path.read_bytes()) if path.is_file() else None

    def write_cv(self, cv: CVSummary) -> None:
        _write_json(self.root / self.CV, cv.model_dump(mode="json"))

    # per-part calibrations
    def calibrations(self) -> dict[str, PartCalibration]:
        """The run's part calibrations by part name ({} when none)."""
        path = self.root / self.CALIBRATIONS
        if not path.is_file():
            return {}
        try:
            return {
                name: PartCalibration.model_validate(c) for name, c in json.loads(path.read_text()).items()
            }
        except ValueError as exc:
            raise GripforceError(f"{path}: not a readable calibrations file: {str(exc)[:300]}") from None

    def add_calibration(self, calibration: PartCalibration) -> None:
        """Store a part's calibration; one already there is never replaced silently."""
        have = self.calibrations()
        if calibration.part in have:
            raise GripforceError(
                f"{self.root}: part '{calibration.part}' is calibrated already (on "
                f"{have[calibration.part].pulls} pulls); remove that calibration first to fit a new one"
            )
        have[calibration.part] = calibration
        self._write_calibrations(have)

    def remove_calibration(self, part: str) -> PartCalibration:
        """Remove a part's calibration and return it."""
        have = self.calibrations()
        if part not in have:
            raise GripforceError(
                f"{self.root}: part '{part}' has no calibration (calibrated: {', '.join(have) or 'none'})"
            )
        gone = have.pop(part)
        self._write_calibrations(have)
        return gone

    def _write_calibrations(self, have: dict[str, PartCalibration]) -> None:
        _write_json(
            self.root / self.CALIBRATIONS, {k: v.model_dump(mode="json") for k, v in sorted(have.items())}
        )

    # folds
    def head(self, pull: str) -> Run:
        """The run that serves this run's output along ``pull`` (a run of several pulls)."""
        return Run(self.root / self.HEADS / pull)

    def heads(self) -> dict[str, Run]:
        """Each output's run by pull for a run of several pulls ({} for a run of one), every one
        checked to be written.

        Raises:
            GripforceError: an output's run is missing (its training did not finish).
        """
        pulls = self.record.pulls
        if len(pulls) == 1:
            return {}
        heads = {p: self.head(p) for p in pulls}
        missing = [str(h.root) for h in heads.values() if not (h.root / self.RECORD).is_file()]
        if missing:
            raise GripforceError(
                f"{self.root}: a run of several pulls ({', '.join(pulls)}) without its outputs' runs "
                f"({', '.join(missing)}); train it to the end (rerun train)"
            )
        return heads

    def fold(self, k: int) -> FoldFiles:
        return FoldFiles(self.root / f"fold-{k}")

    def trained_folds(self) -> list[int]:
        """The folds with a kept model, in order."""
        found = (p.parent.name.removeprefix("fold-") for p in self.root.glob("fold-*/model.pt"))
        return sorted(int(k) for k in found if k.isdigit())

    def load_models(self, folds: list[int] | None = None) -> tuple[list[Any], list[dict[str, Any]]]:
        """The kept models (eval mode) and their checkpoint infos, in fold order (imports torch)."""
        from gripforce.runs.checkpoint import load_checkpoint

        folds = self.trained_folds() if folds is None else folds
        if not folds:
            raise GripforceError(f"{self.root}: no trained fold models (fold-*/model.pt); train first")
        loaded = [load_checkpoint(self.fold(k).checkpoint) for k in folds]
        return [m for m, _ in loaded], [i for _, i in loaded]

    # what evaluation and export add
    @property
    def onnx_path(self) -> Path:
        return self.root / self.ONNX

    @property
    def int8_path(self) -> Path:
        return self.root / self.INT8_ONNX

    @property
    def distilled_dir(self) -> Path:
        return self.root / self.DISTILLED

    @property
    def variants_path(self) -> Path:
        return self.root / self.VARIANTS

    def read_variants(self) -> dict[str, Any]:
        """``variants.json`` as stored (name -> check record, JSON); {} before any check."""
        path = self.variants_path
        if not path.is_file():
            return {}
        try:
            return dict(json.loads(path.read_text()))
        except (OSError, ValueError) as exc:
            raise GripforceError(
                f"{path}: not a readable variants record ({exc}); check the variants again"
            ) from None

    def write_variant(self, name: str, record: dict[str, Any]) -> None:
        """Adds or replaces one variant's check in ``variants.json``."""
        have = self.read_variants()
        have[name] = record
        _write_json(self.variants_path, dict(sorted(have.items())))

    @property
    def report_dir(self) -> Path:
        return self.root / self.REPORT

    def report(self) -> EvaluationReport:
        """``report/report.json``, as ``gripforce evaluate`` wrote it (typed records)."""
        path = self.report_dir / self.REPORT_JSON
        if not path.is_file():
            raise GripforceError(
                f"{self.root}: no report yet; run 'gripforce evaluate --run {self.root}' first"
            )
        return read_report(path)


def _write_json(path: Path, content: dict[str, Any]) -> None:
    """Write and rename: a crash never leaves half a record."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(content, indent=1))
    tmp.replace(path)
