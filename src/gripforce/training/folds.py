"""K-fold assignment over the training trials (the paper's 1:10 cross-validation)."""

from __future__ import annotations

import numpy as np

__all__ = ["kfold"]


def kfold(n: int, k: int, seed: int) -> list[np.ndarray]:
    """``k`` disjoint, seeded, nearly equal folds of ``range(n)``, each sorted."""
    if n < k:
        raise ValueError(f"{n} trials cannot make {k} folds")
    perm = np.random.default_rng(seed).permutation(n)
    return [np.sort(part) for part in np.array_split(perm, k)]
