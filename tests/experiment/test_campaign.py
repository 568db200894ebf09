import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gripforce.cli import main
from gripforce.data import Dataset
from gripforce.errors import ConfigError, DatasetError
from gripforce.experiment.campaign import Campaign
from gripforce.experiment.open_rig import Rig, open_rig
from gripforce.experiment.plan_slice import PlanSlice
from gripforce.experiment.runner import run_campaign
from gripforce.sim.devices import SimGripper, SimTactile
from tests.fakes.faulty_arm import FaultyArm

TINY = """
name: tiny
rig: {kind: simulated, seed: 3, image_size: [64, 48]}
parts:
  - name: gear
    surfaces: [face]
    poses: {face: {y_mm: [-2, 2], z_mm: [30, 30], theta_deg: [0, 0], y_step_mm: 2}}
  - name: gear_2
    surfaces: [lateral]
    poses: {lateral: {y_mm: [0, 0], z_mm: [0, 0], theta_deg: [0, 45], theta_step_deg: 45}}
grip: {forces_n: [20, 40, 60]}
"""


def tiny(tmp_path: Path, extra: str = "", name: str = "tiny.yaml") -> Path:
    path = tmp_path / name
    path.write_text(TINY + extra)
    return path


def test_small_campaign_completes(tmp_path, capsys):
    camp = tiny(tmp_path)
    assert len(Campaign.load(camp).plan()) == 15  # (3 poses + 2 poses) x 3 forces
    assert main(["acquire", str(camp), "--out", str(tmp_path / "ds")]) == 0
    assert "recorded 15 now: 15 ok" in capsys.readouterr().out
    with Dataset.open(tmp_path / "ds") as ds:
        assert len(ds) == 15 and ds.verify() == []
        assert ds.splits() == {"train": 9, "validation": 6}
        row = ds.trials(part="gear")[0]
        assert (
            row.outcome.true_slip_force_n is not None
            and abs(row.outcome.f_max_n - row.outcome.true_slip_force_n) < 3
        )
        assert ds.images(row.id)[0].shape == (48, 64, 3)
        assert ds.meta.campaign["name"] == "tiny" and ds.meta.rig == "simulated"
    assert main(["plot", "trial", str(tmp_path / "ds"), "3", "--out", str(tmp_path / "t3.png")]) == 0
    assert (tmp_path / "t3.png").read_bytes()[:4] == b"\x89PNG"


def test_campaign_errors_name_file_field_and_rule(tmp_path):
    path = tmp_path / "campaign.yaml"
    path.write_text("grip:\n  forces_n: [20, 30, 40, 75]\n")
    with pytest.raises(
        ConfigError, match=r"^campaign.yaml: grip.forces_n\[3\] = 75: must be within 20..60 \(line 2\)$"
    ):
        Campaign.load(path)
    path.write_text("parts: [{name: sprocket}]\n")
    with pytest.raises(ConfigError, match="no part named 'sprocket'"):
        Campaign.load(path).plan()
    path.write_text("sample: {train: 100000}\n")
    with pytest.raises(ConfigError, match="sample.train = 100000: the grid has only"):
        Campaign.load(path).plan()


def test_shipped_campaigns_plan_as_documented():
    from gripforce.cli.options import campaign_path

    paper = Campaign.load(campaign_path("paper")).plan()
    roles = [t.role for t in paper]
    assert len(paper) == 40_000 and roles.count("train") == 20_000
    assert len(Campaign.load(campaign_path("quick")).plan()) == 450
    assert len({t.grip.key for t in paper}) == 40_000


REAL_RIG = Path(__file__).resolve().parents[2] / "docs" / "examples" / "real-rig.yaml"
BRACKET = """
name: bracket_7
role: validation
faces:
  face: {y_mm: [-4, 4], z_mm: [0, 0], theta_deg: [0, 0], y_step_mm: 4}
"""


