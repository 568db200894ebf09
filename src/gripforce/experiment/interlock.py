"""The motion interlock: the arm moves only while the gripper is known to be open.

On the real rig the part is fixed to the board. An arm that moves while the jaws still clamp it
drags the part by position control, past the pull's force cap and every abort limit of
:class:`~gripforce.experiment.pull.SafetyGuard`. So every motion of the campaign (the move to a
grip pose, the retreat) goes through :class:`Interlock`, which allows it only after the gripper
has been told to open *and* has read back open (IDLE, wider than the part). Anything else (a
refused RELEASE, a link lost at RELEASE, a state that cannot be read, force mode that cannot be
ended) is :class:`ClampedError`: the campaign ends at once, whatever ``on_fault`` says, with
nothing moving. docs/rig.md, "Safe state", has the whole table.
"""

from __future__ import annotations

from gripforce.errors import GripforceError
from gripforce.rig.base import Arm, Gripper, GripperState, GripPoseCommand

__all__ = ["ClampedError", "Interlock", "OPEN_STATES"]

OPEN_STATES = frozenset({"IDLE"})
"""GRIPSTATE values that mean open jaws with nothing held (what RELEASE, HOME and MOVE end in)."""

OPERATOR = (
    "nothing will move: open the gripper by hand (a WSG-50's web interface or jog buttons; a Robotiq's "
    "URCap toolbar on the pendant, or Robotiq User Interface), make sure the arm is clear of the part, then "
    "rerun the same command to resume"
)


class ClampedError(GripforceError):
    """The part may still be clamped, or the gripper's state is unknown: no motion is allowed."""

    def __init__(self, why: str) -> None:
        super().__init__(f"{why}; the gripper may still hold the part, so {OPERATOR}")
        self.why = why


class Interlock:
    """Gates the arm's motions on the gripper's confirmed-open state."""

    def __init__(
        self, arm: Arm, gripper: Gripper, opening_mm: float = 110.0, speed_mm_s: float = 50.0
    ) -> None:
        self.arm, self.gripper = arm, gripper
        self.opening_mm, self.speed_mm_s = opening_mm, speed_mm_s
        self.open = False
        """True only between a confirmed opening and the next grip (or a fault)."""

    def confirm_open(self, after: str, part_width_mm: float | None = None) -> GripperState:
        """Read the gripper back; open means an open state and, where the part's width is known,
        jaws wider than it. Raises ClampedError otherwise."""
        self.open = False
        return self._check_open(self._read(after), after, part_width_mm)

    def _read(self, after: str) -> GripperState:
        try:
            return self.gripper.state()
        except GripforceError as exc:
            raise ClampedError(f"after {after} the gripper's state cannot be read ({exc})") from None

    def _check_open(self, state: GripperState, after: str, part_width_mm: float | None) -> GripperState:
        if state.state not in OPEN_STATES:
            raise ClampedError(
                f"after {after} the gripper reads {state.state} (opening {state.width_mm:.1f} mm), not open"
            )
        if part_width_mm is not None and state.width_mm <= part_width_mm:
            raise ClampedError(
                f"after {after} the jaws are {state.width_mm:.1f} mm apart, not wider than the part "
                f"({part_width_mm:.1f} mm)"
            )
        self.open = True
        return state

    def release(self, part_width_mm: float | None = None) -> None:
        """Open the jaws off the part and confirm it; jaws that read open but no wider than the
        part (RELEASE backs off a few mm from where they stopped) are opened to the campaign's
        opening first."""
        self.open = False
        try:
            self.gripper.release()
        except GripforceError as exc:
            raise ClampedError(f"RELEASE failed ({exc})") from None
        state = self._read("RELEASE")
        if state.state in OPEN_STATES and part_width_mm is not None and state.width_mm <= part_width_mm:
            try:
                self.gripper.open_to(self.opening_mm, self.speed_mm_s)
            except GripforceError as exc:
                raise ClampedError(
                    f"opening the jaws to {self.opening_mm:g} mm after RELEASE failed ({exc})"
                ) from None
            state = self._read("RELEASE")
        self._check_open(state, "RELEASE", part_width_mm)

    def recover(self) -> str | None:
        """Clear a fast stop left by a dead client, home, and confirm the jaws open; the arm
        must be still (the caller checks that first)."""
        self.open = False
        try:
            found = self.gripper.recover()
        except GripforceError as exc:
            raise ClampedError(f"the gripper could not be recovered and homed ({exc})") from None
        self.confirm_open("HOME")
        return found

    def grip(self, force_n: float, width_mm: float | None, speed_mm_s: float) -> GripperState:
        """Close on the part; from here on nothing moves until :meth:`release` confirms."""
        self.open = False
        return self.gripper.grip(force_n, width_mm, speed_mm_s)

    def open_to(self, width_mm: float, speed_mm_s: float) -> None:
        """Position the open jaws (for the next approach); only while open."""
        self._require_open(f"opening the jaws to {width_mm:g} mm")
        self.gripper.open_to(width_mm, speed_mm_s)

    def move_to(self, pose: GripPoseCommand) -> None:
        self._require_open(f"moving to {pose.part}/{pose.face}")
        self.arm.move_to(pose)

    def retreat(self) -> None:
        self._require_open("retreating")
        self.arm.retreat()

    def _require_open(self, doing: str) -> None:
        if not self.open:
            raise ClampedError(f"refused {doing}: the gripper has not been confirmed open")
