"""A writer killed half-way leaves no half-trial visible, and the next append works."""

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from gripforce.data import Dataset, DatasetMeta
from tests.conftest import SMALL

WRITER = textwrap.dedent(
    """
    import os, signal, sys
    import numpy as np
    from gripforce.data import Dataset, GripConfig, PullLog, TrialOutcome
    from gripforce.data import store
    from gripforce.labels import TrialStatus

    root, n, kill_at = sys.argv[1], int(sys.argv[2]), sys.argv[3]

    def die(*_a, **_k):
        os.kill(os.getpid(), signal.SIGKILL)

    if kill_at == "after-first-file":          # files half-written in the temporary folder
        real = store._write_synced
        calls = []
        def write(path, data):
            real(path, data)
            calls.append(path)
            if len(calls) == 1:
                die()
        store._write_synced = write
    elif kill_at == "after-rename":            # folder in place, row not committed
        real_replace = os.replace
        def replace(a, b):
            real_replace(a, b)
            if "/trials/" in str(b) and ".orphans" not in str(b):
                die()
        store.os.replace = replace

    with Dataset.open(root, writable=True) as ds:
        done = ds.keys()
        for i in range(n):
            grip = GripConfig("gear", "face", float(i), 0.0, 0.0, 20.0)
            if grip.key in done:
                continue
            rng = np.random.default_rng(i)
            img = lambda: rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
            t = np.linspace(0, 1, 2000)
            log = PullLog(t, t * 10, t * 10, t)
            ds.append(grip, TrialOutcome(TrialStatus.CENSORED, 10.0, 1.0), img(), img(), log)
            print(i, flush=True)
    """
)


def run_writer(root: Path, n: int, kill_at: str = "none") -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen(
        [sys.executable, "-c", WRITER, str(root), str(n), kill_at],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def check_consistent(root: Path, expected: int | None = None) -> None:
    with Dataset.open(root, writable=True) as ds:  # opening for writing sweeps what a dead writer left
        rows = ds.trials()
        assert ds.verify() == []
        visible = sorted(p.name for p in (root / "trials").iterdir() if not p.name.startswith("."))
        assert visible == [f"{r.id:06d}" for r in rows]
        keys = [r.grip.key for r in rows]
        assert len(keys) == len(set(keys))
        if expected is not None:
            assert len(rows) == expected


def new_dataset(tmp_path: Path) -> Path:
    root = tmp_path / "ds"
    Dataset.create(root, DatasetMeta(**SMALL)).close()
    return root


@pytest.mark.parametrize("kill_at", ["after-first-file", "after-rename"])
def test_killed_mid_append(tmp_path, kill_at):
    root = new_dataset(tmp_path)
    proc = run_writer(root, 3, kill_at)
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    with Dataset.open(root) as ds:  # a reader sees no trial: the row never committed
        assert len(ds) == 0
    check_consistent(root, expected=0)
    if kill_at == "after-rename":  # the complete but uncommitted folder is kept aside, not deleted
        assert len(list((root / "trials" / ".orphans").iterdir())) == 1
    finish = run_writer(root, 3)
    assert finish.wait(timeout=60) == 0, finish.stderr.read()
    check_consistent(root, expected=3)


def test_killed_at_random_moments_then_resumed(tmp_path):
    root = new_dataset(tmp_path)
    rnd = random.Random(1234)
    n = 600  # a few hundred appends per second here: the kills land mid-campaign
    interrupted = 0
    for _ in range(5):
        with Dataset.open(root) as ds:
            before = len(ds)
        proc = run_writer(root, n)
        # kill while it appends: once its first trial of this round has committed (the start-up
        # takes from 0.3 s to over a second on a loaded machine), within the next 0.3 s
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            with Dataset.open(root) as ds:
                if len(ds) > before:
                    break
            time.sleep(0.02)
        time.sleep(rnd.uniform(0.0, 0.3))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
        check_consistent(root)
        with Dataset.open(root) as ds:
            interrupted += 0 < len(ds) < n
    finish = run_writer(root, n)
    assert finish.wait(timeout=120) == 0, finish.stderr.read()
    check_consistent(root, expected=n)
    assert interrupted >= 2, "the kills did not land mid-campaign; the test proved nothing"