def test_a_real_rig_campaign_loads_a_shapeless_part_without_the_simulator_or_the_drivers(tmp_path):
    """Loading and planning a real-rig campaign imports neither gripforce.sim, nor a driver,
    nor ur_rtde or scipy; a part only the real rig grips needs no shape."""
    import yaml

    doc = yaml.safe_load(REAL_RIG.read_text())
    doc["rig"]["part_files"] = ["bracket.yaml"]
    doc["rig"]["arm"]["surfaces"]["bracket_7"] = {"face": [0.4, -0.1, 0.2, 3.1416, 0, 0]}
    doc["rig"]["grip_widths_mm"]["bracket_7"] = {"face": 12.0}
    doc["parts"].append({"name": "bracket_7"})
    (tmp_path / "bracket.yaml").write_text(BRACKET)
    (tmp_path / "cell.yaml").write_text(yaml.safe_dump(doc))
    script = (
        "import sys\nfrom gripforce.experiment.campaign import Campaign\n"
        f"plan = Campaign.load({str(tmp_path / 'cell.yaml')!r}).plan()\n"
        "print(sorted({t.grip.part for t in plan}), len(plan))\n"
        "print(sorted(m for m in sys.modules if m.startswith(('gripforce.sim', 'gripforce.rig.arm', "
        "'gripforce.rig.gripper', 'gripforce.rig.tactile', 'rtde', 'scipy', 'trimesh'))))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True
    ).stdout
    parts, modules = out.splitlines()
    assert parts.startswith("['bracket_7', 'gear']")
    assert modules == "[]"


def test_a_resume_refuses_a_part_file_edited_since_its_trials_were_recorded(tmp_path):
    """The fingerprint names a campaign's part files; their content is recorded beside it, so an
    edited part (its YAML, or its mesh) never continues a dataset made with the other version."""
    import shutil

    parts = Path(__file__).resolve().parents[2] / "src/gripforce/campaigns/parts"
    for name in ("hex_nut_m24.yaml", "hex_nut_m24.stl"):
        shutil.copy(parts / name, tmp_path / name)
    path = tiny(tmp_path)
    text = path.read_text().replace(
        "rig: {kind: simulated, seed: 3, image_size: [64, 48]}",
        "rig: {kind: simulated, seed: 3, image_size: [64, 48], part_files: [hex_nut_m24.yaml]}",
    )
    path.write_text(text.replace("grip: {forces_n", "  - {name: hex_nut_m24}\ngrip: {forces_n"))
    camp, out = Campaign.load(path), tmp_path / "ds"
    digests = camp.part_file_digests()
    assert set(digests) == {"hex_nut_m24"}
    run_campaign(camp, out, PlanSlice(limit=2))
    with Dataset.open(out) as ds:
        assert ds.meta.campaign["part_files_sha256"] == digests
    run_campaign(Campaign.load(path), out, PlanSlice(limit=3))  # unchanged files: it resumes

    yaml_text = (tmp_path / "hex_nut_m24.yaml").read_text()
    (tmp_path / "hex_nut_m24.yaml").write_text(
        yaml_text.replace("title: Hex nut M24", "title: A hex nut M24")
    )
    edited = Campaign.load(path)
    assert edited.fingerprint() == camp.fingerprint()  # what the digests are for
    with pytest.raises(DatasetError, match="the part files of hex_nut_m24 differ from those its trials"):
        run_campaign(edited, out, PlanSlice(limit=4))
    run_campaign(edited, tmp_path / "other", PlanSlice(limit=1))  # a shard made with the other file
    from gripforce.data.merge import merge_datasets

    with pytest.raises(DatasetError, match="part files differs from"):
        merge_datasets(tmp_path / "merged", [out, tmp_path / "other"])
    (tmp_path / "hex_nut_m24.yaml").write_text(yaml_text)
    mesh = (tmp_path / "hex_nut_m24.stl").read_bytes()
    (tmp_path / "hex_nut_m24.stl").write_bytes(b"x" + mesh[1:])  # the 80-byte header: the same solid
    assert Campaign.load(path).part_file_digests() != digests
    with Dataset.open(out) as ds:
        assert len(ds) == 3  # nothing recorded by the refused resumes


