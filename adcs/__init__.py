"""adcs: the shared attitude simulator of adcs-verify (dynamics, environment, models, flight software)."""

from importlib.metadata import PackageNotFoundError, version as _version

from adcs.core.jit_cache import configure_numba_cache

try:
    __version__ = _version("adcs-verify")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

configure_numba_cache()
