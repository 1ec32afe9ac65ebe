"""Where numba keeps compiled kernels, keyed by the package's own source.

numba's on-disk cache is invalidated only when the file of the cached function itself
changes; a kernel in adcs/fly/simulation.py that inlines a model from adcs/dynamics.py would be
loaded stale after an edit (or an upgrade) that touched only adcs/dynamics.py (seen: an edit
to the RK4 step was silently ignored). Keying the cache directory by a hash of every module
of the package makes any source change start from a clean cache. Must run before any
``@njit(cache=True)`` decorator in the package executes.

Where: ``$NUMBA_CACHE_DIR/adcs-verify/<fingerprint>/`` when NUMBA_CACHE_DIR is given, else
``$XDG_CACHE_HOME/adcs-verify/numba/<fingerprint>/`` (``~/.cache`` without XDG_CACHE_HOME). A
pinned NUMBA_CACHE_DIR chooses the place, never the key: used as the cache directory itself,
it loaded the stale kernel after an edit to a module the kernel inlines (issue 25). The
``adcs-verify`` level keeps the pruning below away from whatever else shares that directory.

Results derived from the sources besides the kernels (the controller designs,
adcs.fsw.design.cached_design) live in subdirectories of the same directory
(derived_cache_dir), so they share its invalidation and its pruning.

Bounded: each process marks its fingerprint directory as used (its mtime) and removes the
directories of other fingerprints beyond the KEEP_OTHER most recently used, except any used
within the last IN_USE_S seconds (another checkout or version may be running from it now).
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import time
from contextlib import contextmanager
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]  # adcs/
KEEP_OTHER = 2  # fingerprint directories of other sources kept besides the current one
IN_USE_S = 3600.0  # a directory used this recently is never removed


def source_fingerprint() -> str:
    """SHA-256 (first 16 hex digits) over the paths and bytes of the package's .py files (read
    once per process)."""
    return tree_fingerprint(PACKAGE_ROOT)


@functools.lru_cache(maxsize=None)
def tree_fingerprint(root: Path) -> str:
    """SHA-256 (first 16 hex digits) over the relative paths and bytes of the .py files under ``root``."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """The directory holding one fingerprint directory per source version (module docstring)."""
    pinned = os.environ.get("NUMBA_CACHE_DIR")
    if pinned:
        return Path(pinned) / "adcs-verify"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "adcs-verify" / "numba"


def configure_numba_cache() -> None:
    """Point numba at this source version's fingerprint directory, mark it used, prune others."""
    import numba.core.config as numba_config

    base = cache_base()
    current = base / source_fingerprint()
    try:
        current.mkdir(parents=True, exist_ok=True)
        os.utime(current)
        prune_fingerprints(base, keep=current)
    except OSError:  # an unwritable cache costs compilation time, never the run
        pass
    numba_config.CACHE_DIR = str(current)


def derived_cache_dir(name: str) -> Path | None:
    """The subdirectory ``name`` of the kernel cache directory, for other results derived from
    this checkout's sources (None if numba has no cache directory). The directory is keyed by
    the sources (configure_numba_cache, also under a pinned NUMBA_CACHE_DIR); results stored
    there key themselves by source_fingerprint() as well (the key of adcs.core.derived_cache)."""
    import numba.core.config as numba_config

    return Path(numba_config.CACHE_DIR) / name if numba_config.CACHE_DIR else None


def prune_fingerprints(base: Path, keep: Path, *, now: float | None = None) -> list[Path]:
    """Remove stale fingerprint directories under ``base``; returns those removed."""
    now = time.time() if now is None else now
    others = []
    for entry in base.iterdir():
        if entry != keep and entry.is_dir():
            try:
                others.append((entry.stat().st_mtime, entry))
            except FileNotFoundError:  # removed by a concurrent process
                continue
    others.sort(reverse=True)
    removed = []
    for mtime, entry in others[KEEP_OTHER:]:
        if now - mtime > IN_USE_S:
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


def kernel_is_cached(source: Path, function: str) -> bool:
    """Whether numba has an on-disk index for ``function`` of the module file ``source`` (e.g.
    the frame loop's, adcs.fly.simulation.FrameLoop.is_cached), in the subdirectory numba files
    that file's kernels under."""
    import numba.core.config as numba_config
    from numba.core.caching import _CacheLocator

    root = Path(numba_config.CACHE_DIR) / _CacheLocator.get_suitable_cache_subpath(str(source))
    return root.is_dir() and any(root.glob(f"{source.stem}.{function}-*.nbi"))


@contextmanager
def compiled_once(source: Path, dispatcher):
    """Around a call of ``dispatcher`` (a cached kernel of the module file ``source``): when
    neither this process nor numba's on-disk cache holds it yet, hold an exclusive lock on
    ``<source>.compile.lock`` for the call, so that processes started at once on a cold cache
    compile it once: the first compiles and saves it, the others wait, then load it (two cold
    processes on two cores compiled it twice, about 90 s of CPU each). The operating system
    releases the lock of a process that dies. Without the lock (no ``fcntl``, or a directory
    that cannot hold the file) each process compiles on its own: a run never fails for it."""
    if dispatcher.signatures or kernel_is_cached(source, dispatcher.__name__):
        yield
        return
    try:
        import fcntl

        handle = open(source.with_suffix(".compile.lock"), "a")
    except (ImportError, OSError):
        yield
        return
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX)
        except OSError:  # a file system without locks
            pass
        yield
