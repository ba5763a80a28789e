"""numba record arrays made from configurations and checked when handed in: the few lines every component
that keeps its per-wheelchair state, or reads its constants, as records shares."""

from __future__ import annotations

import numpy as np

from lad.core.errors import ConfigError


def config_record(dtype: np.dtype, config) -> np.ndarray:
    """The ``(1,)`` record array of ``dtype`` holding ``config``'s attributes of the same names."""
    record = np.zeros(1, dtype)
    record[0] = tuple(getattr(config, name) for name in dtype.names)
    return record


def state_records(dtype: np.dtype, batch_size: int, state: np.ndarray | None, owner: str) -> np.ndarray:
    """``state``, checked to be a ``(batch_size,)`` record array of ``dtype`` (a :class:`ConfigError` naming
    ``owner`` otherwise), or a fresh zeroed one when ``state`` is None."""
    if state is None:
        return np.zeros(int(batch_size), dtype)
    if not isinstance(state, np.ndarray) or state.dtype != dtype or state.shape != (int(batch_size),):
        raise ConfigError(owner, "state", getattr(state, "dtype", type(state).__name__),
                          f"a ({int(batch_size)},) record array of dtype {dtype}")
    return state
