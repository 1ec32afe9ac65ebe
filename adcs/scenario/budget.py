"""Up-front size limits of one run: refuse a scenario whose recording would not fit in memory or
whose substep count is absurd, before anything is computed.

Memory estimate (bytes) of a run of N members and T frame samples, measured with the resident
set size of whole CLI runs on this package (Linux, numpy 2.4): about 320 MB of imported
libraries, then per sample and member ``BYTES_PER_RECORDED_FLOAT`` (12) bytes per value the
kernel records (the record, the derived signals built from it and transient copies: 540 B per
sample with three wheels, measured 550 B), plus, for an orbit run, ``ENVIRONMENT_BASE_BYTES``
(the field model's working arrays; it is evaluated in chunks, so they do not grow with the run)
and ``ENVIRONMENT_BYTES_PER_SAMPLE`` for the environment timeline. Conservative: a 2-day orbit
run estimates 784 MB and peaked at 594 MB.
"""

from __future__ import annotations

import math
import os

from adcs.stages import record_floats_per_sample, recorded_stages

BASE_BYTES = 320e6
BYTES_PER_RECORDED_FLOAT = 12.0
ENVIRONMENT_BASE_BYTES = 300e6
ENVIRONMENT_BYTES_PER_SAMPLE = 400.0
#: default memory budget of one run; ADCS_VERIFY_MEMORY_GIB overrides it
DEFAULT_MEMORY_GIB = 8.0
#: RK4 substeps per control frame at most (1 ms steps in a 100 s frame)
MAX_SUBSTEPS_PER_FRAME = 100_000


def memory_budget_bytes() -> float:
    """The budget in bytes: ADCS_VERIFY_MEMORY_GIB if set to a positive number, else the default."""
    text = os.environ.get("ADCS_VERIFY_MEMORY_GIB", "")
    try:
        gib = float(text)
    except ValueError:
        gib = DEFAULT_MEMORY_GIB
    if not (math.isfinite(gib) and gib > 0):
        gib = DEFAULT_MEMORY_GIB
    return gib * 2**30


def estimate_run_bytes(
    n_members: int, n_samples: float, n_wheels: int, optional_stages: set[str], shared_bytes_per_sample: float = 0.0
) -> float:
    """Estimated peak memory of a run (module docstring); ``n_samples`` may be astronomically
    large. ``optional_stages``: the optional stages present (adcs.stages.OPTIONAL_STAGES,
    "environment" among them). ``shared_bytes_per_sample``: other precomputed arrays shared by
    the batch (e.g. the albedo cells the sun sensors see, adcs.environment.albedo: 32 B per kept cell)."""
    environment = "environment" in optional_stages
    floats = record_floats_per_sample(n_wheels, recorded_stages(optional_stages))
    per_sample = BYTES_PER_RECORDED_FLOAT * floats * n_members + shared_bytes_per_sample
    base = BASE_BYTES
    if environment:
        base += ENVIRONMENT_BASE_BYTES
        per_sample += ENVIRONMENT_BYTES_PER_SAMPLE
    return base + per_sample * n_samples


def human_bytes(n: float) -> str:
    """1.2 GiB, 7.3 TiB, ..."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError("unreachable")
