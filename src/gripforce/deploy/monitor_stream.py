"""The service's slip-monitor stream: a WebSocket that takes frame pairs and answers each one's
shear state (docs/monitor.md).

    WS /v1/monitor?fps=25&width=320&height=240&channels=3[&method=learned][&time=1]

The bearer token goes in the ``Authorization`` header, as for every endpoint but /health. Each
binary message is one frame pair: the left jaw's frame, then the right's, uint8, row-major,
``height * width * channels`` bytes each (channels 3: RGB, 1: grey); with ``time=1`` the pair
opens with its capture time (8 bytes, float64 little-endian, s on any clock), and the answers'
times count from the first pair's instead of counting pairs at ``fps``. Each is answered with one
text message, the monitor's JSON for that pair (as ``gripforce monitor --json`` prints it). A
text message ``{"arm": true}`` takes the next pair as the grip's reference (a rig sends it when
its gripper reports the grip); ``{"rearm": true}`` waits for the gels to settle again;
``{"disarm": true}`` stops the watch before the gripper opens (the pairs after it are answered
``disarmed`` until ``arm`` or ``rearm``). All three clear SLIP. ``method=learned`` watches with
the learned monitor (the service's model: the one gripforce ships, or ``serve --monitor-model``;
RGB frames only), whose answers carry its score.

A refusal is one text message ``{"detail": "<what>: <rule>"}`` and the socket's close: 1008 for
a missing or wrong token (before the handshake completes: HTTP 403), 1003 for a message of the
wrong kind or size, 1007 for a frame the monitor cannot watch (no markers, say), 1001 when no
message came for ``idle_timeout_s``.
"""

from __future__ import annotations

import asyncio
import hmac
import json
from typing import Any

import numpy as np
from fastapi import WebSocket
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect

from gripforce.monitor import MonitorParams, SlipMonitor
from gripforce.monitor.learned import LearnedMonitor, SlipModel, load_model
from gripforce.monitor.markers import MonitorError

__all__ = ["MonitorStream", "MAX_SIDE_PX"]

MAX_SIDE_PX = 1280
"""The largest frame side taken: a pair of 1280 x 1280 RGB frames is 9.8 MB, within uvicorn's
16 MiB limit on a WebSocket message (a Mini's native frame is 640 x 480)."""


class _Refused(Exception):
    def __init__(self, code: int, detail: str) -> None:
        super().__init__(detail)
        self.code, self.detail = code, detail


def _query_number(ws: WebSocket, name: str, kind: type, low: float, high: float, default: Any = None) -> Any:
    raw = ws.query_params.get(name)
    if raw is None:
        if default is None:
            raise _Refused(1003, f"{name}: missing: the query names fps, width, height (and channels)")
        return default
    try:
        value = kind(raw)
    except ValueError:
        raise _Refused(1003, f"{name}={raw!r}: not a number") from None
    if not (low <= value <= high):
        raise _Refused(1003, f"{name}={raw}: must be within [{low:g}, {high:g}]")
    return value


class MonitorStream:
    """The endpoint's state: the token, the monitor's settings, the idle timeout, the learned
    monitor's model (default: the one gripforce ships, read at the first learned stream)."""

    def __init__(
        self,
        token: str | None,
        params: MonitorParams | None = None,
        idle_timeout_s: float = 10.0,
        model: SlipModel | None = None,
    ):
        self.token, self.params, self.idle_timeout_s = token, params or MonitorParams(), idle_timeout_s
        self.model = model

    async def __call__(self, ws: WebSocket) -> None:
        if self.token is not None:
            given = ws.headers.get("authorization", "")
            if not hmac.compare_digest(given.encode(), f"Bearer {self.token}".encode()):
                await ws.close(1008, "missing or wrong bearer token")
                return
        await ws.accept()
        try:
            await self._serve(ws)
        except _Refused as refusal:
            await ws.send_text(json.dumps({"detail": refusal.detail}))
            await ws.close(refusal.code, refusal.detail[:120])  # a close reason holds 123 bytes
        except WebSocketDisconnect:
            return

    async def _serve(self, ws: WebSocket) -> None:
        fps = _query_number(ws, "fps", float, 1.0, 10_000.0)
        width = _query_number(ws, "width", int, 8, MAX_SIDE_PX)
        height = _query_number(ws, "height", int, 8, MAX_SIDE_PX)
        channels = _query_number(ws, "channels", int, 1, 3, default=3)
        if channels not in (1, 3):
            raise _Refused(1003, f"channels={channels}: must be 1 (grey) or 3 (RGB)")
        method = ws.query_params.get("method", "classical")
        if method not in ("classical", "learned"):
            raise _Refused(1003, f"method={method!r}: must be classical or learned")
        stamped = _query_number(ws, "time", int, 0, 1, default=0) == 1
        shape = (height, width) if channels == 1 else (height, width, 3)
        one = height * width * channels
        head = 8 if stamped else 0  # time=1: each pair opens with its capture time, float64 LE
        monitor: SlipMonitor | LearnedMonitor
        if method == "classical":
            monitor = SlipMonitor(fps, self.params)
        else:
            if channels != 3:
                raise _Refused(
                    1003, f"channels={channels}: the learned monitor takes RGB frames (channels=3)"
                )
            if self.model is None:
                self.model = load_model()
            try:
                monitor = LearnedMonitor(fps, self.model, self.params)
            except MonitorError as exc:
                raise _Refused(1003, str(exc)) from None
        arm_next = False
        pairs = 0
        while True:
            try:
                message = await asyncio.wait_for(ws.receive(), self.idle_timeout_s)
            except TimeoutError:
                raise _Refused(1001, f"no message for {self.idle_timeout_s:g} s: closing") from None
            if message["type"] == "websocket.disconnect":
                return
            if message.get("text") is not None:
                arm_next = self._command(message["text"], monitor, arm_next)
                continue
            data = message.get("bytes") or b""
            if len(data) != head + 2 * one:
                what = "frames with its capture time (time=1)" if stamped else "frames"
                order = "the time's 8, then left, then right" if stamped else "left, then right"
                raise _Refused(
                    1003,
                    f"frame pair {pairs}: {len(data)} bytes: a pair of {width}x{height}x{channels} "
                    f"{what} is {head + 2 * one} bytes ({order})",
                )
            captured = float(np.frombuffer(data, "<f8", 1)[0]) if stamped else None
            left = np.frombuffer(data, np.uint8, one, head).reshape(shape)
            right = np.frombuffer(data, np.uint8, one, head + one).reshape(shape)
            try:
                if arm_next:
                    await run_in_threadpool(monitor.arm, left, right)
                    arm_next = False
                frame = await run_in_threadpool(monitor.update, left, right, captured)
            except MonitorError as exc:
                raise _Refused(1007, f"frame pair {pairs}: {exc}") from None
            pairs += 1
            await ws.send_text(json.dumps(frame.as_dict()))

    @staticmethod
    def _command(text: str, monitor: SlipMonitor | LearnedMonitor, arm_next: bool) -> bool:
        try:
            command = json.loads(text)
        except json.JSONDecodeError:
            command = None
        if command == {"arm": True}:
            return True
        if command == {"rearm": True}:
            monitor.rearm()
            return False
        if command == {"disarm": True}:
            monitor.disarm()
            return False
        raise _Refused(
            1003,
            f'text message {text[:40]!r}: the commands are {{"arm": true}}, {{"rearm": true}} and '
            '{"disarm": true}',
        )
