"""The UR5e through the unmodified ``ur_rtde`` (pinned 1.6.5, extra ``robot``).

Two RTDE connections: ``RTDEReceiveInterface`` streams the TCP pose, the TCP wrench, the robot
and safety modes at 500 Hz; ``RTDEControlInterface`` uploads ur_rtde's control script and
sends commands through its registers. Frames (docs/rig.md, "Arm frames"):

- each (part, surface) has a taught *reference TCP pose*: the TCP at the pad centre, tool z along
  the approach (UR convention), for the grip (y, z, theta) = (0, 0, 0);
- a grip (y, z, theta) is that pose moved by (0, -y, -z) mm in its own frame and turned by theta
  about its x (the jaws' closing axis); the pull is along -tool z, off the part;
- force mode's task frame is the TCP at the start of the pull turned by 180 deg about x, so its
  +z is the pull: the wrench [0, 0, F, 0, 0, 0] pulls with F newtons. A pull along another
  direction of the contact plane (``ForceModeLimits.tilt_deg``) turns that frame about the jaws'
  closing axis (tool x, its sign ``rig.arm.closing_axis``), so its +z is the pull again. A
  twist (``ForceModeLimits.twist``) is compliant about that frame's x, with its +x the gripper
  frame's (the closing axis's sign again): the wrench [0, 0, 0, M, 0, 0] twists with M N m.

``actual_TCP_force`` is the external wrench on the tool in base coordinates: this driver reports
the force the arm applies, in the task frame (``tcp_wrench()[2]`` = F_z, positive pulling off).

ur_rtde runs in a worker process of its own (``rig/ur_worker.py`` says why). Safety: the RTDE
watchdog is armed for every pull (the control script stops, ending force mode,
if this process stops sending within ``1 / watchdog_hz``); once a pull ends the script is stopped
and uploaded again before the next motion, since the watchdog cannot be disarmed. A protective
stop is read every cycle; every exit path stops force mode.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from gripforce.errors import MissingPackageError
from gripforce.rig.base import (
    Device,
    DeviceError,
    DeviceTimeout,
    ForceModeLimits,
    GripPoseCommand,
    NotConnectedError,
    SafetyState,
)
from gripforce.rig.config_arm import UR5eConfig

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

__all__ = ["UR5e", "grip_tcp_pose", "pose_mul", "probe_arm", "dashboard", "dashboard_stop"]

Pose = tuple[float, float, float, float, float, float]

# RTDE safety_status_bits (RTDE guide).
_BIT_PROTECTIVE = 1 << 2
_BITS_EMERGENCY = (1 << 5) | (1 << 6) | (1 << 7)
_BITS_FAULT = (
    (1 << 4) | (1 << 8) | (1 << 9) | (1 << 10)
)  # safeguard stop, violation, fault, stopped by safety
_ROBOT_MODE_RUNNING = 7

# The gripper frame's axes (x along the closing axis, y, z the pull along -tool z; right-handed) in
# tool coordinates, for either sign of its x along tool x: the columns of its rotation.
_GRIPPER_AXES = {
    "+x": ((1, 0, 0), (0, -1, 0), (0, 0, -1)),  # the half turn about x: the paper's pull frame
    "-x": ((-1, 0, 0), (0, 1, 0), (0, 0, -1)),  # a half turn about y
}


def _rotation(rotvec: Sequence[float]) -> Rotation:
    # scipy is imported here, not at module level: campaigns load this module, and most never move an arm
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(rotvec)


def pose_mul(a: Sequence[float], b: Sequence[float]) -> Pose:
    """The pose a * b (b expressed in a's frame), both [x, y, z, rx, ry, rz] with rotation vectors."""
    ra, rb = _rotation(a[3:6]), _rotation(b[3:6])
    p = np.asarray(a[:3]) + ra.apply(b[:3])
    return (*map(float, p), *map(float, (ra * rb).as_rotvec()))


def grip_tcp_pose(reference: Sequence[float], y_mm: float, z_mm: float, theta_deg: float) -> Pose:
    """The TCP pose of the grip (y, z, theta) on a surface whose (0, 0, 0) grip has ``reference``."""
    offset = (0.0, -y_mm / 1000.0, -z_mm / 1000.0, math.radians(theta_deg), 0.0, 0.0)
    return pose_mul(reference, offset)


def _check_ur_rtde() -> None:
    import importlib.util

    # found, not imported: ur_rtde's native library loads in the worker alone
    if importlib.util.find_spec("rtde_control") is None:
        raise MissingPackageError("the UR5e driver needs ur_rtde: pip install -e '.[robot]' (ur-rtde==1.6.5)")


class UR5e(Device):
    """A UR5e (an :class:`~gripforce.rig.base.Arm`); a context manager.

    ur_rtde runs in a worker process (``rig/ur_worker.py``); each control cycle is one request
    that waits out the period and returns a fresh sample (pose, wrench, modes), which
    :meth:`tcp_wrench`, :meth:`tcp_z_mm` and :meth:`safety` then read.
    """

    def __init__(self, config: UR5eConfig) -> None:
        self.config = config
        self.period_s = 1.0 / config.frequency_hz
        self._proc = None
        self._pipe = None
        self._sample: dict | None = None
        self._sample_fresh = False
        self._task_frame: Pose | None = None
        self._task_rotation: Rotation | None = None
        self._wrench_of: tuple[Any, Rotation, np.ndarray] | None = None
        """The last sample's wrench in the pull's frame, with the sample and the frame it is of."""
        self._pull_start: Pose | None = None  # the TCP when the pull's frame was fixed
        self._task_tilt_deg = 0.0
        self._task_twist = False
        self._in_force_mode = False
        self._watchdog_armed = False
        self._lost = False  # the link broke: nothing more is sent over it; a rerun connects afresh
        self.fault_detail = ""
        """Why :meth:`safety` last reported something other than NORMAL."""

    # -- the worker -----------------------------------------------------------------------
    def _request(self, *req: object, timeout_s: float = 5.0):
        if self._pipe is None:
            raise NotConnectedError(f"UR5e at {self.config.host}: not connected")
        if self._lost:
            raise DeviceError(
                f"UR5e at {self.config.host}: the RTDE connection was lost; check the network and rerun"
            )
        what = str(req[2] if req[0] == "call" else req[0])
        try:
            self._pipe.send(req)
            if not self._pipe.poll(timeout_s):
                self._lost = True
                raise DeviceTimeout(f"UR5e at {self.config.host}: no answer to {what} within {timeout_s:g} s")
            status, value = self._pipe.recv()
        except (EOFError, OSError):
            self._lost = True
            raise DeviceError(
                f"UR5e at {self.config.host}: the ur_rtde worker ended (the RTDE link broke)"
            ) from None
        if status != "ok":
            raise DeviceError(f"UR5e at {self.config.host}: {what}: {value}")
        return value

    def _call(self, method: str, *args: object, which: str = "c", timeout_s: float = 5.0):
        return self._request("call", which, method, list(args), timeout_s=timeout_s)

    def _state(self) -> dict:
        self._sample = self._request("state")
        if not self._sample["linked"]:
            self._lost = True
        return self._sample

    # -- connection -----------------------------------------------------------------------
    def connect(self) -> None:
        try:
            self._open_worker(control=True)
        except DeviceError:
            self.close()
            raise
        self._wait_for_script()

    def _open_worker(self, control: bool) -> None:
        """Start the worker and connect it: the data connection, and with ``control`` the control
        interface (which uploads the script)."""
        _check_ur_rtde()
        from gripforce.rig.ur_worker import start_worker

        self._proc, self._pipe = start_worker()
        try:
            self._sample = self._request(
                "connect",
                self.config.host,
                self.config.frequency_hz,
                control,
                timeout_s=30.0 + self.config.script_timeout_s,
            )
        except DeviceError as exc:
            raise DeviceError(f"cannot connect over RTDE: {exc}") from exc

    def _end_worker(self) -> None:
        if not self._lost:
            with contextlib.suppress(DeviceError):  # closing goes on whatever happened
                self._request("close")
        self._pipe.close()
        self._proc.join(timeout=0.0 if self._lost else 5.0)  # a worker of a broken link may hang in ur_rtde
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(timeout=5)
        self._pipe = self._proc = None

    def close(self) -> None:
        if self._pipe is None:
            return
        self.stop_force_mode()
        if not self._lost:
            try:
                if self._state()["program_running"]:
                    self._call("stopScript")
            except DeviceError:
                pass  # closing goes on whatever happened
        self._end_worker()

    def _wait_for_script(self) -> None:
        deadline = time.monotonic() + self.config.script_timeout_s
        if not self._state()["program_running"]:
            self._check_safe("cannot start the control script")
            self._call("reuploadScript", timeout_s=self.config.script_timeout_s)
        while not self._state()["program_running"]:
            if time.monotonic() > deadline:
                raise DeviceTimeout(
                    f"UR5e at {self.config.host}: the control script did not start within "
                    f"{self.config.script_timeout_s:g} s"
                )
            time.sleep(0.01)
        self._watchdog_armed = False

    def _check_safe(self, doing: str) -> None:
        state = self.safety()
        if state is not SafetyState.NORMAL:
            raise DeviceError(f"UR5e at {self.config.host}: {doing}: {state.value} ({self.fault_detail})")

    # -- motion ---------------------------------------------------------------------------
    def _move(self, pose: Sequence[float], speed_mm_s: float | None = None) -> None:
        """A straight tool move (moveL) at ``speed_mm_s``, or with None a joint-space move
        (moveJ_IK) at the joint speed: the free move, which a straight line might take through
        a singularity or a joint limit."""
        if not self._state()["program_running"]:
            self._wait_for_script()
        self._check_safe("refusing to move")
        if speed_mm_s is None:
            cfg = self.config
            ok = self._call(
                "moveJ_IK",
                list(pose),
                math.radians(cfg.joint_speed_deg_s),
                math.radians(cfg.joint_acceleration_deg_s2),
                timeout_s=120.0,
            )
        else:
            here = np.asarray(self._sample["pose"][:3])
            duration = float(np.linalg.norm(np.asarray(pose[:3]) - here)) * 1000.0 / speed_mm_s
            ok = self._call(
                "moveL",
                list(pose),
                speed_mm_s / 1000.0,
                self.config.acceleration_mm_s2 / 1000.0,
                timeout_s=2.0 * duration + 10.0,
            )
        if not ok:
            self.safety()
            raise DeviceError(
                f"UR5e at {self.config.host}: {'moveJ' if speed_mm_s is None else 'moveL'} to {_fmt(pose)} "
                f"did not complete ({self.fault_detail or 'refused by the controller'})"
            )

    def move_to(self, pose: GripPoseCommand) -> None:
        try:
            reference = self.config.surfaces[pose.part][pose.face]
        except KeyError:
            raise DeviceError(
                f"UR5e: no reference pose taught for {pose.part}/{pose.face} (campaign rig.arm.surfaces)"
            ) from None
        target = grip_tcp_pose(reference, pose.y_mm, pose.z_mm, pose.theta_deg)
        approach = pose_mul(target, (0.0, 0.0, -self.config.approach_mm / 1000.0, 0.0, 0.0, 0.0))
        self._move(approach)  # joint space: from wherever the last trial left the arm
        self._move(target, self.config.approach_speed_mm_s)

    def retreat(self) -> None:
        self.stop_force_mode()
        here = self._state()["pose"]
        self._move(
            pose_mul(here, (0.0, 0.0, -self.config.retreat_mm / 1000.0, 0.0, 0.0, 0.0)),
            self.config.move_speed_mm_s,
        )

    # -- the pull -------------------------------------------------------------------------
    def zero_ft_sensor(self) -> None:
        """Zero the F/T sensor and fix the pull's frame at the current TCP; arms the watchdog."""
        if not self._state()["program_running"]:
            self._wait_for_script()
        self._check_safe("refusing to start a pull")
        if not self._call("zeroFtSensor"):
            raise DeviceError(f"UR5e at {self.config.host}: zeroing the force/torque sensor failed")
        self._pull_start = tuple(self._state()["pose"])
        self._set_task_frame(0.0)
        if not self._call("setWatchdog", self.config.watchdog_hz):
            raise DeviceError(f"UR5e at {self.config.host}: arming the RTDE watchdog failed")
        self._watchdog_armed = True

    def _set_task_frame(self, tilt_deg: float, twist: bool = False) -> None:
        """The pull's frame at the pull's start, turned by ``tilt_deg`` about the closing axis;
        at 0 the paper's frame (the half turn about x), whatever the closing axis, unless it is a
        twist's, whose x must be the gripper frame's +x. Computed once per pull, not per cycle."""
        from scipy.spatial.transform import Rotation

        axis = "+x" if tilt_deg == 0.0 and not twist else self.config.closing_axis
        axes = np.array(_GRIPPER_AXES[axis], dtype=float).T  # columns: the frame's x, y, z in tool axes
        turn = Rotation.from_matrix(axes) * Rotation.from_euler("x", tilt_deg, degrees=True)
        self._task_frame = pose_mul(self._pull_start, (0.0, 0.0, 0.0, *turn.as_rotvec()))
        self._task_rotation = _rotation(self._task_frame[3:])
        self._task_tilt_deg, self._task_twist = tilt_deg, twist

    def force_mode(self, wrench: Sequence[float], limits: ForceModeLimits) -> None:
        if self._task_frame is None or self._pull_start is None:
            raise DeviceError("UR5e: force mode before zero_ft_sensor() fixed the pull's frame")
        if (limits.tilt_deg, limits.twist) != (self._task_tilt_deg, self._task_twist):
            if self.config.closing_axis is None:
                # the closing axis depends on how the gripper is mounted: a frame turned about the
                # wrong axis would twist the part out of the jaws
                what = "a twist" if limits.twist else f"a pull turned by {limits.tilt_deg:g} degrees"
                raise DeviceError(
                    f"UR5e: {what} about the closing axis needs "
                    "rig.arm.closing_axis (which way along tool x the gripper frame's x points; docs/rig.md, "
                    "'Pulls along other directions')"
                )
            if self._in_force_mode:
                raise DeviceError("UR5e: the pull's direction cannot change while force mode runs")
            self._set_task_frame(limits.tilt_deg, limits.twist)
        dev = limits.deviation_mm / 1000.0
        # limits: the compliant axis (z, or rx for a twist) gets its speed, the others their allowed
        # deviation (m, rad)
        if limits.twist:
            selection = [0, 0, 0, 1, 0, 0]
            bounds = [dev, dev, dev, math.radians(limits.speed_deg_s), 0.17, 0.17]
        else:
            selection = [0, 0, 1, 0, 0, 0]
            bounds = [dev, dev, limits.speed_mm_s / 1000.0, 0.17, 0.17, 0.17]
        ok = self._call("forceMode", list(self._task_frame), selection, [float(w) for w in wrench], 2, bounds)
        self._in_force_mode = True
        if not ok:
            self.safety()
            raise DeviceError(
                f"UR5e at {self.config.host}: force mode refused "
                f"({self.fault_detail or 'script not running'})"
            )

    def stop_force_mode(self) -> None:
        """Leave force mode; never raises. With the RTDE link in doubt, the dashboard server's
        ``stop`` ends the control script (and so force mode) over its own connection."""
        if self._pipe is None or not (self._in_force_mode or self._watchdog_armed):
            return
        ended = False
        try:
            running = self._state()["program_running"] and not self._lost
            if running and self._in_force_mode and not self._call("forceModeStop"):
                raise DeviceError("forceModeStop failed")
            if running and self._watchdog_armed:
                self._call(
                    "stopScript"
                )  # the watchdog cannot be disarmed: the next motion uploads the script again
            ended = True
        except DeviceError:
            pass
        if not ended:
            dashboard_stop(self.config.host)
        self._in_force_mode = self._watchdog_armed = False

    def wait_cycle(self) -> float:
        """Wait out the control period, then for a data package newer than the last one (so that
        every logged sample is a new measurement); returns the controller's clock."""
        sample = self._request("cycle", self.config.stale_after_s, timeout_s=self.config.stale_after_s + 1.0)
        self._sample, self._sample_fresh = sample, True
        if not sample["linked"] or not sample["fresh"]:
            self._lost = True
            raise DeviceTimeout(
                f"UR5e at {self.config.host}: no new RTDE data for {self.config.stale_after_s:g} s "
                f"({'connection lost' if not sample['linked'] else 'stream stalled'})"
            )
        return sample["timestamp"]

    def _task(self) -> Rotation:
        if self._task_frame is None or self._sample is None:
            raise DeviceError("UR5e: no pull frame: call zero_ft_sensor() first")
        return self._task_rotation

    def tcp_wrench(self) -> np.ndarray:
        rot = self._task()
        if self._wrench_of is not None and self._wrench_of[0] is self._sample and self._wrench_of[1] is rot:
            return self._wrench_of[2].copy()  # a pull reads the force and the closing torque of one sample
        external = np.asarray(self._sample["force"], dtype=float)
        inv = rot.inv()
        wrench = -np.concatenate([inv.apply(external[:3]), inv.apply(external[3:])])
        self._wrench_of = (self._sample, rot, wrench)
        return wrench.copy()

    def closing_torque_nm(self) -> float | None:
        m_x = float(self.tcp_wrench()[3])
        if self._task_tilt_deg != 0.0 or self._task_twist:
            return m_x  # that frame's x is the gripper frame's, by rig.arm.closing_axis
        # the paper's frame has tool x as its x, whichever way the gripper is mounted on it
        sign = {"+x": 1.0, "-x": -1.0}.get(self.config.closing_axis or "")
        return None if sign is None else sign * m_x

    def tcp_z_mm(self) -> float:
        pull = self._task().apply([0.0, 0.0, 1.0])
        here = np.asarray(self._sample["pose"][:3])
        return float((here - np.asarray(self._task_frame[:3])) @ pull * 1000.0)

    def tcp_turn_deg(self) -> float:
        axis = self._task().apply([1.0, 0.0, 0.0])
        turned = _rotation(self._sample["pose"][3:]) * _rotation(self._pull_start[3:]).inv()  # base frame
        return float(np.degrees(turned.as_rotvec() @ axis))

    def safety(self) -> SafetyState:
        if not self._sample_fresh:
            try:
                self._state()
            except DeviceError:
                self._lost = True
        self._sample_fresh = False
        s = self._sample
        state, self.fault_detail = _safety_of(s, self._lost, self._in_force_mode)
        return state


def _safety_of(s: dict | None, lost: bool, in_force_mode: bool) -> tuple[SafetyState, str]:
    if s is None or lost or not s["linked"]:
        return SafetyState.FAULT, "RTDE connection lost"
    bits, mode = s["safety_bits"], s["robot_mode"]
    if bits & _BIT_PROTECTIVE:
        return (
            SafetyState.PROTECTIVE_STOP,
            "protective stop: clear it on the pendant (or dashboard 'unlock protective stop')",
        )
    if bits & _BITS_EMERGENCY:
        return SafetyState.EMERGENCY_STOP, "emergency stop"
    if bits & _BITS_FAULT:
        return SafetyState.FAULT, f"safety status bits {bits:#x}"
    if mode != _ROBOT_MODE_RUNNING:
        return SafetyState.FAULT, f"robot mode {mode}, not RUNNING (7)"
    if in_force_mode and s["program_running"] is False:
        return SafetyState.FAULT, "the control script stopped during force mode"
    return SafetyState.NORMAL, ""


def dashboard(host: str, commands: Sequence[str], timeout_s: float = 2.0) -> list[str]:
    """Send text commands to the dashboard server (port 29999) and return its one-line replies.
    Plain sockets: it must work when ur_rtde cannot. Raises DeviceError if it cannot connect."""
    import socket

    try:
        with socket.create_connection((host, 29999), timeout=timeout_s) as s:
            f = s.makefile("rwb")
            f.readline()  # "Connected: Universal Robots Dashboard Server"
            replies = []
            for cmd in commands:
                f.write(cmd.encode() + b"\n")
                f.flush()
                replies.append(f.readline().decode(errors="replace").strip())
            return replies
    except OSError as exc:
        raise DeviceError(f"UR5e at {host}: dashboard server (29999): {exc}") from exc


def dashboard_stop(host: str) -> bool:
    """Stop the running program over the dashboard server: what ends force mode when the RTDE
    link is gone. False if the server cannot be reached (the watchdog still ends the script
    within 1 / watchdog_hz once commands stop arriving)."""
    try:
        return dashboard(host, ["stop"])[0].lower().startswith("stopped")
    except DeviceError:
        return False


def probe_arm(config: UR5eConfig) -> str:
    """What ``rig check`` reports of the arm: modes, TCP pose and wrench. Reads only: it opens the
    RTDE data connection alone, uploads no script and moves nothing."""
    arm = UR5e(config)
    try:
        arm._open_worker(control=False)
        s = arm._sample
        state, detail = _safety_of(s, False, False)
        detail = f" ({detail})" if detail else ""
        version, remote = dashboard(config.host, ["PolyscopeVersion", "is in remote control"])
        if remote.lower() == "false":
            raise DeviceError(
                f"UR5e at {config.host}: not in remote control ({version}): switch the pendant to "
                "Remote (Settings > System > Remote Control) so that ur_rtde may upload its script"
            )
        if state is not SafetyState.NORMAL:
            raise DeviceError(f"UR5e at {config.host}: safety {state.value}{detail}")
        return (
            f"safety {state.value}{detail}, robot mode {s['robot_mode']}, TCP {_fmt(s['pose'])}, "
            f"F/T force [{', '.join(f'{v:.1f}' for v in s['force'][:3])}] N; {version}, remote control "
            f"{remote}"
        )
    finally:
        if arm._pipe is not None:
            arm._end_worker()


def _fmt(pose: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in pose) + "]"
