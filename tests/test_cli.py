import hashlib
import json
import sqlite3
import subprocess
import sys

from gripforce.cli import main
from gripforce.data import Dataset


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_data_info_table_and_json(capsys, small_dataset):
    code, out, _ = run(capsys, "data", "info", str(small_dataset))
    assert code == 0
    assert "12 trials" in out and "gear_1" in out and "validation" in out and "F_max of ok trials" in out
    code, out, _ = run(capsys, "data", "info", str(small_dataset), "--json")
    info = json.loads(out)
    assert info["by_split"] == {"train": 8, "validation": 4}
    assert info["by_part"]["ball_bearing"]["ok"] == 4


def test_errors_are_one_line_without_traceback(capsys, tmp_path):
    code, out, err = run(capsys, "data", "info", str(tmp_path / "missing"))
    assert code == 1
    assert err.startswith("error: ") and "not a gripforce dataset" in err and "Traceback" not in err


def test_label_recomputes_and_keeps_files(capsys, small_dataset):
    files = sorted((small_dataset / "trials").rglob("*.*"))
    before = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in files}
    code, out, _ = run(capsys, "label", str(small_dataset))
    assert code == 0 and "0 labels changed" in out
    code, out, _ = run(capsys, "label", str(small_dataset), "--epsilon", "0.5", "--dry-run")
    assert "12 labels would change" in out
    with Dataset.open(small_dataset) as ds:
        assert ds.meta.labels.epsilon_n == 3.0
    code, out, _ = run(capsys, "label", str(small_dataset), "--epsilon", "0.5")
    assert code == 0 and "12 labels changed" in out
    with Dataset.open(small_dataset) as ds:
        assert ds.meta.labels.epsilon_n == 0.5
        assert {r.label_epsilon_n for r in ds.trials()} == {0.5}
    after = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in files}
    assert after == before  # no image or log touched
    history = (
        sqlite3.connect(small_dataset / "index.sqlite")
        .execute("SELECT COUNT(*) FROM label_history")
        .fetchone()[0]
    )
    assert history == 12  # the old labels are kept, not overwritten silently
    code, out, err = run(capsys, "label", str(small_dataset), "--epsilon", "-2")
    assert code == 1 and "epsilon_n = -2" in err and "must be > 0" in err


def test_data_verify(capsys, small_dataset):
    assert run(capsys, "data", "verify", str(small_dataset))[0] == 0
    (small_dataset / "trials" / "000002" / "left.png").write_bytes(b"x")
    code, _, err = run(capsys, "data", "verify", str(small_dataset))
    assert code == 1 and "trial 2: left.png: content differs" in err


def test_real_rig_campaign_needs_every_surface_taught(capsys, tmp_path):
    camp = tmp_path / "real.yaml"
    camp.write_text(
        "rig: {kind: real, arm: {host: 127.0.19.7, surfaces: {gear: {face: [0.4, 0, 0.2, 3.14, 0, 0]}}}, "
        "gripper_host: 127.0.0.1, left_sensor: {source: '0'}, right_sensor: {source: '1'}}\n"
        "parts: [{name: gear}, {name: gear_1, surfaces: [face]}]\n"
    )
    code, _, err = run(capsys, "acquire", str(camp), "--out", str(tmp_path / "ds"))
    assert code == 1 and "no reference pose taught for gear/lateral, gear_1/face" in err
    assert not (tmp_path / "ds").exists()  # refused before connecting to anything


def test_usage_errors_exit_2(capsys):
    code, _, err = run(capsys, "sim", "render", "--part", "gear")
    assert code == 2 and "Missing option" in err


