"""The pull: a UR5e in force mode pulling a gripped, fixed part along z.

UR force mode is a compliant velocity controller. Each control cycle (dt = 1 / rate):

    v_cmd = clip(K (F_des(t - t_d) - F_meas), -v_max, v_max)       admittance with delay t_d  (6)
    v    += (v_cmd - v) dt / tau                                   the arm's lag               (7)
    z    += v dt

The arm holds the part through both gels. While the part sticks, the tangential force follows
Mindlin's partial-slip load curve (Mindlin, 1949; Johnson 1985, eq. 7.40): stiff at first,
softening as the force nears the slip force F_s,

    F = F_s (1 - (1 - z / z_s)^(3/2)),   z_s = 3 F_s / (2 k_t)                                  (8)

with k_t the initial shear stiffness of both pads: a gel layer of shear modulus G and thickness h
sheared over the contact areas A_j, k_t = G (A_left + A_right) / h (a thin layer in simple
shear). z_s is the stick travel: where it exceeds the pull's dz, the pull stops before gross
slip, at F_s (1 - (1 - dz / z_s)^(3/2)) (see ``stick_travel_mm``). At z = z_s the part slips: the force drops
to kinetic friction, rising a little with speed,

    F = r_k F_s + c_v max(v, 0)                                                                  (9)

and the arm runs away under the growing F_des error until the displacement limit stops it.
The F/T reading carries the UR5e sensor's noise: F_meas = F + n, n an AR(1) Gaussian process
of std sigma (about +-4 N peak at sigma = 1.3 N) and correlation time tau_n.

The lag and delay make F_z trail each step of F_des and ring, as the paper's figure
"Determination of the maximum pull force" shows; the label rule's epsilon exists for them.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from gripforce.sim.config import PullConfig

__all__ = ["PullPhysics", "stick_travel_mm"]


def stick_travel_mm(slip_force_n: float, shear_stiffness_n_per_mm: float) -> float:
    """z_s of eq. (8): how far the pads shear before the part slips, mm."""
    return 1.5 * slip_force_n / shear_stiffness_n_per_mm


class PullPhysics:
    """Steps eqs. (6)-(9) one control cycle at a time (plain floats: this runs 500 times per
    simulated second of every trial)."""

    def __init__(
        self,
        slip_force_n: float,
        kinetic_ratio: float,
        shear_stiffness_n_per_mm: float,
        cfg: PullConfig,
        rng: np.random.Generator,
    ) -> None:
        self.cfg = cfg
        self.k_t = float(shear_stiffness_n_per_mm)
        self.dt = 1.0 / cfg.rate_hz
        self.slip_force_n = float(slip_force_n)
        self.kinetic_n = float(kinetic_ratio * slip_force_n)
        self.z_slip = stick_travel_mm(self.slip_force_n, self.k_t)
        self._rng = rng
        self._delay: deque[float] = deque([0.0] * max(1, round(cfg.delay_s * cfg.rate_hz)))
        self._a = math.exp(-self.dt / cfg.noise_corr_s) if cfg.noise_corr_s > 0 else 0.0
        self._innov = cfg.noise_n * math.sqrt(1.0 - self._a**2)
        self._noise = 0.0
        self._noise_block = iter(())
        self.v = 0.0
        self.z = 0.0
        self.force = 0.0
        self.slipped = False
        self.measured = 0.0

    def _standard_normal(self) -> float:
        try:
            return next(self._noise_block)
        except StopIteration:
            self._noise_block = iter(self._rng.standard_normal(4096).tolist())
            return next(self._noise_block)

    def step(self, f_des: float) -> tuple[float, float]:
        """Advance one cycle with commanded force ``f_des`` (N); returns the measured force (N)
        and displacement z (mm) at the end of the cycle."""
        cfg = self.cfg
        self._delay.append(f_des)
        f_cmd = self._delay.popleft()
        v_cmd = cfg.gain_mm_per_s_per_n * (f_cmd - self.measured)
        v_cmd = max(-cfg.speed_limit_mm_s, min(cfg.speed_limit_mm_s, v_cmd))
        self.v += (v_cmd - self.v) * self.dt / cfg.actuator_lag_s
        self.z += self.v * self.dt
        if not self.slipped:
            if self.z >= self.z_slip:
                self.slipped = True
            else:
                s = max(0.0, 1.0 - self.z / self.z_slip)
                self.force = self.slip_force_n * (1.0 - s**1.5) if self.z > 0 else self.k_t * self.z
        if self.slipped:
            self.force = self.kinetic_n + cfg.velocity_strengthening_n_s_per_mm * max(self.v, 0.0)
        self._noise = self._a * self._noise + self._innov * self._standard_normal()
        self.measured = self.force + self._noise
        return self.measured, self.z
