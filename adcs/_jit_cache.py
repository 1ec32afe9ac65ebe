"""Where numba keeps compiled kernels, keyed by the package's own source.

numba's on-disk cache is invalidated only when the file of the cached function itself
changes; a kernel in adcs/simulation.py that inlines a model from adcs/dynamics.py would be
loaded stale after an edit (or an upgrade) that touched only adcs/dynamics.py (seen: an edit
to the RK4 step was silently ignored). Keying the cache directory by a hash of every module
of the package makes any source change start from a clean cache. Must run before any
``@njit(cache=True)`` decorator in the package executes; an explicit NUMBA_CACHE_DIR wins.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def source_fingerprint() -> str:
    """SHA-256 (first 16 hex digits) over the paths and bytes of the package's .py files."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def configure_numba_cache() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba.core.config as numba_config

    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "adcs-verify" / "numba"
    numba_config.CACHE_DIR = str(base / source_fingerprint())


def kernel_is_cached(qualified_name: str) -> bool:
    """Whether numba has an on-disk index for ``module.function`` of this package (e.g.
    'simulation._fly_batch'), in the subdirectory numba files this checkout's sources under."""
    import numba.core.config as numba_config
    from numba.core.caching import _CacheLocator

    module = qualified_name.split(".")[0]
    source = Path(__file__).resolve().parent / f"{module}.py"
    root = Path(numba_config.CACHE_DIR) / _CacheLocator.get_suitable_cache_subpath(str(source))
    return root.is_dir() and any(root.glob(f"{qualified_name}-*.nbi"))
