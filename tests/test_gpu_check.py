"""scripts/gpu-check: it refuses plainly without a GPU, and its summary reads the benches' JSON."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_without_a_gpu_it_measures_nothing_and_says_so(tmp_path):
    env = {**os.environ, "PATH": "/usr/bin:/bin"}  # no nvidia-smi on these machines' system paths
    if any((Path(d) / "nvidia-smi").exists() for d in env["PATH"].split(":")):
        import pytest

        pytest.skip("this machine has nvidia-smi: the check would run for real")
    done = subprocess.run(
        ["bash", str(ROOT / "scripts" / "gpu-check"), str(tmp_path / "out")],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and "no CUDA GPU here" in done.stderr and "nothing measured" in done.stderr
    assert not (tmp_path / "out" / "gpus.txt").exists()  # stopped before measuring anything


def test_the_summary_sets_each_gpu_figure_beside_the_cpus(tmp_path):
    (tmp_path / "gpus.txt").write_text("NVIDIA H100, 81559 MiB, 550.0\n")
    (tmp_path / "versions.txt").write_text("torch 2.x, jax 0.x\n")

    def sim(per_s, batch):
        return [{"size": "160x120", "trials_per_s": per_s, "batched_trials_per_s": 2 * per_s, "batch": batch}]

    (tmp_path / "sim-cpu.json").write_text(json.dumps(sim(30.0, 8)))
    (tmp_path / "sim-cuda.json").write_text(json.dumps(sim(90.0, 64)))
    for name, rate in (
        ("train-cpu", 20.0),
        ("train-cpu-bf16", 25.0),
        ("train-cuda", 900.0),
        ("train-cuda-bf16", 1500.0),
    ):
        (tmp_path / f"{name}.json").write_text(json.dumps([{"model": "snn", "loader_samples_per_s": rate}]))

    def lat(t):
        return [
            {"members": 3, "torch": {"p50_ms": t, "p99_ms": 2 * t}, "onnx": {"p50_ms": 5.0, "p99_ms": 6.0}}
        ]

    (tmp_path / "predict-cpu.json").write_text(json.dumps(lat(12.0)))
    (tmp_path / "predict-cuda.json").write_text(json.dumps(lat(1.5)))
    (tmp_path / "ddp.txt").write_text("1 40.0\n8 7.5\n")
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gpu_check_summary.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "| 160x120 | 30.0 | 90.0 | 60.0 (batch 8) | 180.0 (batch 64) |" in out
    assert "| snn | 20.0 | 25.0 | 900.0 | 1500.0 |" in out
    assert "| 3 | 12.0 / 24.0 | 1.5 / 3.0 | 5.0 / 6.0 |" in out
    assert "| 8 | 7.5 |" in out and "NVIDIA H100" in out
