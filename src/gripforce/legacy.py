"""The one home of every migration of old names (as timm keeps ``register_model_deprecations``):
what runs and checkpoints recorded by earlier releases call by another name.

- ``fg_prior`` (a bool: correct the F_G line, or not) became ``prior`` (``none``, ``fg_line``,
  ``configuration``) in a model's arguments and a training config.
- A campaign's fingerprint (what a dataset resumes on) still hashes the fields that earlier
  campaigns had: ``grip.width_mm`` (always 30 mm; it decided nothing, and went when the
  simulated gripper came to close on the geometry), and no ``rig.part_files`` on a real rig
  that names none (the field came later), and no ``rig.sensor`` where it is the R1.5 (nor a
  sensor unit's DIGIT stream or Mini camera mode at their defaults, nor the simulated
  units' seed and count at theirs), so that datasets recorded before
  still resume.
- The simulated optics' ``frame_noise_sigma`` (white pixel noise, the only noise until the
  sensors' noise was fitted on real frames) is ``noise_white_sigma`` with no smooth noise.
- A dataset's ``sensor`` held the sensor's title (``GelSight R1.5``) for both jaws; it is now
  ``sensors``, one name per jaw.
- A simulated dataset's record of the simulator's constants (what a resume compares) holds no
  ``optics.units`` where the units have no spread, nor the twist's constants of ``pull`` at
  their defaults (those fields came later).
- A real rig's gripper was a WSG-50 named by ``rig.gripper_host`` and ``rig.gripper_port``; it is
  ``rig.gripper: {kind: wsg50, host, port}`` beside the Robotiq, and a campaign's fingerprint
  hashes a WSG-50 as those two fields, so that its datasets still resume.
- A campaign pulled along z alone before ``pull.directions`` came: its fingerprint hashes no
  ``pull`` where the directions are ``[z]``, nor a real arm's ``closing_axis`` or
  ``torque_noise_nm`` where it is not given, nor ``pull.twist`` where no direction is the twist,
  so that its datasets still resume.
- A run recorded before ``TrainConfig.pull`` came learned the z pull, and one recorded before
  ``TrainConfig.frame_norm`` normalised by the dataset's statistics: :data:`RUN_CONFIG_ADDED`
  gives the value a config field that a run's record lacks had then.
- ``report.json`` keyed its splits by their titles: :func:`gripforce.runs.results.read_report`
  reads those (it knows the titles).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = [
    "RUN_CONFIG_ADDED",
    "migrate_prior",
    "migrate_optics",
    "migrate_dataset_meta",
    "migrate_rig_gripper",
    "campaign_as_hashed",
    "sim_as_recorded",
    "TWIST_CONSTANTS",
]


RUN_CONFIG_ADDED: dict[str, Any] = {"pull": "z", "frame_norm": "dataset", "target": "capacity"}
"""Training-config fields added with a default other than None, and the value a run recorded
before each came had (what a resume compares its record with)."""


def migrate_prior(args: Mapping[str, Any]) -> dict[str, Any]:
    """``args`` (a model's arguments or a training config) with ``fg_prior`` read as ``prior``."""
    out = dict(args)
    if "fg_prior" in out:
        legacy = out.pop("fg_prior")
        out.setdefault("prior", "fg_line" if legacy else "none")
    return out


def migrate_optics(data: Mapping[str, Any]) -> dict[str, Any]:
    """The simulated optics' settings with ``frame_noise_sigma`` read as white noise alone."""
    out = dict(data)
    if "frame_noise_sigma" in out:
        out.setdefault("noise_white_sigma", out.pop("frame_noise_sigma"))
        out.setdefault("noise_smooth_sigma", 0.0)
    return out


def migrate_dataset_meta(data: Mapping[str, Any]) -> dict[str, Any]:
    """A dataset's metadata with the one ``sensor`` title read as both jaws' sensor name."""
    out = dict(data)
    if "sensor" in out:
        title = out.pop("sensor")
        name = _SENSOR_TITLES.get(title, title)  # another title fails validation, naming itself
        out.setdefault("sensors", {"left": name, "right": name})
    return out


_SENSOR_TITLES = {"GelSight R1.5": "gelsight_r15"}
"""The titles datasets stored before the sensor was a choice (there was one)."""


def migrate_rig_gripper(data: Mapping[str, Any]) -> dict[str, Any]:
    """A real rig's settings with ``gripper_host``/``gripper_port`` read as a WSG-50's ``gripper``."""
    out = dict(data)
    if "gripper_host" in out or "gripper_port" in out:
        if "gripper" in out:
            raise ValueError("rig: give gripper, or the older gripper_host and gripper_port, not both")
        out["gripper"] = {
            "kind": "wsg50",
            "host": out.pop("gripper_host", None),
            "port": out.pop("gripper_port", 1000),
        }
        if out["gripper"]["host"] is None:
            raise ValueError("rig.gripper_port: needs gripper_host too")
    return out


def campaign_as_hashed(data: dict[str, Any]) -> dict[str, Any]:
    """A campaign's JSON (``Campaign.model_dump(mode="json")``) as its fingerprint hashes it."""
    out = {**data, "grip": {**data["grip"], "width_mm": 30.0}, "rig": dict(data["rig"])}
    pull = out.get("pull")
    if isinstance(pull, dict) and "stream" in pull and pull["stream"] is None:  # as before streams came
        out["pull"] = pull = {k: v for k, v in pull.items() if k != "stream"}
    if isinstance(pull, dict) and "twist" not in pull.get("directions", []):  # as before the twist came
        out["pull"] = pull = {k: v for k, v in pull.items() if k != "twist"}
    if pull == {"directions": ["z"]}:  # the paper's pull alone, as before directions came
        out.pop("pull")
    elif (
        isinstance(pull, dict)
        and len(pull.get("directions", [])) > 1
        and any(data.get("sample", {}).values())
    ):
        # Since session 20, sample draws configurations and pulls each along every direction;
        # before, it drew from (configuration x direction). Such a campaign's plan changed, so its
        # fingerprint does: a dataset recorded the old way is refused on resume, never continued
        # into another plan.
        out["sample_draws"] = "configurations"
    arm = out["rig"].get("arm")
    if isinstance(arm, dict):  # fields that came later, at their "not given"
        gone = {k for k in ("closing_axis", "torque_noise_nm") if k in arm and arm[k] is None}
        if gone:
            out["rig"]["arm"] = {k: v for k, v in arm.items() if k not in gone}
    if out["rig"].get("kind") == "real" and not out["rig"].get("part_files"):
        out["rig"].pop("part_files", None)
    gripper = out["rig"].get("gripper")
    if isinstance(gripper, dict) and gripper.get("kind") == "wsg50":  # the only gripper before the choice
        del out["rig"]["gripper"]
        out["rig"]["gripper_host"], out["rig"]["gripper_port"] = gripper["host"], gripper["port"]
    if out["rig"].get("marker_gel") is False:  # no markers, as before the marker gel came
        out["rig"].pop("marker_gel")
    if out["rig"].get("sensor") == "gelsight_r15":  # the only sensor before the choice came
        out["rig"].pop("sensor")
    if out["rig"].get("unit_seed", 0) is None and out["rig"].get("sensor_units") == 1:  # one unit, as before
        out["rig"].pop("unit_seed")
        out["rig"].pop("sensor_units")
    for side in ("left_sensor", "right_sensor"):  # a DIGIT's stream settings came with the DIGIT
        unit = out["rig"].get(side)
        if isinstance(unit, dict) and (unit.get("stream"), unit.get("fps"), unit.get("raw_size")) == (
            "QVGA",
            None,
            None,
        ):
            out["rig"][side] = {k: v for k, v in unit.items() if k not in ("stream", "fps", "raw_size")}
    return out


TWIST_CONSTANTS = ("torque_noise_nm", "twist_gain_deg_per_s_per_nm", "twist_speed_limit_deg_s")
"""The simulated pull's constants that came with the twist: a dataset records none of them where
all are at their defaults (``sim_as_recorded``), as before they came."""


def sim_as_recorded(
    dump: dict[str, Any], no_spread: dict[str, Any], pull_defaults: dict[str, Any]
) -> dict[str, Any]:
    """The simulator's constants (``SimConfig.model_dump(mode="json")``) as a dataset records
    them: without ``optics.units`` where it is ``no_spread`` (the default), and without the
    twist's constants (:data:`TWIST_CONSTANTS`) where they are those of ``pull_defaults``."""
    out = dict(dump)
    optics = out.get("optics", {})
    if optics.get("units") == no_spread:
        out["optics"] = {k: v for k, v in optics.items() if k != "units"}
    pull = out.get("pull", {})
    if all(pull.get(k) == pull_defaults[k] for k in TWIST_CONSTANTS):
        out["pull"] = {k: v for k, v in pull.items() if k not in TWIST_CONSTANTS}
    return out