def test_a_shapeless_part_on_the_simulated_rig_is_refused_by_name(tmp_path):
    (tmp_path / "bracket.yaml").write_text(BRACKET)
    path = tiny(tmp_path)
    text = path.read_text().replace(
        "rig: {kind: simulated, seed: 3, image_size: [64, 48]}",
        "rig: {kind: simulated, seed: 3, image_size: [64, 48], part_files: [bracket.yaml]}",
    )
    text = text.replace("grip: {forces_n", "  - {name: bracket_7}\ngrip: {forces_n")
    path.write_text(text)
    with pytest.raises(
        ConfigError, match="bracket.yaml: part bracket_7 has no shape; the simulated rig needs one"
    ):
        Campaign.load(path)


def test_real_rig_fingerprints_did_not_move_with_part_files():
    """Datasets recorded on the real rig before ``rig.part_files`` existed still resume: the
    example campaign's fingerprint is the one it had then."""
    assert (
        Campaign.load(REAL_RIG).fingerprint()
        == "ca608e6a6b51f7722f04c29d6a5170f5365dacad4a47846fb88cf6fba9b98704"
    )


def test_another_campaign_cannot_resume_a_dataset(tmp_path):
    out = tmp_path / "ds"
    run_campaign(Campaign.load(tiny(tmp_path)), out, PlanSlice(limit=2))
    other = Campaign.load(tiny(tmp_path, "repeats: 2\n", name="other.yaml"))
    with pytest.raises(DatasetError, match="holds trials of another campaign"):
        run_campaign(other, out)


def test_a_dataset_of_another_simulator_cannot_be_resumed(tmp_path):
    """A dataset recorded by an earlier simulator (other constants) is never extended with
    trials of this one: the two would be mixed silently."""
    import json
    import sqlite3

    out = tmp_path / "ds"
    camp = Campaign.load(tiny(tmp_path))
    run_campaign(camp, out, PlanSlice(limit=2))
    db = sqlite3.connect(out / "index.sqlite")
    meta = json.loads(db.execute("SELECT value FROM meta WHERE key = 'dataset'").fetchone()[0])
    meta["rig_description"]["sim"]["slip"]["hysteresis_alpha"] = 0.05
    del meta["rig_description"]["sim"]["materials"]  # a simulator before the material tracks
    db.execute("UPDATE meta SET value = ? WHERE key = 'dataset'", (json.dumps(meta),))
    db.commit()
    db.close()
    with pytest.raises(
        DatasetError, match=r"simulator with other constants \(materials, slip.hysteresis_alpha\)"
    ):
        run_campaign(camp, out)


def test_shards_merge_into_the_single_run(tmp_path):
    camp = Campaign.load(tiny(tmp_path))
    run_campaign(camp, tmp_path / "single")
    run_campaign(camp, tmp_path / "s0", PlanSlice(shard="0/2"))
    run_campaign(camp, tmp_path / "s1", PlanSlice(shard="1/2"))
    assert main(["data", "merge", str(tmp_path / "merged"), str(tmp_path / "s1"), str(tmp_path / "s0")]) == 0
    with Dataset.open(tmp_path / "single") as a, Dataset.open(tmp_path / "merged") as b:
        assert len(a) == len(b) == 15
        assert a.fingerprint() == b.fingerprint()  # same keys, labels and file checksums
        assert a.splits() == b.splits()
    with pytest.raises(DatasetError, match="overlapping shards"):
        from gripforce.data.merge import merge_datasets

        merge_datasets(tmp_path / "bad", [tmp_path / "s0", tmp_path / "single"])
    assert not (tmp_path / "bad").exists()  # nothing written when the check fails


