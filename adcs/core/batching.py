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


def _is_tuple(x) -> bool:
    return isinstance(x, tuple) and hasattr(x, "_fields")


def per_member_leaves(batch, single, n_members: int):
    """Which arrays of a parameter tree (NamedTuples of arrays) are per member: those with
    shape (N, ...) in ``batch`` (built for N > 1 members) and (1, ...) in ``single`` (the same
    built for one). The result mirrors the tree with True/False leaves."""
    if _is_tuple(batch):
        return type(batch)(*(per_member_leaves(b, s, n_members) for b, s in zip(batch, single)))
    if isinstance(batch, np.ndarray) and isinstance(single, np.ndarray):
        return bool(n_members > 1 and batch.shape[:1] == (n_members,) and single.shape == (1,) + batch.shape[1:])
    return False


def stack_members(nominal, singles: list, mask, on_shared_change):
    """``nominal`` (a tree built for N members) with member k's rows taken from ``singles[k]``
    (the same tree built for that member alone) wherever ``mask`` says per member; every shared
    leaf of a single must equal the nominal's, else ``on_shared_change(k, field path)`` raises."""

    def walk(nom, parts, flags, where):
        if _is_tuple(nom):
            return type(nom)(*(walk(a, [p[i] for p in parts], flags[i], where + (nom._fields[i],)) for i, a in enumerate(nom)))
        if flags:
            out = np.array(nom, order="C")
            for k, p in enumerate(parts):
                out[k] = p[0]
            return out
        for k, p in enumerate(parts):
            same = np.array_equal(p, nom) if isinstance(nom, np.ndarray) else p == nom
            if not same:
                on_shared_change(k, ".".join(where))
        return nom

    return walk(nominal, singles, mask, ())


def take_members(tree, mask, lo: int, hi: int):
    """Members lo..hi-1 of a parameter tree: per-member arrays sliced (as writable copies), shared ones as they are."""
    if _is_tuple(tree):
        return type(tree)(*(take_members(a, m, lo, hi) for a, m in zip(tree, mask)))
    return np.array(tree[lo:hi], order="C") if mask else tree
