"""Quantitative (robustness) semantics of discrete-time signal temporal logic on the run's grid.

The robustness rho of a formula at sample i is a signed distance from violation, in the unit of
the signal (Donze and Maler 2010; Fainekos and Pappas 2009): positive when the formula holds,
and the larger, the more it holds.
- predicate  x <= c : rho(i) = c - x(i);   x >= c : rho(i) = x(i) - c
- always     G_[a,b] phi : rho(i) = min of rho_phi(j) over samples j in [i + a, i + b]
- eventually F_[a,b] phi : rho(i) = max of rho_phi(j) over samples j in [i + a, i + b]
- not phi : -rho_phi;  phi and psi : min;  phi or psi : max
[a, b] are whole numbers of samples (the recording period), 0 <= a <= b. At the run's end a
window is cut at the last sample (only the samples that exist count; this is rtamt's discrete-
time offline semantics, tested against it); a window with no sample left is vacuous: +inf for
``always``, -inf for ``eventually``. A NaN sample (a sensor drop-out) is ignored by min and max
(it neither satisfies nor violates).

Written here rather than taken from rtamt: rtamt evaluates a parsed specification one formula at
a time in pure Python (milliseconds per thousand samples); the verifier needs vectorised
operators over (T,) arrays inside its metrics. rtamt is the test oracle (tests/test_temporal_oracle.py).
"""

from __future__ import annotations

import numpy as np


def predicate(x: np.ndarray, comparison: str, c: float) -> np.ndarray:
    """rho of x <= c (or <) is c - x; of x >= c (or >) is x - c."""
    x = np.asarray(x, dtype=float)
    return c - x if comparison in ("<=", "<") else x - c


def always(rho: np.ndarray, a: int, b: int) -> np.ndarray:
    """rho of G_[a,b] at every sample: the minimum over the samples [i + a, i + b] (cut at the end)."""
    return _sliding(np.asarray(rho, dtype=float), a, b, np.fmin, np.inf)


def eventually(rho: np.ndarray, a: int, b: int) -> np.ndarray:
    """rho of F_[a,b] at every sample: the maximum over the samples [i + a, i + b] (cut at the end)."""
    return _sliding(np.asarray(rho, dtype=float), a, b, np.fmax, -np.inf)


def always_over(rho: np.ndarray, mask: np.ndarray) -> float:
    """rho of "always, in the window": the minimum over the samples where ``mask`` (+inf if none)."""
    values = np.asarray(rho, dtype=float)[np.asarray(mask, dtype=bool)]
    values = values[~np.isnan(values)]
    return float(values.min()) if values.size else np.inf


def eventually_over(rho: np.ndarray, mask: np.ndarray) -> float:
    """rho of "eventually, in the window": the maximum over the samples where ``mask`` (-inf if none)."""
    return -always_over(-np.asarray(rho, dtype=float), mask)


def _sliding(rho: np.ndarray, a: int, b: int, combine, identity: float) -> np.ndarray:
    """combine over the forward windows [i + a, i + b] for every i, in O(T) (van Herk / Gil-Werman:
    per block of w = b - a + 1 samples a running combine forward and one backward; a window
    spans at most two blocks, the backward value at its start and the forward value at its end).
    NaN samples are treated as the identity (fmin/fmax ignore them)."""
    if not 0 <= a <= b:
        raise ValueError(f"a window [a, b] = [{a}, {b}] needs 0 <= a <= b")
    n, w = rho.size, b - a + 1
    # samples i + a .. i + b for i < n; past the end: the identity (the window is cut there)
    blocks = -(-(n + b) // w)
    padded = np.full(blocks * w, identity)
    padded[:n] = np.where(np.isnan(rho), identity, rho)
    padded = padded.reshape(blocks, w)
    forward = combine.accumulate(padded, axis=1).ravel()
    backward = combine.accumulate(padded[:, ::-1], axis=1)[:, ::-1].ravel()
    start = np.arange(n) + a
    return combine(backward[start], forward[start + w - 1])
