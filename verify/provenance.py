"""Where a result came from: the git state of the repository holding a scenario.

Never fails a run: without git, outside a repository, or when git refuses (an unsafe
directory, a timeout) the state is None.
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

_TIMEOUT_S = 10.0


@functools.lru_cache(maxsize=None)
def git_state(directory: Path) -> dict | None:
    """{"commit": HEAD's SHA-1, "dirty": tracked or untracked changes in the work tree} of the
    repository holding ``directory``, or None when there is none to be read."""
    head = _git(directory, "rev-parse", "HEAD")
    status = None if head is None else _git(directory, "status", "--porcelain")
    if status is None:
        return None
    return {"commit": head.strip(), "dirty": bool(status.strip())}


def _git(directory: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(directory), *args], capture_output=True, text=True, timeout=_TIMEOUT_S)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None
