"""The ``int8`` variant: the ensemble's ONNX graph quantised by ONNX Runtime's static
quantisation, calibrated on the run's own training frames.

Only the convolutions are quantised (QDQ, per-channel weights, unsigned activations). The
SNN's batch norms follow a ReLU, so they do not fold into a convolution, and quantising them
and the dense head cost the demo's SNN 5 N of RMSE against its float graph in a first try
(docs/service.md); the convolutions alone are where the time goes.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from gripforce.deploy.export import export_onnx
from gripforce.errors import GripforceError
from gripforce.runs import Run

__all__ = ["export_int8", "quantize_graph", "CALIBRATION_TRIALS"]

CALIBRATION_TRIALS = 256
"""Training trials the activations' ranges are calibrated on (evenly spaced over them)."""


def quantize_graph(fp32: Path, out: Path, batches: Iterable[dict[str, np.ndarray]]) -> Path:
    """Quantise the float graph ``fp32`` into ``out`` (its metadata kept, and marked), the
    activations' ranges calibrated on ``batches`` (feeds of the graph's inputs)."""
    import onnx
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    feeds = iter(batches)

    class Frames(CalibrationDataReader):
        def get_next(self) -> dict[str, np.ndarray] | None:
            return next(feeds, None)

    with tempfile.TemporaryDirectory() as tmp:
        pre = Path(tmp) / "pre.onnx"
        quant_pre_process(str(fp32), str(pre))
        quantize_static(
            str(pre),
            str(out),
            Frames(),
            quant_format=QuantFormat.QDQ,
            op_types_to_quantize=["Conv"],
            per_channel=True,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
        )
    model = onnx.load(str(out))
    del model.metadata_props[:]
    for p in onnx.load(str(fp32)).metadata_props:
        model.metadata_props.add().CopyFrom(p)
    entry = model.metadata_props.add()
    entry.key, entry.value = "quantised", "int8 static, QDQ, per-channel convolutions"
    onnx.save(model, str(out))
    return out


def export_int8(run: Path, progress: Callable[[str], None] | None = None) -> tuple[Path, float]:
    """Write ``RUN/model-int8.onnx`` from the run's ensemble; returns it and its largest
    difference to the float graph on the calibration frames (normalised label units)."""
    import onnx
    import onnxruntime as ort

    from gripforce.data.cache import build_cache
    from gripforce.data.store import Dataset
    from gripforce.deploy.predictor import onnx_feeder

    folder = Run.open(run)
    say = progress or (lambda what: None)
    record = folder.record
    if not record.dataset or not Path(record.dataset).is_dir():
        raise GripforceError(
            f"{folder.root}: its training dataset {record.dataset or '(none recorded)'} is not here: the "
            "int8 variant is calibrated on the run's own training frames"
        )
    with tempfile.TemporaryDirectory() as tmp:
        say("the float graph")
        fp32, _ = export_onnx(folder.root, out=Path(tmp) / "fp32.onnx")
        info = json.loads({p.key: p.value for p in onnx.load(str(fp32)).metadata_props}["gripforce_info"])
        size = tuple(info["preprocess"]["input_size"])
        say("the calibration frames")
        with Dataset.open(Path(record.dataset)) as ds:
            cache = build_cache(ds, size, pull=record.pull, target=record.target)  # type: ignore[arg-type]
        if cache.fingerprint != record.data_fingerprint:
            raise GripforceError(
                f"{record.dataset}: changed since {folder.root} was trained on it (its fingerprint differs); "
                "the int8 variant is calibrated on the frames the run was trained on"
            )
        train = np.concatenate([np.asarray(t, np.int64) for t in record.fold_trials])
        row_of = {int(t): r for r, t in enumerate(cache.ids)}
        rows = np.array(sorted(row_of[int(t)] for t in train if int(t) in row_of), np.int64)
        rows = rows[np.linspace(0, rows.size - 1, min(CALIBRATION_TRIALS, rows.size)).astype(int)]
        session = ort.InferenceSession(str(fp32), providers=["CPUExecutionProvider"])
        feed = onnx_feeder(session)

        def batch(r: np.ndarray) -> dict[str, np.ndarray]:
            return feed(
                np.ascontiguousarray(cache.pairs[r]),
                cache.theta[r].astype(np.float32),
                cache.grip_force_n[r].astype(np.float32),
                cache.lateral[r].astype(np.float32),
            )

        say(f"quantising, calibrated on {rows.size} training trials")
        out = folder.int8_path
        part = out.with_name(f".{out.name}.part")
        quantize_graph(fp32, part, (batch(r) for r in np.array_split(rows, max(1, rows.size // 16))))
        q = ort.InferenceSession(str(part), providers=["CPUExecutionProvider"])
        worst = 0.0
        for r in np.array_split(rows, max(1, rows.size // 64)):
            worst = max(worst, float(np.abs(q.run(None, batch(r))[0] - session.run(None, batch(r))[0]).max()))
        part.replace(out)
    return out, worst
