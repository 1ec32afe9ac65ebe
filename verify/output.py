"""Writing the run's artefacts safely: complete-or-nothing files with the user's usual mode.

Each file is written under a temporary name in its own directory and then renamed over the
target (``os.replace``), so a reader or a killed run never sees half a file and an existing
file is only ever replaced by a complete new one. Temporary names carry the writer's process
id (``.<stem>.adcs-tmp-<pid>-<token><suffix>``, keeping the suffix that numpy and matplotlib
read the format from); the first write into a directory removes such files whose process is
gone, the leftovers of a run that was killed mid-write.
"""

from __future__ import annotations

import os
import re
import secrets
from pathlib import Path
from typing import Callable

_TMP = re.compile(r"^\..+\.adcs-tmp-(\d+)-[0-9a-f]+")
_cleaned: set[Path] = set()


class OutputDirError(Exception):
    """--out or --report names a place the run cannot write to."""


def check_output_dir(out: Path) -> None:
    """Prove a file can be written in ``out`` (creatable if absent), before anything flies;
    the directories it had to create for the proof are removed again (a run refused later
    leaves nothing behind; the writers create them when they write)."""
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"--out {out}: exists and is not a directory; expected a directory to write results into")
    try:
        _probe_writable(out)
    except OSError as exc:
        raise OutputDirError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None


def safe_name(name: str) -> str:
    """``name`` usable as a file name: characters other than alphanumerics and ._- become _."""
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name)


def check_output_file(path: Path, option: str) -> None:
    """Prove ``path`` can be written (its directory creatable), before anything flies; as
    check_output_dir, nothing it creates is left."""
    if path.is_dir():
        raise OutputDirError(f"{option} {path}: is a directory; expected a file name")
    try:
        _probe_writable(path.parent, path.name)
    except OSError as exc:
        raise OutputDirError(f"{option} {path}: cannot write there ({exc.strerror or exc})") from None


def _probe_writable(directory: Path, name: str = "probe") -> None:
    """Create ``directory`` (and missing parents), write and remove a probe file in it, and
    remove the directories this created (OSError if any step fails)."""
    created = [d for d in (directory, *directory.parents) if not d.exists()]
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = _temp_name(directory / name)
        _create(probe)
        probe.unlink()
    finally:
        for d in created:  # deepest first
            try:
                d.rmdir()
            except OSError:  # not empty: something else (a concurrent run) writes there now
                break


def write_bytes(path: Path, data: bytes) -> None:
    """Replace ``path`` by a file holding ``data``."""
    write_with(path, lambda tmp: tmp.write_bytes(data))


def write_with(path: Path, writer: Callable[[Path], object]) -> None:
    """Let ``writer(tmp)`` write the file under a temporary name, then move it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path.parent)
    tmp = _temp_name(path)
    _create(tmp)
    try:
        writer(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def remove_stale_temporaries(directory: Path) -> list[Path]:
    """Remove this tool's temporary files in ``directory`` whose writing process no longer runs
    (once per directory and process); returns those removed."""
    directory = directory.resolve()
    if directory in _cleaned:
        return []
    _cleaned.add(directory)
    removed = []
    for entry in directory.iterdir():
        match = _TMP.match(entry.name)
        if match and not _alive(int(match.group(1))):
            try:
                entry.unlink()
                removed.append(entry)
            except OSError:
                pass
    return removed


def _temp_name(path: Path) -> Path:
    return path.with_name(f".{path.stem}.adcs-tmp-{os.getpid()}-{secrets.token_hex(4)}{path.suffix}")


def _create(tmp: Path) -> None:
    """Create ``tmp`` empty with mode 0666 less the umask (as any file the user makes);
    tempfile.mkstemp would make it 0600."""
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True
