from types import SimpleNamespace

import numpy as np
import pytest

from gripforce.errors import ConfigError
from gripforce.training.config import TrainConfig
from gripforce.training.folds import part_kfold
from gripforce.training.run import RunPlan

PARTS = ["a"] * 40 + ["b"] * 25 + ["c"] * 20 + ["d"] * 10 + ["e"] * 10 + ["f"] * 5


def test_part_folds_never_split_a_part_and_balance_trials():
    folds = part_kfold(PARTS, 3, seed=0)
    assert sorted(np.concatenate(folds).tolist()) == list(range(len(PARTS)))
    names = [{PARTS[i] for i in f} for f in folds]
    assert all(not (x & y) for i, x in enumerate(names) for y in names[i + 1 :])  # a part sits in one fold
    assert sorted(len(f) for f in folds) == [35, 35, 40]  # greedy: 40 | 25 + 10 | 20 + 10 + 5
    assert [f.tolist() for f in part_kfold(PARTS, 3, seed=0)] == [f.tolist() for f in folds]
    with pytest.raises(ValueError, match="6 parts .* cannot make 7 part-wise folds"):
        part_kfold(PARTS, 7, seed=0)


def test_part_folds_choose_the_epoch_on_whole_parts_of_the_training_side():
    cache = SimpleNamespace(parts=PARTS)
    rows = np.arange(len(PARTS))
    cfg = TrainConfig(folds=2, fold_by="part", select_share=0.15)
    plan = RunPlan(cache, rows, part_kfold(PARTS, 2, seed=0), spec=None)
    for k in range(2):
        fit, select = plan.selection_split(k, cfg)
        _, held = plan.split(k)
        groups = [{PARTS[i] for i in r} for r in (fit, select, held)]
        assert not (groups[0] & groups[1]) and not (groups[0] & groups[2]) and not (groups[1] & groups[2])
        assert select.size >= 0.15 * (fit.size + select.size) and len(groups[0]) >= 2
    few = RunPlan(cache, rows, part_kfold(PARTS[:65], 2, seed=0), spec=None)  # two parts: one per fold
    with pytest.raises(ConfigError, match="at least 3 training parts"):
        few.selection_split(0, cfg)