def test_shards_acquired_at_once_by_two_processes_merge_into_the_single_run(tmp_path):
    """Two `gripforce acquire --shard` processes at the same time, as on two machines."""
    import os
    import subprocess
    import sys

    camp = tiny(tmp_path)
    run_campaign(Campaign.load(camp), tmp_path / "single")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "OMP_NUM_THREADS": "1"}
    shards = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "gripforce.cli",
                "acquire",
                str(camp),
                "--out",
                str(tmp_path / f"s{i}"),
                "--shard",
                f"{i}/2",
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    for p in shards:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-2000:]
    assert main(["data", "merge", str(tmp_path / "merged"), str(tmp_path / "s0"), str(tmp_path / "s1")]) == 0
    with Dataset.open(tmp_path / "single") as a, Dataset.open(tmp_path / "merged") as b:
        assert len(b) == 15 and a.fingerprint() == b.fingerprint()


def _faulty_rig(camp: Campaign, kind: str) -> tuple[Rig, FaultyArm]:
    sim = open_rig(camp)
    arm = FaultyArm(sim.world, trial=1, kind=kind)
    return Rig(
        arm,
        SimGripper(sim.world),
        SimTactile(sim.world, "left"),
        SimTactile(sim.world, "right"),
        sim.description,
        sim.world,
    ), arm


def test_fault_mid_pull_leaves_the_rig_safe_and_the_trial_failed(tmp_path):
    camp = Campaign.load(tiny(tmp_path))
    rig, arm = _faulty_rig(camp, "drop")
    report = run_campaign(camp, tmp_path / "ds", rig=rig)
    assert arm.faulted and arm.force_mode_stopped_after_fault and not arm.in_force_mode
    assert rig.world.grip is None  # released
    assert (
        report.recorded == {"ok": 14, "no-slip-before-cap": 0, "failed": 1} and report.stopped_early is None
    )
    with Dataset.open(tmp_path / "ds") as ds:
        failed = ds.trials(status="failed")
        assert len(failed) == 1 and "RTDE connection dropped" in failed[0].outcome.fault
        assert set(failed[0].files) == {"left.png", "right.png"}  # the images taken before the fault are kept


def test_protective_stop_stops_the_campaign(tmp_path):
    camp = Campaign.load(tiny(tmp_path))
    rig, arm = _faulty_rig(camp, "protective_stop")
    watched = []
    report = run_campaign(
        camp, tmp_path / "ds", rig=rig, watch=lambda ds, t, r: watched.append(ds.trial_of_key(t.grip.key))
    )
    assert report.stopped_early and "protective_stop" in report.stopped_early
    assert not arm.in_force_mode and rig.world.grip is None
    with Dataset.open(tmp_path / "ds") as ds:
        assert [r.status.value for r in ds.trials()] == ["ok", "failed"]
    assert [r.status.value for r in watched] == ["ok", "failed"]  # the stopping trial is watched too


def test_killed_at_random_moments_and_resumed(tmp_path):
    camp = tiny(tmp_path)
    out = tmp_path / "ds"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    cmd = [sys.executable, "-m", "gripforce.cli", "acquire", str(camp), "--out", str(out)]
    rnd = random.Random(7)
    interrupted = 0
    for _ in range(3):
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:  # wait until it is recording
            if (out / "index.sqlite").exists():
                with Dataset.open(out) as ds:
                    if len(ds) > 0:
                        break
            time.sleep(0.05)
        time.sleep(rnd.uniform(0.0, 0.3))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        with Dataset.open(out) as ds:
            interrupted += 0 < len(ds) < 15
    assert subprocess.run(cmd, env=env, capture_output=True, timeout=120).returncode == 0
    with Dataset.open(out, writable=True) as ds:
        keys = [r.grip.key for r in ds.trials()]
        assert sorted(keys) == sorted(
            t.grip.key for t in Campaign.load(camp).plan()
        )  # each planned trial once
        assert ds.verify() == []
    assert interrupted >= 1


