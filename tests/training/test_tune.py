import json
import os
import subprocess
import sys

import optuna

from gripforce.cli import main

SPACE = """
model: snn
max_epochs: 2
folds: 2
fixed: {input_size: [64, 48], max_trials: 24}
params:
  lr: {type: float, low: 0.01, high: 0.2, log: true}
  width: {type: categorical, choices: [8]}
  encoder_blocks: {type: int, low: 2, high: 3}
  model_args.dropout: {type: float, low: 0.0, high: 0.5}
"""


def test_tiny_search_writes_a_config_that_trains(learn_data, tmp_path, capsys):
    space = tmp_path / "space.yaml"
    space.write_text(SPACE)
    storage = f"sqlite:///{tmp_path / 'study.sqlite'}"
    code = main(
        [
            "tune",
            "--data",
            str(learn_data),
            "--budget",
            "3",
            "--space",
            str(space),
            "--storage",
            storage,
            "--study",
            "tiny",
            "--seed",
            "0",
            "--out",
            str(tmp_path / "best.yaml"),
        ]
    )
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "study tiny: 3 trials" in out.out and "best config ->" in out.out
    summary = json.loads((tmp_path / "best.summary.json").read_text())
    assert summary["complete"] + summary["pruned"] == 3 and summary["best"][0]["cv_rmse_n"] > 0
    code = main(
        [
            "train",
            "--data",
            str(learn_data),
            "--config",
            str(tmp_path / "best.yaml"),
            "--epochs",
            "1",
            "--fold",
            "0",
            "--out",
            str(tmp_path / "run"),
        ]
    )
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "run" / "fold-0" / "model.pt").is_file()


def test_two_workers_share_one_sqlite_study(learn_data, tmp_path):
    space = tmp_path / "space.yaml"
    space.write_text(SPACE)
    storage = f"sqlite:///{tmp_path / 'shared.sqlite'}"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "OMP_NUM_THREADS": "1"}
    cmd = [
        sys.executable,
        "-m",
        "gripforce.cli",
        "tune",
        "--data",
        str(learn_data),
        "--budget",
        "2",
        "--space",
        str(space),
        "--storage",
        storage,
        "--study",
        "shared",
    ]
    workers = [
        subprocess.Popen(
            cmd + ["--out", str(tmp_path / f"best-{i}.yaml")],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    for w in workers:
        _, err = w.communicate(timeout=300)
        assert w.returncode == 0, err[-2000:]
    study = optuna.load_study(study_name="shared", storage=storage)
    assert len(study.trials) == 4
    by_worker = {}
    for t in study.trials:
        by_worker.setdefault(t.user_attrs["worker"], []).append(t.number)
    assert len(by_worker) == 2 and all(len(v) == 2 for v in by_worker.values())
    assert len({t.number for t in study.trials}) == 4  # no trial run twice


def test_a_postgresql_url_gets_psycopg_3_whatever_sqlalchemy_defaults_to():
    from gripforce.training.tune import storage_url

    assert storage_url("postgresql://u:p@db/g") == "postgresql+psycopg://u:p@db/g"
    assert storage_url("postgres://u@db:5433/g") == "postgresql+psycopg://u@db:5433/g"
    assert (
        storage_url("postgresql+psycopg2://u@db/g") == "postgresql+psycopg2://u@db/g"
    )  # a named driver is kept
    assert storage_url("sqlite:///x.sqlite") == "sqlite:///x.sqlite"


def test_a_worker_with_nothing_completed_waits_for_the_others_running_trial_within_its_bound():
    import threading
    import time

    import optuna

    from gripforce.training.tune import _wait_for_a_completed_trial

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study()
    pruned = study.ask()
    study.tell(pruned, state=optuna.trial.TrialState.PRUNED)
    t0 = time.monotonic()
    _wait_for_a_completed_trial(study, 30.0, poll_s=0.05)  # nothing running: no wait
    assert time.monotonic() - t0 < 1.0
    other = study.ask()  # another worker's trial, running
    threading.Timer(0.3, lambda: study.tell(other, 4.2)).start()
    _wait_for_a_completed_trial(study, 30.0, poll_s=0.05)
    assert study.best_value == 4.2 and time.monotonic() - t0 < 5.0
    t1 = time.monotonic()
    _wait_for_a_completed_trial(optuna.create_study(), 30.0)  # a study without trials
    assert time.monotonic() - t1 < 1.0
    stuck = optuna.create_study()
    stuck.ask()  # running for ever: the wait ends at its bound
    t2 = time.monotonic()
    _wait_for_a_completed_trial(stuck, 0.3, poll_s=0.05)
    assert 0.25 < time.monotonic() - t2 < 3.0
