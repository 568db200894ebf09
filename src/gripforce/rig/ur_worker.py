"""The process that owns ur_rtde's interfaces for :class:`gripforce.rig.arm.UR5e`.

Why a process of its own: once an RTDE link breaks, ur_rtde 1.6.5's control interface
reconnects from its receive thread, and disconnecting it meanwhile can crash the process
(seen as a segfault in its destructor). A crash here ends this worker only; the driver sees the
pipe close, reports a lost link and ends force mode over the dashboard server itself.

Requests (tuples over a multiprocessing pipe) and replies ``("ok", value)`` / ``("err", text)``:
``("connect", host, frequency_hz, control)``, ``("call", "c" | "r", method, args)``,
``("cycle", stale_after_s)`` (wait out the period, then for a fresh data package; returns the
sample), ``("state",)`` (the latest sample) and ``("close",)``. If the driver's process dies the
pipe closes and the worker disconnects and exits; no command reaches the arm after that, so the
RTDE watchdog armed for a pull stops the control script.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import time
from typing import Any

RECEIVED = [
    "timestamp",
    "actual_TCP_pose",
    "actual_TCP_force",
    "robot_mode",
    "safety_mode",
    "safety_status_bits",
    "runtime_state",
    "robot_status_bits",
]


def _sample(c: Any, r: Any) -> dict[str, Any]:
    return {
        "timestamp": float(r.getTimestamp()),
        "pose": list(r.getActualTCPPose()),
        "force": list(r.getActualTCPForce()),
        "safety_bits": int(r.getSafetyStatusBits()),
        "robot_mode": int(r.getRobotMode()),
        "program_running": bool(c.isProgramRunning()) if c is not None else None,
        "linked": bool(r.isConnected() and (c is None or c.isConnected())),
    }


def serve(conn: Any) -> None:
    """The worker's loop: one request at a time until ``close`` or the pipe closes."""
    import rtde_control
    import rtde_receive

    c = r = None
    period_start = None
    last_ts = -1.0
    while True:
        try:
            req = conn.recv()
        except (EOFError, OSError):  # the driver is gone
            break
        op = req[0]
        try:
            if op == "connect":
                _, host, frequency, control = req
                r = rtde_receive.RTDEReceiveInterface(host, frequency, RECEIVED)
                if control:
                    c = rtde_control.RTDEControlInterface(host, frequency)
                value = _sample(c, r)
            elif op == "call":
                _, which, method, args = req
                value = getattr(c if which == "c" else r, method)(*args)
                if method == "initPeriod":
                    value = None
            elif op == "cycle":
                if period_start is not None:
                    c.waitPeriod(period_start)
                period_start = c.initPeriod()
                deadline = time.monotonic() + req[1]
                while float(r.getTimestamp()) == last_ts and r.isConnected() and time.monotonic() < deadline:
                    time.sleep(0.0002)
                value = _sample(c, r)
                value["fresh"] = value["timestamp"] != last_ts
                last_ts = value["timestamp"]
            elif op == "state":
                value = _sample(c, r)
            elif op == "close":
                conn.send(("ok", None))
                break
            else:
                raise ValueError(f"unknown request {op!r}")
            conn.send(("ok", value))
        except Exception as exc:
            try:
                conn.send(("err", f"{type(exc).__name__}: {exc}"))
            except OSError:
                break
    for iface in (c, r):
        if iface is not None:
            with contextlib.suppress(Exception):
                iface.disconnect()
    os._exit(0)  # skip ur_rtde's destructors at interpreter exit: they are what can crash


def start_worker() -> tuple[mp.Process, Any]:
    """A fresh worker process and the driver's end of its pipe."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=serve, args=(child,), daemon=True, name="gripforce-ur-rtde")
    proc.start()
    child.close()
    return proc, parent
