"""The HTTP service (FastAPI): a grip decision per request.

    GET  /health            liveness, no token needed
    GET  /v1/model          what is being served
    POST /v1/predict        multipart: files ``left``, ``right`` (PNG); form ``theta_deg``,
                            ``grip_force_n``, ``surface``, ``part``, ``required_force_n``
    POST /v1/predict/raw    JSON: ``left``/``right`` = {"shape": [h, w, 3], "data": base64 of the
                            uint8 RGB bytes}, ...
    POST /v1/predict/wrench multipart as /v1/predict, with the process wrench ``f_y_n``, ``f_z_n``,
                            ``m_x_nm`` instead of ``required_force_n``: the three capacities and
                            PROCEED or REGRIP on it (served with the y and twist runs beside z;
                            gripforce.deploy.wrench_decision)
    POST /v1/predict/wrench/raw  JSON as /v1/predict/raw, with ``f_y_n``, ``f_z_n``, ``m_x_nm``
    WS   /v1/monitor        the slip monitor: frame pairs in, each one's shear state out
                            (gripforce.deploy.monitor_stream)
    GET  /openapi.json, /docs

It takes what ``gripforce predict`` takes and nothing else: 8-bit RGB PNGs (or raw RGB bytes)
of the model's frame size, the size read from the PNG header before anything is decoded; finite
numbers within their ranges. Every refusal is ``{"detail": "<field>: <rule>"}``: 401 without the
token, 400 for a body that cannot be parsed at all, 408 for a body slower than ``body_timeout_s``,
413 for a body over the limit however it is sent (Content-Length or chunked), 422 for a bad image
or value. Every status is declared in the OpenAPI with that schema. :func:`server_config` adds a
header timeout: a client that opens a connection and sends no complete request head within
``header_timeout_s`` is dropped.
"""

from __future__ import annotations

import asyncio
import base64
import binascii
import hmac
import json
import time
from typing import Annotated, Any, Literal

import numpy as np
import uvicorn
from fastapi import Depends, FastAPI, File, Form, HTTPException, Request, UploadFile, WebSocket
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field, Strict, create_model
from uvicorn.protocols.http.h11_impl import H11Protocol

from gripforce import __version__
from gripforce.data.images import decode_png
from gripforce.deploy.decision import DecisionRule
from gripforce.deploy.decision import answer as decision_answer
from gripforce.deploy.monitor_stream import MonitorStream
from gripforce.deploy.predictor import MAX_GRIP_FORCE_N, InputError, Predictor
from gripforce.deploy.wrench_decision import WrenchPredictor, WrenchRule, wrench_answer
from gripforce.errors import GripforceError
from gripforce.monitor import MonitorParams
from gripforce.monitor.learned import SlipModel
from gripforce.parts import SURFACES
from gripforce.sensors import SENSOR_NAMES

__all__ = ["create_app", "server_config", "ErrorBody"]

MAX_FORCE_N = 1000.0
"""The largest ``required_force_n`` taken (the WSG-50 grips with at most 80 N a jaw)."""


class ErrorBody(BaseModel):
    """Every refusal: what was wrong, naming the field."""

    detail: str