def test_limit_takes_the_first_n_of_the_plan_however_often_interrupted(tmp_path):
    camp = Campaign.load(tiny(tmp_path))
    out = tmp_path / "ds"
    first = [t.grip.key for t in camp.plan()[:7]]

    def interrupt_after_two(trial, status, k, total):
        if k == 2:
            raise KeyboardInterrupt  # as a Ctrl-C or a kill would, between trials

    for _ in range(2):
        with pytest.raises(KeyboardInterrupt):
            run_campaign(camp, out, PlanSlice(limit=7), progress=interrupt_after_two)
    report = run_campaign(camp, out, PlanSlice(limit=7))
    assert report.planned == 7 and report.already_done == 4 and sum(report.recorded.values()) == 3
    again = run_campaign(camp, out, PlanSlice(limit=7))  # the same command again records nothing
    assert again.already_done == 7
    with Dataset.open(out) as ds:
        assert sorted(ds.keys()) == sorted(first)


@pytest.mark.parametrize(
    "name, fingerprint",
    [
        ("quick", "6e8c04c45956e69e"),
        ("demo", "de5bee03c4fde047"),
        ("paper", "93a000f6e34aa6d3"),
        ("docs/examples/real-rig.yaml", "ca608e6a6b51f772"),
    ],
)
def test_a_campaigns_fingerprint_is_what_its_recorded_datasets_resume_on(name, fingerprint):
    """A dataset resumes only under the campaign it was recorded with (gripforce.legacy keeps the
    fields earlier campaigns hashed): a change here strands every dataset recorded before it."""
    from gripforce.cli.options import campaign_path

    root = Path(__file__).resolve().parents[2]
    path = root / name if name.endswith(".yaml") else campaign_path(name)
    assert Campaign.load(path).fingerprint()[:16] == fingerprint


@pytest.mark.parametrize(
    "path",
    sorted((Path(__file__).resolve().parents[2] / "docs/examples").glob("*.yaml")),
    ids=lambda p: p.name,
)
def test_every_campaign_the_docs_ship_loads_and_finds_its_part_files(path):
    camp = Campaign.load(path)
    assert camp.resolved_parts()  # its part files (paths relative to it) are found


def test_a_sampled_campaign_pulls_every_configuration_it_draws_along_every_direction(tmp_path):
    from gripforce.legacy import campaign_as_hashed

    sample = "sample: {train: 4, validation: 2}\nsample_seed: 3\n"
    z_only = Campaign.load(tiny(tmp_path, sample, name="z.yaml"))
    camp = Campaign.load(tiny(tmp_path, sample + "pull: {directions: [z, y]}\n", name="zy.yaml"))
    plan = camp.plan()
    assert len(plan) == 2 * len(z_only.plan()) == 12
    configs = {
        d: [t.grip.key.removesuffix("/pull+0.000") for t in plan if t.grip.pull == d] for d in ("z", "y")
    }
    assert (
        configs["z"] == configs["y"] == [t.grip.key for t in z_only.plan()]
    )  # the same grips, each pulled twice
    # the plan of such a campaign changed when this came: its fingerprint says so, one direction's does not
    assert campaign_as_hashed(camp.model_dump(mode="json"))["sample_draws"] == "configurations"
    assert "sample_draws" not in campaign_as_hashed(z_only.model_dump(mode="json"))


