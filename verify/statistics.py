"""Campaign statistics: the pass probability's Clopper-Pearson interval and a requirement's
statistical criterion.

Clopper & Pearson (Biometrika 26, 1934): for k passes in n independent members the exact
two-sided interval at confidence c is

    lo = B^-1((1 - c) / 2; k, n - k + 1),    hi = B^-1((1 + c) / 2; k + 1, n - k)

(B^-1 the beta quantile; lo = 0 for k = 0, hi = 1 for k = n), and the one-sided lower bound
at confidence c is B^-1(1 - c; k, n - k + 1). A criterion ``probability: p, confidence: c``
holds when that lower bound reaches p: with every member passing it needs
n >= ln(1 - c) / ln(p) members (299 for p = 0.99, c = 0.95). scipy.stats.binomtest computes
both ("exact" method).
"""

from __future__ import annotations

import math


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The exact two-sided interval of the pass probability from ``k`` passes in ``n``."""
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="exact")
    return float(ci.low), float(ci.high)


def lower_bound(k: int, n: int, confidence: float) -> float:
    """The one-sided lower confidence bound of the pass probability."""
    from scipy.stats import binomtest

    return float(binomtest(k, n, alternative="greater").proportion_ci(confidence_level=confidence, method="exact").low)


def members_needed(probability: float, confidence: float) -> int:
    """The fewest members, all passing, that establish ``probability`` at ``confidence``."""
    return math.ceil(math.log(1.0 - confidence) / math.log(probability)) if probability < 1.0 else math.inf