def test_console_script_installed():
    out = subprocess.run([sys.executable, "-m", "gripforce.cli", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith("gripforce ")


def _commands(group, path=()):
    for name, cmd in group.commands.items():
        if getattr(cmd, "commands", None) is not None:  # a group (typer vendors its own click)
            yield from _commands(cmd, path + (name,))
        else:
            yield path + (name,)


# The one vocabulary (docs/vocabulary.md): flags that said another word for the same thing.
RETIRED = {"--face": "--surface", "--force": "--grip-force", "--fg-prior": "--prior"}
RETIRED_IN = {
    ("tune",): {"--trials": "--budget"},
    ("bench", "train"): {"--size": "--input-size"},
    ("bench", "learn"): {"--size": "--train-trials"},
}


def test_every_subcommand_has_help_and_speaks_the_one_vocabulary(capsys):
    import re

    import typer

    from gripforce.cli import app

    commands = list(_commands(typer.main.get_command(app)))
    assert len(commands) > 25
    for path in commands:
        code = main([*path, "--help"])
        text = capsys.readouterr().out
        assert code == 0 and "Usage: gripforce " + " ".join(path) in " ".join(text.split()), path
        assert "<bool>" not in text, f"gripforce {' '.join(path)} --help shows a type after a flag"
        flags = set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", text))
        for old, new in {**RETIRED, **RETIRED_IN.get(path, {})}.items():
            assert old not in flags, f"gripforce {' '.join(path)} still takes {old}; the word is {new}"


def test_data_info_shows_each_parts_role_and_the_label_histogram(capsys, small_dataset):
    code, out, _ = run(capsys, "data", "info", str(small_dataset), "--json")
    info = json.loads(out)
    assert info["roles"] == {"ball_bearing": ["train"], "gear": ["train"], "gear_1": ["validation"]}
    assert sum(b["trials"] for b in info["label_histogram"]) == info["label_range_n"]["n"]
    assert all(b["to_n"] - b["from_n"] == 2.5 for b in info["label_histogram"])
    code, out, _ = run(capsys, "data", "info", str(small_dataset))
    assert code == 0 and "labels of ok trials" in out and "█" in out and "validation" in out


def test_data_show_prints_the_trial_and_draws_its_images_and_pull(capsys, small_dataset, tmp_path):
    code, out, _ = run(capsys, "data", "show", str(small_dataset), "3", "--out", str(tmp_path / "t3.png"))
    assert code == 0
    assert "trial 3: gear_1 face" in out and "splits validation" in out and "true slip force 12.00 N" in out
    assert (tmp_path / "t3.png").read_bytes()[:4] == b"\x89PNG"
    code, _, err = run(capsys, "data", "show", str(small_dataset), "99")
    assert code == 1 and "no trial with id 99" in err
    code, out, _ = run(capsys, "plot", "trial", str(small_dataset), "3", "--out", str(tmp_path / "p3.png"))
    assert code == 0 and (tmp_path / "p3.png").stat().st_size > 10_000


def test_data_gallery_is_one_page_that_filters_and_decodes_in_chromium(capsys, small_dataset, tmp_path):
    import os
    from pathlib import Path

    from tests.browser import check_page

    page = tmp_path / "gallery.html"
    code, out, _ = run(capsys, "data", "gallery", str(small_dataset), "--out", str(page))
    assert code == 0 and "12 trials" in out
    text = page.read_text()
    assert (
        text.count('class="trial"') == 12
        and text.count("data:image/png;base64,") == 24
        and 'src="http' not in text
    )
    code, _, err = run(capsys, "data", "gallery", str(small_dataset), "--status", "slipped")
    assert code == 1 and "must be one of ok, no-slip-before-cap, failed" in err
    code, _, err = run(capsys, "data", "gallery", str(small_dataset), "--part", "sprocket")
    assert code == 1 and "parts: ball_bearing, gear, gear_1" in err
    shots = Path(os.environ.get("GRIPFORCE_SCREENSHOTS", tmp_path))
    shots.mkdir(parents=True, exist_ok=True)
    result = check_page(page, shots / "gallery.png", height=1200)
    assert result["errors"] == [] and result["images"] == 24 and result["broken"] == 0
    assert result["count"] == "12 of 12 trials shown"
    assert check_page(page, query="part=gear_1")["count"] == "4 of 12 trials shown"  # filtered in the page
