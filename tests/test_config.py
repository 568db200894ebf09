from pathlib import Path

import pytest
from pydantic import Field

from gripforce.config import ConfigModel, dump_config, load_config, within
from gripforce.errors import ConfigError


class Grip(ConfigModel):
    forces_n: list[within(20, 60)] = Field(default_factory=lambda: [20.0, 25.0])
    theta_deg: within(-90, 90) = 0.0


class Campaign(ConfigModel):
    name: str
    grip: Grip = Field(default_factory=Grip)
    repeats: int = 1


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "campaign.yaml"
    path.write_text(text)
    return path


def test_loads_and_round_trips(tmp_path):
    cfg = load_config(Campaign, write(tmp_path, "name: quick\ngrip:\n  forces_n: [20, 40]\n"))
    assert cfg.grip.forces_n == [20.0, 40.0]
    back = load_config(Campaign, dump_config(cfg, tmp_path / "again.yaml"))
    assert back == cfg


def test_out_of_range_names_file_field_value_rule_and_line(tmp_path):
    path = write(tmp_path, "name: q\ngrip:\n  forces_n:\n    - 20\n    - 30\n    - 40\n    - 75\n")
    with pytest.raises(ConfigError) as exc:
        load_config(Campaign, path)
    assert str(exc.value) == "campaign.yaml: grip.forces_n[3] = 75: must be within 20..60 (line 7)"


def test_every_problem_in_one_error(tmp_path):
    path = write(tmp_path, "grip:\n  theta_deg: 100\n  forcs_n: [20]\nrepeats: many\n")
    with pytest.raises(ConfigError) as exc:
        load_config(Campaign, path)
    lines = str(exc.value).splitlines()
    assert "campaign.yaml: name: required field is missing (line 1)" in lines
    assert "campaign.yaml: grip.theta_deg = 100: must be within -90..90 (line 2)" in lines
    assert "campaign.yaml: grip.forcs_n: unknown field (did you mean 'forces_n'?) (line 3)" in lines
    assert any(
        line.startswith("campaign.yaml: repeats = 'many': input should be a valid integer") for line in lines
    )


def test_bad_yaml_missing_file_and_wrong_top_level(tmp_path):
    with pytest.raises(ConfigError, match=r"campaign.yaml: not valid YAML: .*\(line 2, column"):
        load_config(Campaign, write(tmp_path, "name: [a\ngrip: {\n"))
    with pytest.raises(ConfigError, match="nope.yaml: config file: no such file"):
        load_config(Campaign, tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_config(Campaign, write(tmp_path, "- 1\n- 2\n"))
