"""Seeded randomness plumbing: every random component takes a ``numpy.random.Generator``."""

from __future__ import annotations

import numpy as np

SeedLike = int | np.random.Generator | np.random.SeedSequence | None


def make_rng(seed: SeedLike) -> np.random.Generator:
    """Return a Generator for ``seed``; a Generator passes through unchanged (it is not copied).

    ``None`` gives fresh OS entropy, which is never what a reproducible experiment wants: pass a seed.
    """
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def spawn_rngs(seed: SeedLike, n: int) -> list[np.random.Generator]:
    """``n`` independent Generators derived from ``seed`` (e.g. one per wheelchair of a batch)."""
    if isinstance(seed, np.random.Generator):
        return list(seed.spawn(n))
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]
