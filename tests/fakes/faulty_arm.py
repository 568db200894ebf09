"""A simulated arm that fails mid-pull: for tests of the runner's fault handling."""

from gripforce.rig.base import DeviceError, SafetyState
from gripforce.sim.devices import SimArm


class FaultyArm(SimArm):
    """Fails on the ``at_cycle``-th force-mode cycle of the ``trial``-th pull (0-based):
    ``kind = "drop"`` raises a lost connection, ``kind = "protective_stop"`` trips the safety."""

    def __init__(self, world, trial: int, at_cycle: int = 300, kind: str = "drop") -> None:
        super().__init__(world)
        self.fault_trial, self.at_cycle, self.kind = trial, at_cycle, kind
        self.pulls = -1
        self.cycles = 0
        self.force_mode_stopped_after_fault = False
        self.faulted = False

    def zero_ft_sensor(self) -> None:  # called once at the start of every pull
        super().zero_ft_sensor()
        self.pulls += 1
        self.cycles = 0

    def wait_cycle(self) -> float:
        if self.in_force_mode and self.pulls == self.fault_trial:
            self.cycles += 1
            if self.cycles == self.at_cycle:
                self.faulted = True
                if self.kind == "drop":
                    raise DeviceError("RTDE connection dropped")
                self._safety = SafetyState.PROTECTIVE_STOP
        return super().wait_cycle()

    def stop_force_mode(self) -> None:
        super().stop_force_mode()
        if self.faulted:
            self.force_mode_stopped_after_fault = True
