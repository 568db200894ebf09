"""The HTTP service (FastAPI): a grip decision per request.

    GET  /health            liveness, no token needed
    GET  /v1/model          what is being served
    POST /v1/predict        multipart: files ``left``, ``right`` (PNG); form ``theta_deg``, ``required_force_n``
    POST /v1/predict/raw    JSON: ``left``/``right`` = {"shape": [h, w, 3], "data": base64 of the uint8 RGB bytes}, ...
    GET  /openapi.json, /docs

With a token, every /v1 request needs ``Authorization: Bearer <token>``. Bodies above the limit
get 413; bad images or parameters 400 or 422 with a message; never a crash.
"""

from __future__ import annotations

import base64
import binascii
import hmac
import json
import time
from typing import Annotated, Any

import cv2
import numpy as np
from fastapi import Depends, FastAPI, File, Form, HTTPException, Request, UploadFile
from pydantic import BaseModel, Field

from gripforce import __version__
from gripforce.deploy.decision import DecisionRule, decide
from gripforce.deploy.predictor import InputError, Predictor

__all__ = ["create_app"]


class RawImage(BaseModel):
    shape: list[int] = Field(description="[height, width, 3]")
    data: str = Field(description="base64 of the uint8 RGB bytes, row-major")


class RawRequest(BaseModel):
    left: RawImage
    right: RawImage
    theta_deg: float | None = None
    required_force_n: float | None = Field(None, description="Force the next process step needs, N; gives a decision.")


def _decode_png(data: bytes, name: str) -> np.ndarray:
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        raise InputError(f"{name}: not a PNG file")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{name}: corrupt PNG (cannot be decoded)")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _decode_raw(raw: RawImage, name: str) -> np.ndarray:
    if len(raw.shape) != 3 or raw.shape[2] != 3 or min(raw.shape) <= 0:
        raise InputError(f"{name}.shape {raw.shape}: must be [height, width, 3]")
    try:
        data = base64.b64decode(raw.data, validate=True)
    except (binascii.Error, ValueError):
        raise InputError(f"{name}.data: not valid base64") from None
    expected = raw.shape[0] * raw.shape[1] * 3
    if len(data) != expected:
        raise InputError(f"{name}.data: {len(data)} bytes, but shape {raw.shape} needs {expected}")
    return np.frombuffer(data, np.uint8).reshape(raw.shape)


class _TooLarge(Exception):
    pass


class BodyLimit:
    """ASGI middleware: refuse bodies above ``limit`` bytes with 413, by Content-Length or as
    they stream in (chunked uploads), before any of it is parsed."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app, self.limit = app, limit

    async def _refuse(self, send: Any, detail: str) -> None:
        body = json.dumps({"detail": detail}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope.get("headers", [])).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.limit:
            await self._refuse(send, f"request body of {int(length)} bytes exceeds the limit of {self.limit}")
            return
        received = 0
        started = False

        async def limited_receive() -> dict[str, Any]:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.limit:
                    raise _TooLarge
            return message

        async def tracking_send(message: dict[str, Any]) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _TooLarge:
            if not started:
                await self._refuse(send, f"request body exceeds the limit of {self.limit} bytes")


def create_app(predictor: Predictor, token: str | None = None, max_body_bytes: int = 8 * 1024 * 1024,
               rule: DecisionRule | None = None) -> FastAPI:
    rule = rule or DecisionRule()
    app = FastAPI(title="gripforce", version=__version__,
                  description="Permitted process force of a grip from two GelSight frames, and PROCEED or REGRIP.")

    app.add_middleware(BodyLimit, limit=max_body_bytes)

    def authorized(request: Request) -> None:
        if token is None:
            return
        given = request.headers.get("authorization", "")
        if not hmac.compare_digest(given.encode(), f"Bearer {token}".encode()):
            raise HTTPException(401, "missing or wrong bearer token", headers={"WWW-Authenticate": "Bearer"})

    def answer(left: np.ndarray, right: np.ndarray, theta: float | None, required: float | None) -> dict[str, Any]:
        t0 = time.perf_counter()
        try:
            pred = predictor.predict(left, right, theta)
        except InputError as exc:
            raise HTTPException(422, str(exc)) from None
        out: dict[str, Any] = {"prediction": pred.to_dict()}
        if required is not None:
            out["decision"] = decide(pred, required, rule).to_dict()
        out["latency_ms"] = 1e3 * (time.perf_counter() - t0)
        return out

    @app.get("/health")
    def health() -> dict[str, str]:
        return {"status": "ok", "gripforce": __version__}

    @app.get("/v1/model", dependencies=[Depends(authorized)])
    def model_info() -> dict[str, Any]:
        return {**predictor.describe(), "decision_rule": rule.model_dump()}

    @app.post("/v1/predict", dependencies=[Depends(authorized)])
    def predict(
        left: Annotated[UploadFile, File(description="Left jaw's frame, PNG")],
        right: Annotated[UploadFile, File(description="Right jaw's frame, PNG")],
        theta_deg: Annotated[float | None, Form()] = None,
        required_force_n: Annotated[float | None, Form()] = None,
    ) -> dict[str, Any]:
        try:
            images = _decode_png(left.file.read(), "left"), _decode_png(right.file.read(), "right")
        except InputError as exc:
            raise HTTPException(400, str(exc)) from None
        return answer(*images, theta_deg, required_force_n)

    @app.post("/v1/predict/raw", dependencies=[Depends(authorized)])
    def predict_raw(req: RawRequest) -> dict[str, Any]:
        try:
            images = _decode_raw(req.left, "left"), _decode_raw(req.right, "right")
        except InputError as exc:
            raise HTTPException(400, str(exc)) from None
        return answer(*images, req.theta_deg, req.required_force_n)

    return app