def _raw_models(width: int, height: int) -> tuple[type[BaseModel], type[BaseModel]]:
    """The raw request's models for the served frame size, so that the OpenAPI schema states
    exactly what is accepted: shape [height, width, 3] and base64 of that many bytes."""
    n = width * height * 3
    chars, pad = 4 * ((n + 2) // 3), (3 - n % 3) % 3
    image = create_model(
        "RawImage",
        shape=(
            tuple[Literal[height], Literal[width], Literal[3]],
            Field(description="[height, width, 3] of the served frames"),
        ),
        data=(
            str,
            Field(
                min_length=chars,
                max_length=chars,
                pattern=rf"^[A-Za-z0-9+/]{{{chars - pad}}}={{{pad}}}$",
                description="base64 of the uint8 RGB bytes, row-major",
            ),
        ),
    )
    request = create_model(
        "RawRequest",
        left=(image, ...),
        right=(image, ...),
        theta_deg=(
            Annotated[float, Strict()] | None,
            Field(None, ge=-180, le=180, allow_inf_nan=False, description="Grip rotation, degrees."),
        ),
        grip_force_n=(
            Annotated[float, Strict()] | None,
            Field(
                None,
                ge=0,
                le=MAX_GRIP_FORCE_N,
                allow_inf_nan=False,
                description="Commanded grip force F_G per jaw, N (for models that take it).",
            ),
        ),
        surface=(
            Literal[SURFACES] | None,
            Field(None, description="The gripped surface, face or lateral (for models that take it)."),
        ),
        part=(
            str | None,
            Field(
                None,
                min_length=1,
                max_length=200,
                description="The part gripped: its calibration is applied when the run has one.",
            ),
        ),
        required_force_n=(
            Annotated[float, Strict()] | None,
            Field(
                None,
                ge=0,
                le=MAX_FORCE_N,
                allow_inf_nan=False,
                description="Force the next process step needs, N; gives a decision.",
            ),
        ),
        sensor=(
            Literal[SENSOR_NAMES] | None,
            Field(None, description="The frames' sensor model; refused unless it is the run's."),
        ),
    )
    return image, request


def _raw_wrench_model(request: type[BaseModel]) -> type[BaseModel]:
    """The raw request with the process wrench, all three components required, in place of
    ``required_force_n``."""

    def component(bound: float, what: str) -> Any:
        return (
            Annotated[float, Strict()],
            Field(ge=-bound, le=bound, allow_inf_nan=False, description=what),
        )

    fields = {k: (v.annotation, v) for k, v in request.model_fields.items() if k != "required_force_n"}
    return create_model(
        "RawWrenchRequest",
        __config__=ConfigDict(extra="forbid"),  # a stray required_force_n would decide nothing here
        **fields,
        f_y_n=component(MAX_FORCE_N, "Process f_y, N."),
        f_z_n=component(MAX_FORCE_N, "Process f_z, N."),
        m_x_nm=component(100.0, "Process m_x about the closing axis, N m."),
    )


def _decode_raw(raw: Any, name: str) -> np.ndarray:
    shape = list(raw.shape)
    try:
        data = base64.b64decode(raw.data, validate=True)
    except (binascii.Error, ValueError):
        raise InputError(f"{name}.data: not valid base64") from None
    expected = shape[0] * shape[1] * 3
    if len(data) != expected:
        raise InputError(f"{name}.data: {len(data)} bytes, but shape {shape} needs {expected}")
    return np.frombuffer(data, np.uint8).reshape(shape)


class BodyLimit:
    """ASGI middleware: read the whole body first, refusing one above ``limit`` bytes with 413
    (by Content-Length, or as it streams in chunked) and one that takes longer than
    ``timeout_s`` with 408, before any of it is parsed; then hand it to the app."""

    def __init__(self, app: Any, limit: int, timeout_s: float) -> None:
        self.app, self.limit, self.timeout_s = app, limit, timeout_s

    @staticmethod
    async def _refuse(send: Any, status: int, detail: str) -> None:
        body = json.dumps({"detail": detail}).encode()
        await send(
            {
                "type": "http.response.start",
                "status": status,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                    (b"connection", b"close"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope.get("headers", [])).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.limit:
            await self._refuse(
                send, 413, f"body: {int(length)} bytes: exceeds the limit of {self.limit} bytes"
            )
            return
        body = bytearray()
        deadline = asyncio.get_running_loop().time() + self.timeout_s
        while True:
            left = deadline - asyncio.get_running_loop().time()
            try:
                message = await asyncio.wait_for(receive(), max(left, 0.0))
            except TimeoutError:
                await self._refuse(send, 408, f"body: not received within {self.timeout_s:g} s")
                return
            if message["type"] == "http.disconnect":
                return
            body += message.get("body", b"")
            if len(body) > self.limit:
                await self._refuse(send, 413, f"body: exceeds the limit of {self.limit} bytes")
                return
            if not message.get("more_body", False):
                break
        replayed = False

        async def replay() -> dict[str, Any]:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": bytes(body), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


class _HeaderDeadline(H11Protocol):
    """uvicorn's h11 protocol, dropping a connection whose request head is not complete within
    ``header_timeout_s`` of its opening or of the last response (uvicorn has no such timeout:
    a client that sends its headers byte by byte would hold the connection for ever)."""

    header_timeout_s = 10.0

    def connection_made(self, transport: Any) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm()

    def _arm(self) -> None:
        self._head_timer = self.loop.call_later(self.header_timeout_s, self._expire)

    def _expire(self) -> None:
        if (self.cycle is None or self.cycle.response_complete) and not self.transport.is_closing():
            self.transport.close()

    def handle_events(self) -> None:
        super().handle_events()
        if self.cycle is not None and not self.cycle.response_complete:
            self._head_timer.cancel()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._head_timer.cancel()
        self._arm()

    def handle_websocket_upgrade(self, event: Any) -> None:
        # the connection is the WebSocket's now (/v1/monitor has its own idle timeout); this
        # timer would close it under the socket two seconds on
        self._head_timer.cancel()
        super().handle_websocket_upgrade(event)

    def connection_lost(self, exc: Exception | None) -> None:
        self._head_timer.cancel()
        super().connection_lost(exc)


def server_config(
    app: FastAPI, host: str, port: int, header_timeout_s: float = 10.0, **kwargs: Any
) -> uvicorn.Config:
    """The uvicorn config gripforce serves with: the app behind the header timeout."""
    protocol = type("HeaderDeadline", (_HeaderDeadline,), {"header_timeout_s": header_timeout_s})
    return uvicorn.Config(app, host=host, port=port, http=protocol, **kwargs)


_ERRORS = {
    status: {"model": ErrorBody, "description": text}
    for status, text in (
        (400, "a body that cannot be parsed at all (not JSON, not multipart)"),
        (401, "missing or wrong bearer token"),
        (408, "body not received in time"),
        (413, "body over the limit"),
        (422, "a bad image or value, named"),
    )
}


def _validation_detail(exc: RequestValidationError) -> str:
    parts = []
    for err in exc.errors():
        loc = [str(p) for p in err.get("loc", ()) if p not in ("body", "query", "form")]
        parts.append(f"{'.'.join(loc) or 'body'}: {err.get('msg', 'invalid')}")
    return "; ".join(parts)


class _Service:
    """The service's state (the predictor, the decision rule, the token) and its endpoints, one
    method each; :func:`create_app` routes them."""

    def __init__(
        self,
        predictor: Predictor,
        token: str | None,
        rule: DecisionRule,
        wrench: WrenchPredictor | None = None,
        wrench_rule: WrenchRule | None = None,
    ) -> None:
        self.predictor, self.token, self.rule = predictor, token, rule
        self.wrench, self.wrench_rule = wrench, wrench_rule or WrenchRule()

    def authorized(self, request: Request) -> None:
        """A dependency of every endpoint but /health: the bearer token, compared in constant time."""
        if self.token is None:
            return
        given = request.headers.get("authorization", "")
        if not hmac.compare_digest(given.encode(), f"Bearer {self.token}".encode()):
            raise HTTPException(401, "missing or wrong bearer token", headers={"WWW-Authenticate": "Bearer"})

    def answer(
        self,
        left: np.ndarray,
        right: np.ndarray,
        theta: float | None,
        grip_force: float | None,
        surface: str | None,
        part: str | None,
        required: float | None,
        sensor: str | None = None,
    ) -> dict[str, Any]:
        """The prediction and the decision for one grip, with the time it took."""
        t0 = time.perf_counter()
        try:
            prediction = self.predictor.predict(left, right, theta, grip_force, surface, part, sensor)
            out = decision_answer(prediction, self.rule, required)
        except InputError as exc:
            raise HTTPException(422, str(exc)) from None
        out["latency_ms"] = 1e3 * (time.perf_counter() - t0)
        return out

    def health(self) -> dict[str, str]:
        return {"status": "ok", "gripforce": __version__}

    def model_info(self) -> dict[str, Any]:
        out = {**self.predictor.describe(), "decision_rule": self.rule.model_dump()}
        if self.wrench is not None:
            out["wrench"] = {
                "runs": {name: str(p.run) for name, p in self.wrench.predictors.items()},
                "rule": self.wrench_rule.model_dump(),
            }
        return out

    def predict(
        self,
        left: Annotated[
            UploadFile, File(description="Left jaw's frame: an 8-bit RGB PNG of the model's frame size")
        ],
        right: Annotated[UploadFile, File(description="Right jaw's frame, likewise")],
        theta_deg: Annotated[
            float, Form(ge=-180, le=180, allow_inf_nan=False, description="Grip rotation, degrees")
        ] = None,
        grip_force_n: Annotated[
            float,
            Form(
                ge=0,
                le=MAX_GRIP_FORCE_N,
                allow_inf_nan=False,
                description="Commanded grip force F_G per jaw, N (for models that take it)",
            ),
        ] = None,
        surface: Annotated[
            Literal[SURFACES], Form(description="The gripped surface (for models that take it)")
        ] = None,
        part: Annotated[
            str,
            Form(
                min_length=1,
                max_length=200,
                description="The part gripped: its calibration is applied when the run has one",
            ),
        ] = None,
        required_force_n: Annotated[
            float,
            Form(
                ge=0,
                le=MAX_FORCE_N,
                allow_inf_nan=False,
                description="Force the next step needs, N; gives a decision",
            ),
        ] = None,
        sensor: Annotated[
            Literal[SENSOR_NAMES],
            Form(description="The frames' sensor model; refused unless it is the run's"),
        ] = None,
    ) -> dict[str, Any]:
        images = self.decode_pngs(left, right)
        return self.answer(*images, theta_deg, grip_force_n, surface, part, required_force_n, sensor)

    def decode_pngs(self, left: UploadFile, right: UploadFile) -> tuple[np.ndarray, np.ndarray]:
        """Both uploaded frames, of the served frame size (422 naming the jaw otherwise)."""
        size = self.predictor.frame_size
        try:
            return (
                decode_png(left.file.read(), "left", size, InputError),
                decode_png(right.file.read(), "right", size, InputError),
            )
        except InputError as exc:
            wrong_size = f" px: must be {size[0]}x{size[1]} px" in str(exc)  # decode_png's size rule
            hint = f" ({self.predictor.frames_taken()})" if wrong_size else ""
            raise HTTPException(422, f"{exc}{hint}") from None

    def answer_wrench(
        self,
        images: tuple[np.ndarray, np.ndarray],
        grip: tuple[float | None, float | None, str | None, str | None, str | None],
        wrench: tuple[float, float, float],
    ) -> dict[str, Any]:
        """The three capacities and the decision on ``wrench`` for one grip (theta, F_G, surface,
        part, sensor), with the time it took."""
        assert self.wrench is not None  # routed only with a WrenchPredictor
        t0 = time.perf_counter()
        try:
            caps = self.wrench.predict(*images, *grip)
            out = wrench_answer(caps, self.wrench_rule, wrench)
        except InputError as exc:
            raise HTTPException(422, str(exc)) from None
        out["latency_ms"] = 1e3 * (time.perf_counter() - t0)
        return out

    def predict_wrench(
        self,
        left: Annotated[
            UploadFile, File(description="Left jaw's frame: an 8-bit RGB PNG of the models' frame size")
        ],
        right: Annotated[UploadFile, File(description="Right jaw's frame, likewise")],
        f_y_n: Annotated[
            float, Form(ge=-MAX_FORCE_N, le=MAX_FORCE_N, allow_inf_nan=False, description="Process f_y, N")
        ],
        f_z_n: Annotated[
            float, Form(ge=-MAX_FORCE_N, le=MAX_FORCE_N, allow_inf_nan=False, description="Process f_z, N")
        ],
        m_x_nm: Annotated[
            float,
            Form(ge=-100, le=100, allow_inf_nan=False, description="Process m_x about the closing axis, N m"),
        ],
        theta_deg: Annotated[
            float, Form(ge=-180, le=180, allow_inf_nan=False, description="Grip rotation, degrees")
        ] = None,
        grip_force_n: Annotated[
            float,
            Form(ge=0, le=MAX_GRIP_FORCE_N, allow_inf_nan=False, description="Commanded grip force F_G, N"),
        ] = None,
        surface: Annotated[
            Literal[SURFACES], Form(description="The gripped surface (for models that take it)")
        ] = None,
        part: Annotated[
            str, Form(min_length=1, max_length=200, description="The part gripped (its calibrations)")
        ] = None,
        sensor: Annotated[
            Literal[SENSOR_NAMES],
            Form(description="The frames' sensor model; refused unless it is the runs'"),
        ] = None,
    ) -> dict[str, Any]:
        images = self.decode_pngs(left, right)
        return self.answer_wrench(
            images, (theta_deg, grip_force_n, surface, part, sensor), (f_y_n, f_z_n, m_x_nm)
        )

    def predict_wrench_raw(self, req: Any) -> dict[str, Any]:
        try:
            images = _decode_raw(req.left, "left"), _decode_raw(req.right, "right")
        except InputError as exc:
            raise HTTPException(422, str(exc)) from None
        return self.answer_wrench(
            images,
            (req.theta_deg, req.grip_force_n, req.surface, req.part, req.sensor),
            (req.f_y_n, req.f_z_n, req.m_x_nm),
        )

    def predict_raw(self, req: Any) -> dict[str, Any]:
        try:
            images = _decode_raw(req.left, "left"), _decode_raw(req.right, "right")
        except InputError as exc:
            raise HTTPException(422, str(exc)) from None
        return self.answer(
            *images, req.theta_deg, req.grip_force_n, req.surface, req.part, req.required_force_n, req.sensor
        )


async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
    return JSONResponse({"detail": _validation_detail(exc)}, status_code=422)


def create_app(
    predictor: Predictor,
    token: str | None = None,
    max_body_bytes: int = 8 * 1024 * 1024,
    rule: DecisionRule | None = None,
    body_timeout_s: float = 10.0,
    monitor: MonitorParams | None = None,
    monitor_model: SlipModel | None = None,
    wrench: WrenchPredictor | None = None,
    wrench_rule: WrenchRule | None = None,
) -> FastAPI:
    """The service's app for ``predictor``; serve it with :func:`server_config`. ``monitor``: the
    slip monitor's settings for /v1/monitor, whose sockets close after ``body_timeout_s`` idle;
    ``monitor_model``: the learned monitor's model there (default the one gripforce ships).
    ``wrench``: the three capacity runs (``predictor`` among them, as z), which route
    /v1/predict/wrench under ``wrench_rule``."""
    if predictor.target == "lever":
        raise GripforceError(
            f"{predictor.run}: a lever run (target lever) decides nothing alone; serve the z capacity's run "
            "and give the lever runs with --run-lever-z and --run-lever-y"
        )
    if wrench is not None and wrench.frame_size != predictor.frame_size:
        raise GripforceError(
            f"the wrench runs take {wrench.frame_size[0]}x{wrench.frame_size[1]} px frames, the served run "
            f"{predictor.frame_size[0]}x{predictor.frame_size[1]} px: serve them with their own z run"
        )
    service = _Service(predictor, token, rule or DecisionRule(), wrench, wrench_rule)
    app = FastAPI(
        title="gripforce",
        version=__version__,
        description="Permitted process force of a grip from two GelSight frames, and PROCEED or REGRIP.",
    )
    app.add_middleware(BodyLimit, limit=max_body_bytes, timeout_s=body_timeout_s)
    app.add_exception_handler(RequestValidationError, _invalid)
    guarded = [Depends(service.authorized)]
    app.get("/health")(service.health)
    app.get("/v1/model", dependencies=guarded, responses={401: _ERRORS[401]})(service.model_info)
    app.post("/v1/predict", dependencies=guarded, responses=_ERRORS)(service.predict)
    if wrench is not None:
        app.post("/v1/predict/wrench", dependencies=guarded, responses=_ERRORS)(service.predict_wrench)
    # the request model is made for this predictor's frame size: the endpoint is a function of its
    # own whose annotation FastAPI reads (annotations are strings here, postponed evaluation)
    _, raw_request = _raw_models(*predictor.frame_size)

    def predict_raw(req: Any) -> dict[str, Any]:
        return service.predict_raw(req)

    predict_raw.__annotations__["req"] = raw_request
    app.post("/v1/predict/raw", dependencies=guarded, responses=_ERRORS)(predict_raw)
    if wrench is not None:

        def predict_wrench_raw(req: Any) -> dict[str, Any]:
            return service.predict_wrench_raw(req)

        predict_wrench_raw.__annotations__["req"] = _raw_wrench_model(raw_request)
        app.post("/v1/predict/wrench/raw", dependencies=guarded, responses=_ERRORS)(predict_wrench_raw)
    stream = MonitorStream(token, monitor, idle_timeout_s=body_timeout_s, model=monitor_model)

    async def monitor_stream(websocket: WebSocket) -> None:
        await stream(websocket)

    app.websocket("/v1/monitor")(monitor_stream)
    return app
