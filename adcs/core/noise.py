"""Reproducible noise inside the frame loop: counter-based draws keyed by (seed, member, stream, counter).

A draw is a pure function of its key and counter, not of a generator's history, so member m of
a batch of any size, flown on any number of threads, draws exactly what its single run draws:

    key_m          = mix(mix(seed) + m)                          (member_key; m = member index)
    u(key, s, c)   = (mix(mix(key ^ mix(s)) + c gamma) >> 11 + 0.5) 2^-53    in (0, 1)
    n(key, s, c)   = sqrt(-2 ln u1) cos(2 pi u2),  u1 = u(.., 2c), u2 = u(.., 2c + 1)   (Box-Muller)

``mix`` is the SplitMix64 finaliser (Steele, Lea & Flood, "Fast splittable pseudorandom number
generators", OOPSLA 2014; the constants of Vigna's splitmix64.c), a bijection of 64-bit words
with full avalanche; ``c gamma`` (gamma = 0x9E3779B97F4A7C15, the golden-ratio increment) makes
the counters of one stream exactly SplitMix64's own sequence from the state mix(key ^ mix(s)).
Counter-based generation with it is the construction of Salmon et al.,
"Parallel random numbers: as easy as 1, 2, 3" (SC 2011), with a weaker but ample mixer here
(noise for sensor models, not cryptography). Each model draws from its own stream ``s`` (a
constant in its module) and numbers its draws by frame and component, so adding a model never
shifts another model's noise. Why by hand: numpy's generators cannot be called from numba
kernels, and numba's own ``np.random`` keeps one state per thread, which would make a member's
noise depend on the batch's thread scheduling.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True, inline="always")
def mix(z):
    """SplitMix64: z += golden gamma, then the two xor-shift-multiply rounds (uint64)."""
    z = uint64(z) + _GOLDEN
    z = (z ^ (z >> uint64(30))) * _M1
    z = (z ^ (z >> uint64(27))) * _M2
    return z ^ (z >> uint64(31))


def member_keys(seed: int, members) -> np.ndarray:
    """(N,) uint64 keys of the given member indices under the run seed (module docstring)."""
    seed_word = int(seed) % 2**64
    return np.array([int(mix(np.uint64((int(mix(np.uint64(seed_word))) + int(m)) % 2**64))) for m in members], dtype=np.uint64)


@njit(cache=True, inline="always")
def uniform(key, stream, counter):
    """A uniform draw in the open interval (0, 1)."""
    z = mix(mix(uint64(key) ^ mix(uint64(stream))) + uint64(counter) * _GOLDEN)
    return ((z >> uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def normal(key, stream, counter):
    """A standard normal draw (Box-Muller on two uniforms)."""
    u1 = uniform(key, stream, uint64(2) * uint64(counter))
    u2 = uniform(key, stream, uint64(2) * uint64(counter) + uint64(1))
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
