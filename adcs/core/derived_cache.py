"""Set-up results kept beside the compiled kernels, so that a warm run need not import what made them.

Some of a run's set-up costs more than its result is worth recomputing: a controller design
needs scipy.signal (about 0.6 s to import on the reference 2-core machine: it brings
scipy.stats, interpolate, optimize, ...), the wheels' torque-loop discretisation a 400 001-point
step response (0.04 s), the geomagnetic field along the orbit ppigrf and pandas (about 0.5 s
per two-orbit field, adcs.environment.magfield), the thrust guidance's shift angles scipy.stats
(0.5 s, adcs.fsw.thrust_guidance). Each result is a pure function of a few numbers (or of an
array named by its SHA-256), so
``cached(kind, inputs, compute)`` stores it on first use and later runs load it (well under a
millisecond) without importing or computing what made it. The store is the kernel cache's directory
(adcs.core.jit_cache.derived_cache_dir), keyed by the package's sources and pruned with it; the key
of an entry is a hash of ``kind``, the inputs written out exactly (floats by every bit) and the
numpy, scipy and adcs source versions, and the entry repeats that text, so a loaded value is
the one ``compute`` returned for exactly these inputs, bit for bit. A missing, truncated or
unreadable entry, or an unwritable cache, only costs the computation.

Bounded: within :func:`lookup_only` (a Monte Carlo member's own set-up, adcs.fly.build)
entries are read but never written, so a campaign of dispersed members adds nothing to the
store, nor does a streamed run's segment (adcs.fly.segments); only nominal set-ups, a handful
per scenario, are kept.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import os
import pickle
import secrets
from pathlib import Path
from typing import Callable, TypeVar

import numpy as np

T = TypeVar("T")

_STORE = contextvars.ContextVar("adcs_derived_cache_store", default=True)


@contextlib.contextmanager
def lookup_only():
    """Within it, :func:`cached` reads stored entries but stores none (module docstring)."""
    token = _STORE.set(False)
    try:
        yield
    finally:
        _STORE.reset(token)


def key_text(value) -> str:
    """An exact, canonical text of one input: floats by their hex form (every bit), integers in
    full, arrays by shape and float64 bytes, sequences and mappings element by element."""
    if value is None or isinstance(value, (bool, str)):
        return repr(value)
    if isinstance(value, (int, np.integer)):
        return f"int {int(value)}"
    if isinstance(value, (float, np.floating)):
        return float(value).hex()
    if isinstance(value, dict):
        return "{" + ", ".join(f"{name}: {key_text(v)}" for name, v in sorted(value.items())) + "}"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(key_text(v) for v in value) + ")"
    a = np.ascontiguousarray(value, dtype=float)
    return f"array{a.shape}:{a.tobytes().hex()}"


def _versions() -> str:
    import scipy  # its top level only (about 1 ms): the version of what computed the results

    from adcs.core.jit_cache import source_fingerprint

    return f"numpy {np.__version__}, scipy {scipy.__version__}, adcs {source_fingerprint()}"


def cache_dir() -> Path | None:
    """Where the entries live (None: no cache directory configured)."""
    from adcs.core.jit_cache import derived_cache_dir

    return derived_cache_dir("derived")


def cached(kind: str, inputs, compute: Callable[[], T]) -> T:
    """compute() (a pure function of ``inputs``), from the cache when these inputs of this
    ``kind`` were computed before by the same versions, else computed and stored. An exception
    of compute() propagates and nothing is stored; inputs that have no exact text (key_text
    raises) are computed every time."""
    directory = cache_dir()
    try:
        text = f"{kind}\n{key_text(inputs)}\n{_versions()}"
    except (TypeError, ValueError):  # inputs compute() itself rejects, with its own message
        text = None
    if directory is None or text is None:
        return compute()
    path = directory / f"{kind}-{hashlib.sha256(text.encode()).hexdigest()[:32]}.pickle"
    try:
        # pickle: the cache is the user's own, as trusted as numba's kernel cache beside it (also pickles)
        entry = pickle.loads(path.read_bytes())
        if isinstance(entry, dict) and entry.get("key") == text:
            return entry["value"]
    except Exception:  # noqa: BLE001 - missing, truncated, unreadable or from another version: compute
        pass
    value = compute()
    if _STORE.get():
        _store(path, {"key": text, "value": value})
    return value


def _store(path: Path, entry: dict) -> None:
    """Write under a temporary name and rename over ``path`` (a concurrent reader sees the
    whole entry or none); a cache that cannot be written costs time, never the run."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}-{secrets.token_hex(4)}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_bytes(pickle.dumps(entry, protocol=pickle.HIGHEST_PROTOCOL))
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
