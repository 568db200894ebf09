"""The shared search on a real PostgreSQL server on loopback: initdb into a temporary folder,
a port of its own, stopped at the end. Skipped, with the reason, where no server is installed
(.ci/run installs Debian's postgresql package, so CI runs it)."""

import glob
import os
import pwd
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import optuna
import pytest

from gripforce.config import load_config
from gripforce.training.space import SearchSpace
from gripforce.training.tune import storage_url, summarize_study
from tests.training.test_ddp import _free_port
from tests.training.test_tune import SPACE

SLOW_SPACE = SPACE.replace("max_epochs: 2", "max_epochs: 6\nmin_epochs: 6").replace(
    "max_trials: 24", "max_trials: 200"
)


def _pg_bin() -> Path | None:
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb")) or (
        [shutil.which("initdb")] if shutil.which("initdb") else []
    )
    return Path(found[-1]).parent if found else None


@pytest.fixture(scope="module")
def postgres():
    """A PostgreSQL server of its own; yields its URL."""
    pg = _pg_bin()
    if pg is None:
        pytest.skip(
            "no PostgreSQL server installed (initdb not found): apt-get install postgresql, as .ci/run does"
        )
    root = Path(tempfile.mkdtemp(prefix="gripforce-pg-"))
    as_user: list[str] = []
    if os.geteuid() == 0:  # the server refuses to run as root: it runs as Debian's postgres user
        try:
            pwd.getpwnam("postgres")
        except KeyError:
            pytest.skip("running as root and no 'postgres' user to run the server as")
        shutil.chown(root, "postgres")
        as_user = ["runuser", "-u", "postgres", "--"]
    port = _free_port()
    data = root / "data"
    subprocess.run(
        [*as_user, str(pg / "initdb"), "-D", str(data), "-A", "trust", "-U", "postgres", "--no-sync"],
        check=True,
        capture_output=True,
        timeout=120,
    )
    options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1 -c fsync=off"
    subprocess.run(
        [
            *as_user,
            str(pg / "pg_ctl"),
            "-D",
            str(data),
            "-o",
            options,
            "-l",
            str(root / "server.log"),
            "-w",
            "-t",
            "60",
            "start",
        ],
        check=True,
        capture_output=True,
        timeout=90,
    )
    try:
        yield f"postgresql://postgres@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run(
            [*as_user, str(pg / "pg_ctl"), "-D", str(data), "-m", "immediate", "stop"],
            capture_output=True,
            timeout=60,
        )
        shutil.rmtree(root, ignore_errors=True)


def _worker(data, space, storage, study, trials, out, heartbeat="60"):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "OMP_NUM_THREADS": "1"}
    cmd = [
        sys.executable,
        "-m",
        "gripforce.cli",
        "tune",
        "--data",
        str(data),
        "--budget",
        str(trials),
        "--space",
        str(space),
        "--storage",
        storage,
        "--study",
        study,
        "--heartbeat",
        heartbeat,
        "--out",
        str(out),
    ]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_three_workers_share_one_study_and_prune_on_each_others_reports(postgres, learn_data, tmp_path):
    space = tmp_path / "space.yaml"
    space.write_text(SPACE)
    workers = [
        _worker(learn_data, space, postgres, "three", 2, tmp_path / f"best-{i}.yaml") for i in range(3)
    ]
    for w in workers:
        _, err = w.communicate(timeout=600)
        assert w.returncode == 0, err[-2000:]
    sp = load_config(SearchSpace, space)
    pruner = optuna.pruners.HyperbandPruner(min_resource=sp.min_epochs, max_resource=sp.max_epochs)
    study = optuna.load_study(study_name="three", storage=storage_url(postgres), pruner=pruner)
    assert (
        len(study.trials) == 6 and len({t.number for t in study.trials}) == 6
    )  # every trial asked ran, none twice
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    assert all(t.state in finished for t in study.trials)
    by_worker: dict[str, int] = {}
    for t in study.trials:
        by_worker[t.user_attrs["worker"]] = by_worker.get(t.user_attrs["worker"], 0) + 1
    assert sorted(by_worker.values()) == [2, 2, 2]
    # pruning reads every worker's reports from the server: a trial far worse than theirs at
    # epoch 1 is pruned, by a process that ran none of them
    trial = study.ask()
    trial.report(1e6, 1)
    assert trial.should_prune()
    study.tell(trial, state=optuna.trial.TrialState.PRUNED)
    assert summarize_study(study, sp)["complete"] + summarize_study(study, sp)["pruned"] == 7


def test_a_worker_killed_mid_trial_leaves_the_study_usable(postgres, learn_data, tmp_path):
    """Its trial stops beating; the next worker to start a trial marks it failed, and the
    trial is retried once with the parameters it had drawn (docs/tuning.md)."""
    space = tmp_path / "slow.yaml"
    space.write_text(SLOW_SPACE)
    url = storage_url(postgres)
    victim = _worker(learn_data, space, postgres, "killed", 1, tmp_path / "victim.yaml", heartbeat="1")
    deadline = time.monotonic() + 240
    running = []
    while time.monotonic() < deadline and not running:
        time.sleep(0.2)
        try:
            study = optuna.load_study(study_name="killed", storage=url)
        except KeyError:  # not created yet
            continue
        # mid-trial: running, its parameters drawn and at least one epoch reported
        running = [
            t for t in study.trials if t.state == optuna.trial.TrialState.RUNNING and t.intermediate_values
        ]
    assert running, "the worker never got into its trial"
    victim.send_signal(signal.SIGKILL)
    victim.communicate(timeout=30)
    time.sleep(3)  # past the grace period of twice the heartbeat
    heir = _worker(learn_data, space, postgres, "killed", 1, tmp_path / "heir.yaml", heartbeat="1")
    _, err = heir.communicate(timeout=600)
    assert heir.returncode == 0, err[-2000:]
    study = optuna.load_study(study_name="killed", storage=url)
    dead = study.trials[running[0].number]
    assert dead.state == optuna.trial.TrialState.FAIL
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        retry = getattr(
            optuna.storages, "RetryHeartbeatStaleTrialCallback", optuna.storages.RetryFailedTrialCallback
        )
        retried = [t for t in study.trials if retry.retried_trial_number(t) == dead.number]
    assert len(retried) == 1 and retried[0].params == dead.params
    assert retried[0].state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
