"""The leading batch axis: per-member parameter arrays from one member's values.

Every model's ``from_config`` returns its parameter tuple with arrays of shape (N, ...);
member rows can then be replaced (Monte Carlo dispersions). Arrays are writable C-contiguous
float64 copies: numba compiles read-only or non-contiguous arrays as separate types, which
would compile the frame loop twice.
"""

from __future__ import annotations

import numpy as np


def batched(a, n_members: int) -> np.ndarray:
    """(N,) + shape(a): ``a`` repeated for every member, as a writable copy."""
    a = np.asarray(a, dtype=np.float64)
    return np.array(np.broadcast_to(a, (n_members,) + a.shape), order="C")


def shared(a) -> np.ndarray:
    """An array shared by the batch (time grids, schedules), as a writable C-contiguous copy."""
    return np.array(a, dtype=np.float64, order="C")
