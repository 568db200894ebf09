"""One rank of the DDP test (tests/training/test_ddp.py), started by torchrun: trains one epoch
of fold 0 and writes the training rows it saw and a digest of its weights to OUT/rank<r>.json."""

import hashlib
import json
import sys
from pathlib import Path

import torch

from gripforce.data.store import Dataset
from gripforce.training.config import TrainConfig
from gripforce.training.run import plan_run
from gripforce.training.trainer import FoldTrainer, distributed


def main(data: Path, out: Path) -> None:
    rank, world, _ = distributed()
    cfg = TrainConfig(
        model="snn",
        model_args={"stem": 8, "encoder": [16, 32, 64], "decoder": [32, 16, 8, 8]},
        input_size=(64, 48),
        folds=2,
        epochs=1,
        max_trials=32,
        batch_size=4,
        device="cpu",
        optimizer="adamw",
        lr=1e-3,
    )
    with Dataset.open(data) as ds:
        plan = plan_run(ds, cfg)
        labels = ds.meta.labels
    fit, held = plan.split(0)
    trainer = FoldTrainer(plan.cache, fit, held, cfg, plan.spec, labels, 0, torch.device("cpu"))
    trainer.sampler.set_epoch(0)
    seen = [int(fit[i]) for i in trainer.sampler]
    trainer.train_epoch(0)
    weights = torch.cat([p.detach().flatten() for p in trainer.model.parameters()]).numpy()
    record = {
        "rank": rank,
        "world": world,
        "rows": seen,
        "fit_rows": [int(r) for r in fit],
        "weights_sha256": hashlib.sha256(weights.tobytes()).hexdigest(),
        "steps": trainer.steps_per_epoch,
    }
    (out / f"rank{rank}.json").write_text(json.dumps(record))
    torch.distributed.destroy_process_group()


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
