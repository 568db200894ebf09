"""K-fold assignment over the training trials (the paper's 1:10 cross-validation), by trial or
by part (group-wise: a fold's held-out trials come from parts its model never saw)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["kfold", "part_kfold"]


def kfold(n: int, k: int, seed: int) -> list[np.ndarray]:
    """``k`` disjoint, seeded, nearly equal folds of ``range(n)``, each sorted."""
    if n < k:
        raise ValueError(f"{n} trials cannot make {k} folds")
    perm = np.random.default_rng(seed).permutation(n)
    return [np.sort(part) for part in np.array_split(perm, k)]


def part_kfold(parts: Sequence[str], k: int, seed: int) -> list[np.ndarray]:
    """``k`` disjoint folds of ``range(len(parts))`` that never split a part: the parts, in a
    seeded order, largest first, each go to the fold with the fewest trials so far (scikit-learn's
    GroupKFold rule, written out here rather than adding scikit-learn for twelve lines)."""
    names, counts = np.unique(np.asarray(parts), return_counts=True)
    if names.size < k:
        raise ValueError(f"{names.size} parts ({', '.join(names)}) cannot make {k} part-wise folds")
    order = np.random.default_rng(seed).permutation(names.size)
    order = order[np.argsort(-counts[order], kind="stable")]
    sizes, members = np.zeros(k, dtype=np.int64), [[] for _ in range(k)]
    for i in order:
        j = int(np.argmin(sizes))
        members[j].append(names[i])
        sizes[j] += counts[i]
    where = np.asarray(parts)
    return [np.sort(np.flatnonzero(np.isin(where, m))) for m in members]
