"""The predictor: two raw tactile frames in, the permitted force in N with its uncertainty out.

It applies exactly the training preprocessing (``data.preprocess.resize_pair``, then the
normalisation inside the :class:`~gripforce.deploy.ensemble.Ensemble` graph) and runs the
run's fold models as one ensemble, on PyTorch or on ONNX Runtime (``gripforce export``).

Uncertainty: the spread (std) of the members' predictions says how much the fold models
disagree; the run's cross-validated precision says how far a single good prediction still
lies from the label. The interval is mean ± k sqrt(spread² + cv²).
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from gripforce.data.images import check_rgb
from gripforce.data.preprocess import PreprocessSpec, resize_pair
from gripforce.errors import GripforceError
from gripforce.labels import LabelParams
from gripforce.metrics import INTERVAL_K_SIGMA, interval_half_width
from gripforce.parts import SURFACES
from gripforce.runs import Run
from gripforce.scale_fit import calibrated_half_width
from gripforce.sensors import describe_jaws

# PyTorch, the fold checkpoints and the Ensemble are imported only for the torch backend: the
# ONNX Runtime predictor of a rig PC loads neither torch nor any training code.

__all__ = ["InputError", "Prediction", "Predictor", "check_frame", "onnx_feeder", "ONNX_INPUTS"]

ONNX_INPUTS: tuple[str, ...] = ("pairs", "theta_deg", "grip_force_n", "lateral")
"""The exported ensemble's inputs, in the order of :class:`~gripforce.deploy.ensemble.Ensemble`'s forward."""


MAX_GRIP_FORCE_N = 80.0
"""The WSG-50's largest grip force per jaw."""
# The command that makes each ONNX variant's file again.
_REMAKE = {
    "ensemble": "gripforce export",
    "int8": "gripforce export --variant int8",
    "distilled": "gripforce distill",
}


class InputError(GripforceError, ValueError):
    """A frame or parameter a prediction cannot be made from."""


@dataclass(frozen=True)
class Prediction:
    """The permitted force of one grip."""

    force_n: float
    """Ensemble mean, N."""
    spread_n: float
    """Std of the members' predictions, N (0 for one member)."""
    cv_precision_n: float
    """The run's cross-validated precision, N (0 if the run has none)."""
    lower_n: float
    upper_n: float
    k_sigma: float
    members_n: list[float]
    """Each member's force, N (a distilled student: its one mean)."""
    backend: str
    part: str | None = None
    """The part named with the request, if any."""
    calibration: dict[str, Any] | None = None
    """That part's calibration as applied (scale, scale_sd, pulls); None: uncalibrated, the
    members' force as it is (``force_n`` and the interval are then the uncalibrated ones)."""
    pull: str = "z"
    """The pull direction the force is along (the run's ``TrainConfig.pull``; z, the paper's)."""
    target: str = "capacity"
    """What the run predicts (``TrainConfig.target``): the capacity, or for ``lever`` the
    pull's lever, whose ``force_n`` and interval are then in mm."""

    @property
    def calibrated(self) -> bool:
        return self.calibration is not None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def onnx_feeder(session: Any) -> Callable[..., dict[str, np.ndarray]]:
    """The feed for an exported ensemble, called with the :data:`ONNX_INPUTS` in order: ONNX
    drops the grip parameters a model does not take, so only the inputs the graph has are
    passed (names read once)."""
    names = {i.name for i in session.get_inputs()}
    return lambda *arrays: {k: v for k, v in zip(ONNX_INPUTS, arrays, strict=True) if k in names}


def check_frame(image: Any, name: str, size: tuple[int, int] | None) -> np.ndarray:
    """A raw frame must be an H x W x 3 uint8 RGB array of the sensor's size (w, h)."""
    return check_rgb(image, name, size, error=InputError)