def test_pull_directions_multiply_the_plan_and_are_recorded_per_trial(tmp_path):
    z_only = Campaign.load(tiny(tmp_path))
    camp = Campaign.load(tiny(tmp_path, "pull: {directions: [z, y, '-30.0']}\n", name="dirs.yaml"))
    assert camp.pull.directions == ["z", "y", "-30"]  # canonical names
    plan = camp.plan()
    assert len(plan) == 3 * len(z_only.plan()) == 45
    assert [t.grip.pull for t in plan[:3]] == ["z", "y", "-30"]  # the direction is the innermost loop
    assert [t.grip.key for t in plan if t.grip.pull == "z"] == [t.grip.key for t in z_only.plan()]
    assert camp.fingerprint() != z_only.fingerprint()
    explicit = Campaign.load(tiny(tmp_path, "pull: {directions: [z]}\n", name="z.yaml"))
    assert explicit.fingerprint() == z_only.fingerprint()  # [z] is the campaign before directions

    report = run_campaign(camp, tmp_path / "ds", PlanSlice(limit=6))
    assert report.recorded["ok"] == 6
    with Dataset.open(tmp_path / "ds") as ds:
        rows = ds.trials()
        assert [r.grip.pull for r in rows] == ["z", "y", "-30"] * 2
        assert ds.summary()["by_pull"] == {"-30": 2, "y": 2, "z": 2}
        for r in rows:  # each labelled against its own direction's simulated capacity
            assert r.outcome.true_slip_force_n is not None
            assert abs(r.outcome.f_max_n - r.outcome.true_slip_force_n) < 3
        z, y = rows[0].outcome.true_slip_force_n, rows[1].outcome.true_slip_force_n
        assert z != y
    report = run_campaign(camp, tmp_path / "ds", PlanSlice(limit=9))  # resumes by key, direction included
    assert report.already_done == 6 and report.recorded["ok"] == 3


@pytest.mark.parametrize(
    "directions, message",
    [
        ("[z, z]", r"\['z'\] listed more than once"),
        ("[z, 90]", r"\['z'\] listed more than once"),  # 90 degrees is z
        ("[twist]", r"torque noise \(rig.sim.pull.torque_noise_nm = 0.06667 N m"),  # the UR5e's own
        ("[sideways]", "must be z, y, twist or an angle"),
        ("[]", "at least 1 item"),
    ],
)
def test_pull_directions_are_checked(tmp_path, directions, message):
    with pytest.raises(ConfigError, match=message):
        Campaign.load(tiny(tmp_path, f"pull: {{directions: {directions}}}\n"))


def twisting(tmp_path: Path, extra: str, name: str) -> Path:
    """The tiny campaign on a simulated wrist with a torque noise fine enough for a twist."""
    path = tmp_path / name
    rig = "rig: {kind: simulated, seed: 3, image_size: [64, 48], sim: {pull: {torque_noise_nm: 0.005}}}"
    path.write_text(TINY.replace("rig: {kind: simulated, seed: 3, image_size: [64, 48]}", rig) + extra)
    return path


