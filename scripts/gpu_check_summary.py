"""The GPU check's summary (scripts/gpu-check): every figure beside the CPU's, as Markdown."""

import json
import sys
from pathlib import Path


def _load(out: Path, name: str) -> list[dict]:
    path = out / f"{name}.json"
    return json.loads(path.read_text()) if path.is_file() else []


def main(out: Path) -> None:
    print(
        f"# GPU check\n\n{(out / 'gpus.txt').read_text().strip()}  \n"
        f"{(out / 'versions.txt').read_text().strip()}\n"
    )
    print(
        "## Simulated trials/s (taxim, no shadow)\n\n"
        "| size | CPU | CUDA | CPU, batched | CUDA, batched |\n|---|---|---|---|---|"
    )
    cuda = {r["size"]: r for r in _load(out, "sim-cuda")}
    for r in _load(out, "sim-cpu"):
        g = cuda.get(r["size"], {})
        print(
            f"| {r['size']} | {r['trials_per_s']:.1f} | {g.get('trials_per_s', float('nan')):.1f} | "
            f"{r['batched_trials_per_s']:.1f} (batch {r['batch']}) | "
            f"{g.get('batched_trials_per_s', float('nan')):.1f} "
            f"(batch {g.get('batch', '?')}) |"
        )
    print(
        "\n## Training samples/s at 160x120 (SAM, batch 16, the real loader)\n\n"
        "| model | CPU fp32 | CPU bf16 | CUDA fp32 | CUDA bf16 |\n|---|---|---|---|---|"
    )
    runs = {
        name: {r["model"]: r for r in _load(out, name)}
        for name in ("train-cpu", "train-cpu-bf16", "train-cuda", "train-cuda-bf16")
    }
    for model in runs["train-cpu"]:
        cells = [f"{runs[n].get(model, {}).get('loader_samples_per_s', float('nan')):.1f}" for n in runs]
        print(f"| {model} | " + " | ".join(cells) + " |")
    print(
        "\n## One decision from two raw 640x480 frames (ResNet-18 at 160x120)\n\n"
        "| members | torch CPU p50 / p99 ms | torch CUDA p50 / p99 ms | ONNX Runtime CPU p50 / p99 ms |\n"
        "|---|---|---|---|"
    )
    gpu = {r["members"]: r for r in _load(out, "predict-cuda")}
    for r in _load(out, "predict-cpu"):
        g = gpu.get(r["members"], {}).get("torch", {})
        print(
            f"| {r['members']} | {r['torch']['p50_ms']:.1f} / {r['torch']['p99_ms']:.1f} | "
            f"{g.get('p50_ms', float('nan')):.1f} / {g.get('p99_ms', float('nan')):.1f} | "
            f"{r['onnx']['p50_ms']:.1f} / {r['onnx']['p99_ms']:.1f} |"
        )
    lines = (out / "ddp.txt").read_text().split() if (out / "ddp.txt").is_file() else []
    print(
        "\n## DDP: ResNet-18, 2 epochs of one fold (about 1,000 trials), 160x120\n\n"
        "| processes (GPUs) | wall time s |\n|---|---|"
    )
    for procs, secs in zip(lines[::2], lines[1::2]):
        print(f"| {procs} | {secs} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
