"""Every constant of the simulated rig, in one config (sources in docs/simulator.md)."""

from __future__ import annotations

from pydantic import Field

from gripforce.config import ConfigModel, StrictBool, positive, within

__all__ = ["GelConfig", "SlipConfig", "PullConfig", "OpticsConfig", "SimConfig"]


class GelConfig(ConfigModel):
    """The gel pad's normal contact (contact.py)."""

    stiffness_n_per_mm3: positive() = Field(1.0, description="Winkler foundation modulus k: pressure per mm of penetration.")
    physics_grid: tuple[positive(int), positive(int)] = Field((320, 240), description="Cells (w, h) the contact is solved on.")
    min_contact_mm2: positive() = Field(2.0, description="Smaller contacts are a missed grip.")
    max_indentation_mm: positive() = Field(2.5, description="Deeper penetration would bottom out the gel: a missed grip.")


class SlipConfig(ConfigModel):
    """The tangential capacity of a jaw (slip.py)."""

    edge_length_mm: within(0, 2) = Field(0.08, description="l_e: resistance of edges across the pull, per unit of pressure jump.")
    cut_penalty: within(0, 1) = Field(0.35, description="kappa: capacity lost when the whole patch rim lies on a part's or the pad's edge.")


class PullConfig(ConfigModel):
    """The UR5e in force mode pulling against the gripped, fixed part (pull.py)."""

    rate_hz: positive() = Field(500.0, description="Control and logging rate (UR5e RTDE: 500 Hz).")
    shear_stiffness_n_per_mm: positive() = Field(40.0, description="Tangential stiffness of both gel pads together while stuck.")
    gain_mm_per_s_per_n: positive() = Field(0.5, description="Force-mode admittance: commanded speed per N of force error.")
    actuator_lag_s: positive() = Field(0.035, description="Time constant of the arm following the commanded speed.")
    delay_s: within(0, 0.5) = Field(0.024, description="Reaction delay of the force controller (12 cycles at 500 Hz).")
    speed_limit_mm_s: positive() = Field(50.0, description="Force mode's speed limit along z.")
    noise_n: within(0, 10) = Field(1.3, description="Std of the F/T sensor noise (about +-4 N peak, as the paper quotes for the UR5e).")
    noise_corr_s: within(0, 1) = Field(0.004, description="Correlation time of the sensor noise.")
    velocity_strengthening_n_s_per_mm: within(0, 5) = Field(0.2, description="Kinetic friction's growth with sliding speed.")


class OpticsConfig(ConfigModel):
    """Rendering with taxim (render.py)."""

    shadow: StrictBool = Field(False, description="Render taxim's shadows (slower; about 3x on CPU).")
    jaw_offset_sigma: within(0, 0.2) = Field(0.02, description="Std of each jaw's fixed RGB offset of the background (0..1 scale).")
    frame_noise_sigma: within(0, 0.1) = Field(0.008, description="Std of per-frame pixel noise (0..1 scale).")
    backend: str = Field("jax", description="taxim backend: jax (CPU or GPU) or torch.")


class SimConfig(ConfigModel):
    """The simulated rig."""

    gel: GelConfig = Field(default_factory=GelConfig)
    slip: SlipConfig = Field(default_factory=SlipConfig)
    pull: PullConfig = Field(default_factory=PullConfig)
    optics: OpticsConfig = Field(default_factory=OpticsConfig)