def test_a_twist_is_a_trial_of_its_own_labelled_in_n_m_by_the_twist_s_rule(tmp_path):
    camp = Campaign.load(twisting(tmp_path, "pull: {directions: [z, twist]}\n", "tw.yaml"))
    plan = camp.plan()
    assert [t.grip.pull for t in plan[:2]] == ["z", "twist"] and plan[1].grip.key.endswith("/twist")
    unused = "pull: {directions: [z], twist: {labels: {epsilon_n: 0.02}}}\n"
    assert (
        Campaign.load(twisting(tmp_path, unused, "z.yaml")).fingerprint()
        == Campaign.load(twisting(tmp_path, "", "plain.yaml")).fingerprint()
    )  # the twist's settings are hashed only where it twists
    report = run_campaign(camp, tmp_path / "ds", PlanSlice(limit=4))
    assert report.recorded["ok"] == 4
    with Dataset.open(tmp_path / "ds") as ds:
        assert ds.meta.twist_labels == camp.pull.twist.labels and ds.meta.rule("twist").epsilon_n == 0.015
        z, twist = ds.trials()[:2]
        assert twist.grip.pull == "twist" and twist.label_epsilon_n == 0.015
        assert z.label_epsilon_n == 3.0
        truth = twist.outcome.true_slip_force_n  # the simulated twist capacity, N m
        assert 0.01 < truth < 0.2 and abs(twist.outcome.f_max_n - truth) < 0.015
        assert twist.outcome.label == pytest.approx(twist.outcome.f_max_n / 0.2)
        log = ds.pull(twist.id)
        assert log.z[-1] > camp.pull.twist.limits.dtheta_deg  # stopped by the turn, in degrees
        assert ds.summary()["by_pull"] == {"twist": 2, "z": 2}
        from gripforce.data.relabel import label_problems

        assert label_problems(ds) == []  # the twist checked by its own rule and stop
    with Dataset.open(tmp_path / "ds", writable=True) as ds:
        from gripforce.data.relabel import relabel
        from gripforce.labels import LabelParams

        relabel(ds, LabelParams(epsilon_n=2.5))  # the pulls' rule changes; the twists keep theirs
        twist_again = ds.trials()[1]
        assert twist_again.outcome == twist.outcome and twist_again.label_epsilon_n == 0.015
        assert ds.trials()[0].label_epsilon_n == 2.5 and ds.meta.twist_labels.epsilon_n == 0.015
    import sqlite3

    with sqlite3.connect(tmp_path / "ds" / "index.sqlite") as conn:  # a twist's label edited in the index
        conn.execute("UPDATE trials SET f_max_n = 0.5 WHERE id = ?", (twist.id,))
    with Dataset.open(tmp_path / "ds") as ds:
        from gripforce.data.relabel import label_problems

        (problem,) = label_problems(ds)
        assert f"trial {twist.id}: pull.npz: the index says ok" in problem and "M_max 0.5000 N m" in problem
        assert "the label rule (epsilon 0.015 N m)" in problem
    report = run_campaign(camp, tmp_path / "ds", PlanSlice(limit=6))
    assert report.already_done == 4 and report.recorded["ok"] == 2


def test_a_twist_with_the_ur5e_s_own_torque_noise_is_refused_and_says_what_to_set(tmp_path):
    with pytest.raises(ConfigError, match=r"Set your wrist F/T sensor's torque noise"):
        Campaign.load(tiny(tmp_path, "pull: {directions: [twist]}\n"))
    loose = "pull: {directions: [twist], twist: {labels: {epsilon_n: 0.2, f_max_norm_n: 0.5}}}\n"
    assert Campaign.load(tiny(tmp_path, loose, name="loose.yaml")).pull.twist.labels.epsilon_n == 0.2


def test_the_real_rig_pulls_along_other_directions_only_with_its_closing_axis(tmp_path):
    text = REAL_RIG.read_text() + "\npull: {directions: [z, y]}\n"
    path = tmp_path / "real.yaml"
    path.write_text(text)
    with pytest.raises(
        ConfigError, match=r"pull.directions \['y'\] on the real rig need rig.arm.closing_axis"
    ):
        Campaign.load(path)
    path.write_text(
        text.replace("    host: 192.168.1.10\n", "    host: 192.168.1.10\n    closing_axis: '+x'\n", 1)
    )
    camp = Campaign.load(path)
    assert camp.rig.arm.closing_axis == "+x" and {t.grip.pull for t in camp.plan()} == {"z", "y"}


def test_a_real_rig_twists_only_with_its_wrist_s_torque_noise_stated_and_small_enough(tmp_path):
    arm = "    host: 192.168.1.10\n    closing_axis: '+x'\n"
    text = (
        REAL_RIG.read_text().replace("    host: 192.168.1.10\n", arm, 1)
        + "\npull: {directions: [z, twist]}\n"
    )
    path = tmp_path / "real.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"rig.arm.torque_noise_nm is not given: state your wrist F/T"):
        Campaign.load(path)
    for noise, refused in ((0.067, True), (0.005, False)):  # the UR5e's own; a finer wrist sensor
        path.write_text(text.replace(arm, arm + f"    torque_noise_nm: {noise}\n", 1))
        if refused:
            with pytest.raises(
                ConfigError, match=r"the real wrist's torque noise \(rig.arm.torque_noise_nm = 0.067"
            ):
                Campaign.load(path)
        else:
            assert {t.grip.pull for t in Campaign.load(path).plan()} == {"z", "twist"}