class Predictor:
    """Load with :meth:`load`; call :meth:`predict`. Safe to call from several threads."""

    def __init__(
        self,
        run: Path,
        spec: PreprocessSpec,
        frame_size: tuple[int, int],
        theta: bool,
        info: dict[str, Any],
        backend: str,
        runner: Any,
        members: int,
        cv_precision_n: float,
        k_sigma: float,
        output: str = "members",
        variant: str = "ensemble",
    ) -> None:
        self.output, self.variant = output, variant
        """What the graph answers (every member's prediction, or a student's mean and spread),
        and which of the run's variants it is (docs/service.md, "Fast variants")."""
        self.run, self.spec, self.frame_size, self.theta, self.info = run, spec, frame_size, theta, info
        self.grip_force = bool(info.get("grip_force", False))
        """The model takes the commanded grip force F_G as an input."""
        self.surface = bool(info.get("surface", False))
        """The model takes the gripped surface (face or lateral) as an input."""
        self.backend, self._runner, self.members = backend, runner, members
        self.cv_precision_n, self.k_sigma = cv_precision_n, k_sigma
        folder = Run(run)  # load() has checked it is a run
        self.calibrations = folder.calibrations()
        """The run's part calibrations, read once at load."""
        self.sensors = folder.record.jaw_sensors
        """Each jaw's sensor model the run was trained on."""
        self.pull = folder.record.pull
        """The pull direction whose capacity the run predicts (z: the paper's pull)."""
        self.target = folder.record.target
        """What it predicts of that pull: its capacity, or its lever (mm)."""
        self._feed = onnx_feeder(runner) if backend.startswith("onnx") else None
        labels = LabelParams.model_validate(info["labels"])
        self.scale, self.offset = labels.scale_n, labels.f_min_n
        self._lock = threading.Lock()

    @classmethod
    def load(
        cls,
        run: str | Path,
        backend: Literal["torch", "onnx", "auto"] = "auto",
        members: int | None = None,
        k_sigma: float = INTERVAL_K_SIGMA,
        device: str = "cpu",
        variant: str = "auto",
        force: bool = False,
        spin: bool = True,
    ) -> Predictor:
        """The run's fold models (the first ``members`` of them) on ``backend``; ``auto`` takes
        ONNX Runtime when the run has been exported. ``device`` (torch backend only): ``cpu``
        or ``cuda``.

        ``spin`` (ONNX Runtime only): its threads spin while they wait for work, which a session
        alone in its process answers a little sooner for. Where several runs answer in one process
        (the wrench decision's), give False: each session's spinning threads would take the cores
        from the one at work (measured on 2 cores: three ResNet-18 runs' decision 205 ms p50
        spinning, 67 ms not; docs/service.md, "Its cost").

        ``variant`` (docs/service.md, "Fast variants"): ``ensemble`` is the fold ensemble
        itself; ``int8`` or ``distilled`` a fast variant, refused unless its check against the
        ensemble holds (``force`` loads it anyway); ``auto`` (the default, on ONNX Runtime and
        with every member) takes the fastest checked variant that holds and is faster than the
        ensemble, else the ensemble."""
        from gripforce.deploy.variants import VARIANTS, chosen_variant, variant_file

        folder = Run.open(run)
        run = folder.root
        cv = folder.cv()
        cv_precision = float(cv.precision_n) if cv is not None and cv.precision_n is not None else 0.0
        frame_size = folder.record.frame_size
        if variant not in ("auto", *VARIANTS):
            raise GripforceError(f"variant {variant!r}: must be auto or one of {', '.join(VARIANTS)}")
        if variant == "auto":
            variant = chosen_variant(folder) if backend != "torch" and members is None else "ensemble"
        elif variant != "ensemble":
            if backend == "torch" or members is not None:
                raise GripforceError(
                    f"variant {variant!r} runs on ONNX Runtime with all it was made from: leave out "
                    "--backend torch and --members"
                )
            from gripforce.deploy.variants import require_holds

            require_holds(folder, variant, force)
        if variant != "ensemble":
            path = variant_file(folder, variant)
            return cls._onnx(folder, path, None, variant, frame_size, cv_precision, k_sigma, spin)
        onnx_path = folder.onnx_path
        if backend == "auto":
            backend = "onnx" if onnx_path.is_file() else "torch"
        if backend == "onnx":
            if not onnx_path.is_file():
                raise GripforceError(
                    f"{run}: no {onnx_path.name}; run 'gripforce export --run {run} --format onnx' first"
                )
            return cls._onnx(folder, onnx_path, members, "ensemble", frame_size, cv_precision, k_sigma, spin)
        if device not in ("cpu", "cuda"):
            raise GripforceError(f"device {device!r}: must be cpu or cuda")
        ensemble, info = build_ensemble(run, members)
        if device == "cuda":
            import torch

            if not torch.cuda.is_available():
                raise GripforceError("device 'cuda': no CUDA GPU is visible to PyTorch")
            ensemble = ensemble.to("cuda")
        spec = PreprocessSpec.model_validate(info["preprocess"])
        backend_name = "torch" if device == "cpu" else "torch-cuda"
        return cls(
            run,
            spec,
            frame_size,
            info["theta"],
            info,
            backend_name,
            ensemble,
            len(ensemble.members),
            cv_precision,
            k_sigma,
        )

    @classmethod
    def _onnx(
        cls,
        folder: Run,
        path: Path,
        members: int | None,
        variant: str,
        frame_size: tuple[int, int],
        cv_precision: float,
        k_sigma: float,
        spin: bool = True,
    ) -> Predictor:
        """A predictor over one of the run's ONNX graphs (the ensemble's or a variant's)."""
        import onnx
        import onnxruntime as ort

        run = folder.root
        if not path.is_file():
            raise GripforceError(f"{path}: missing: make the {variant} variant first (docs/service.md)")
        try:
            props = {p.key: p.value for p in onnx.load(str(path), load_external_data=False).metadata_props}
            info = json.loads(props["gripforce_info"])
            n = int(props["members"])
            output = props.get("output", "members")
            spec = PreprocessSpec.model_validate(info["preprocess"])
            options = ort.SessionOptions()
            options.add_session_config_entry("session.intra_op.allow_spinning", "1" if spin else "0")
            session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        except Exception as exc:
            raise GripforceError(
                f"{path}: not a readable gripforce ONNX export (truncated, corrupt or from "
                f"elsewhere: {type(exc).__name__}: {str(exc)[:200]}); make it again ('{_REMAKE[variant]} "
                f"--run {run}', docs/service.md)"
            ) from None
        if members is not None and members != n:
            raise GripforceError(
                f"{path}: exported with {n} members, not {members}; export it again with {members} members"
            )
        backend = "onnx" if variant == "ensemble" else f"onnx-{variant}"
        return cls(
            run,
            spec,
            frame_size,
            info["theta"],
            info,
            backend,
            session,
            n,
            cv_precision,
            k_sigma,
            output,
            variant,
        )

    def _members(self, pair: np.ndarray, theta: float, force: float, lateral: bool) -> np.ndarray:
        inputs = (pair[None], *(np.array([v], dtype=np.float32) for v in (theta, force, float(lateral))))
        if self._feed is not None:
            return self._runner.run(None, self._feed(*inputs))[0][0]
        import torch

        device = self._runner.mean.device  # the Ensemble's normalisation buffer says where it lives
        with self._lock, torch.inference_mode():
            return self._runner(*(torch.from_numpy(v).to(device) for v in inputs))[0].cpu().numpy()

    def frames_taken(self) -> str:
        """What frames this run takes, for an error about frames it refused."""
        w, h = self.frame_size
        return f"this run takes {describe_jaws(self.sensors)} frames of {w}x{h}: frames of another sensor?"

    def predict(
        self,
        left: np.ndarray,
        right: np.ndarray,
        theta_deg: float | None = None,
        grip_force_n: float | None = None,
        surface: str | None = None,
        part: str | None = None,
        sensor: str | None = None,
    ) -> Prediction:
        """The permitted force for two raw frames (and theta, the commanded grip force F_G and
        the gripped surface, for models that take them). With ``part``, that part's calibration
        (``gripforce calibrate``) is applied when the run has one; the prediction says whether.
        With ``sensor``, the frames' sensor model must be the run's (frames of another sensor
        look nothing alike; their size is checked either way)."""
        if sensor is not None and any(sensor != self.sensors[s] for s in ("left", "right")):
            raise InputError(
                f"sensor = {sensor!r}: this run was trained on {describe_jaws(self.sensors)} frames, not "
                f"{describe_jaws({'left': sensor, 'right': sensor})}; use a run trained on that sensor"
            )
        w, h = self.frame_size
        for frame, side in ((left, "left"), (right, "right")):
            check_frame(frame, side, None)
            if (frame.shape[1], frame.shape[0]) != (w, h):
                raise InputError(
                    f"{side}: image is {frame.shape[1]}x{frame.shape[0]} px: must be {w}x{h} px (width x "
                    f"height) ({self.frames_taken()})"
                )
        if self.theta and theta_deg is None:
            raise InputError("theta_deg: this model takes the grip rotation theta as an input; give it")
        if not self.theta and theta_deg is not None:
            raise InputError(
                f"theta_deg = {theta_deg}: this model was trained without theta and would ignore it; leave "
                "it out"
            )
        theta = float(theta_deg or 0.0)
        if not (math.isfinite(theta) and -180.0 <= theta <= 180.0):
            raise InputError(f"theta_deg = {theta_deg}: must be within -180..180")
        if self.grip_force and grip_force_n is None:
            raise InputError(
                "grip_force_n: this model takes the commanded grip force F_G as an input; give it"
            )
        force = float(grip_force_n if grip_force_n is not None else 0.0)
        if not (math.isfinite(force) and 0.0 <= force <= MAX_GRIP_FORCE_N):
            raise InputError(
                f"grip_force_n = {grip_force_n}: must be within 0..{MAX_GRIP_FORCE_N:g} N (the WSG-50's "
                "range)"
            )
        if self.surface and surface is None:
            raise InputError(
                f"surface: this model takes the gripped surface ({' or '.join(SURFACES)}) as an input; give "
                "it"
            )
        if surface is not None and surface not in SURFACES:
            raise InputError(f"surface = {surface!r}: must be one of {', '.join(SURFACES)}")
        pair = resize_pair(left, right, tuple(self.spec.input_size))
        raw = self._members(pair, theta, force, surface == "lateral").astype(np.float64)
        if self.output == "mean_spread":  # a student: the ensemble's mean and spread in one pass
            mean, spread = float(raw[0] * self.scale + self.offset), float(raw[1] * self.scale)
            out = np.array([mean])
        else:
            out = raw * self.scale + self.offset
            mean = float(out.mean())
            spread = float(out.std()) if out.size > 1 else 0.0
        cal = self.calibrations.get(part) if part is not None else None
        if cal is None:
            half = float(interval_half_width(spread, self.cv_precision_n, self.k_sigma))
            return Prediction(
                mean,
                spread,
                self.cv_precision_n,
                mean - half,
                mean + half,
                self.k_sigma,
                [float(v) for v in out],
                self.backend,
                part,
                pull=self.pull,
                target=self.target,
            )
        half = calibrated_half_width(mean, spread, self.cv_precision_n, cal.scale, cal.scale_sd, self.k_sigma)
        mean, out = cal.scale * mean, cal.scale * out
        return Prediction(
            mean,
            cal.scale * spread,
            self.cv_precision_n,
            mean - half,
            mean + half,
            self.k_sigma,
            [float(v) for v in out],
            self.backend,
            part,
            {"scale": cal.scale, "scale_sd": cal.scale_sd, "pulls": cal.pulls},
            pull=self.pull,
            target=self.target,
        )

    def describe(self) -> dict[str, Any]:
        """What the service's model-info endpoint tells."""
        return {
            "run": str(self.run),
            "model": self.info["arch"],
            "arch_args": self.info["arch_args"],
            "theta": self.theta,
            "grip_force": self.grip_force,
            "surface": self.surface,
            "pull": self.pull,
            "target": self.target,
            "members": self.members,
            "backend": self.backend,
            "variant": self.variant,
            "frame_size": list(self.frame_size),
            "input_size": list(self.spec.input_size),
            "data_fingerprint": self.info["data_fingerprint"],
            "label_scale_n": self.scale,
            "cv_precision_n": self.cv_precision_n,
            "k_sigma": self.k_sigma,
            "calibrated_parts": sorted(self.calibrations),
            "gripforce": self.info["gripforce"],
        }


def build_ensemble(run: Path, members: int | None = None) -> tuple[Any, dict[str, Any]]:
    """The run's first ``members`` fold models as one :class:`~gripforce.deploy.ensemble.Ensemble` (eval
    mode)."""
    from gripforce.deploy.ensemble import Ensemble

    models, infos = Run.open(run).load_models()
    if members is not None:
        if not 1 <= members <= len(models):
            raise GripforceError(
                f"members = {members}: the run has {len(models)} fold models (1..{len(models)})"
            )
        models, infos = models[:members], infos[:members]
    info = infos[0]
    ensemble = Ensemble(models, PreprocessSpec.model_validate(info["preprocess"])).eval()
    return ensemble, info
