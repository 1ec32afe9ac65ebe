"""Cached verification results: a run whose inputs all match a stored one is not flown again.

The key (:func:`run_key`) is a dict of everything that decides a run's results and artefacts:
the scenario (its path as given, recorded in signals.npz, and its bytes), every file it names
(requirement files, the open-loop CSV, the packaged TLE catalogue), the options that change
a flight (run seed, campaign members, --member), the tool version, the fingerprints of the adcs and verify sources and the
versions of Python, numpy and numba. A new option that changes a flight is one more entry.
The SHA-256 of its canonical JSON names the entry.

An entry is one uncompressed ZIP file, ``<root>/<hash>.zip`` (root: ``$ADCS_VERIFY_RESULT_CACHE``,
else ``$XDG_CACHE_HOME/adcs-verify/results``; ``ADCS_VERIFY_RESULT_CACHE=off`` disables the
cache), holding ``record.json`` (the key, every member's verdicts, the run's other flown fields:
findings, signals_members, member_parameters) and what the flight produced for the run
directory: ``signals.npz`` and ``thrust_events.csv`` when the run had ``--out``, the figures
when it had ``--out`` or ``--report`` (a campaign's chunk checkpoints are not kept). A lookup that needs more than
an entry holds is a miss; the new flight replaces the entry. Entries are written under a
temporary name and renamed into place, so concurrent jobs need no lock and never read half an
entry; an unreadable entry, or one whose record disagrees with its key, is ignored.

Bounded: a hit marks its entry used (mtime); after each store the least recently used entries
beyond ``MAX_BYTES`` in all are removed, and temporary files of killed writers older than an
hour (:func:`prune`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import platform
import secrets
import shutil
import zipfile
from datetime import datetime, timezone
from pathlib import Path

import numba
import numpy as np

import adcs
import verify
from adcs.core.jit_cache import source_fingerprint, tree_fingerprint
from adcs.fly.run import file_sha256
from adcs.scenario.calibration_files import calibration_files
from verify.output import write_with
from verify.verdicts import BatchVerdict, Verdict

FORMAT = "adcs-verify result cache 1"
MAX_BYTES = 2 * 2**30  # the store's size at most (least recently used entries go first)
STALE_TMP_S = 3600.0
FIGURES = "figures/"  # ZIP folder of the figures; the flight files sit at the top


def cache_root() -> Path | None:
    """Where entries live, or None when the cache is off."""
    explicit = os.environ.get("ADCS_VERIFY_RESULT_CACHE")
    if explicit == "off":
        return None
    if explicit:
        return Path(explicit)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "adcs-verify" / "results"


def named_files(scenario_path: Path, scenario) -> dict[str, Path]:
    """{name as the scenario writes it: path} of every file the scenario names."""
    base = Path(scenario_path).parent
    files = {ref.file: (base / ref.file).resolve() for ref in scenario.requirements}
    csv_name = getattr(scenario.flight_software.controller, "csv", None)
    if csv_name:
        files[csv_name] = (base / csv_name).resolve()
    files.update(calibration_files(scenario_path))
    orbit = getattr(scenario.environment, "orbit", None)
    if getattr(orbit, "tle_name", None):
        from adcs.environment.tle_catalog import CATALOGUE

        files[f"adcs:data/tle/{CATALOGUE}"] = Path(adcs.__file__).parent / "data" / "tle" / CATALOGUE
    return files


def run_key(scenario_path: Path, scenario, **options) -> dict:
    """Everything a run's results depend on (module docstring); ``options``: those of the
    command line that change the flight or its evaluation, by name."""
    return {
        "format": FORMAT,
        "tool_version": adcs.__version__,
        "adcs_source": source_fingerprint(),
        "verify_source": _verify_fingerprint(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scenario": str(scenario_path),
        "scenario_sha256": file_sha256(scenario_path),
        "files": {name: file_sha256(path) for name, path in sorted(named_files(scenario_path, scenario).items())},
        "options": options,
    }


def key_hash(key: dict) -> str:
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


@dataclasses.dataclass(frozen=True)
class Entry:
    """A stored run, read from ``path``."""

    path: Path
    results: list[BatchVerdict]
    fields: dict  # the run's other flown fields (verify.cli)
    stored_utc: str
    flight_files: list[str]
    figure_names: list[str] | None

    def figures(self) -> dict[str, bytes]:
        with zipfile.ZipFile(self.path) as archive:
            return {name: archive.read(FIGURES + name) for name in self.figure_names or []}

    def extract_flight_files(self, run_dir: Path) -> None:
        """Write the stored signals.npz (and thrust_events.csv) into ``run_dir``, each atomically."""
        with zipfile.ZipFile(self.path) as archive:
            for name in self.flight_files:
                def copy(tmp: Path, name=name) -> None:
                    with archive.open(name) as src, open(tmp, "wb") as dst:
                        shutil.copyfileobj(src, dst, 1 << 20)

                write_with(run_dir / name, copy)


def load(root: Path, key: dict, *, signals: bool, figures: bool) -> Entry | None:
    """The entry stored under ``key`` if it holds the signals and figures asked for; None
    otherwise (absent, unreadable, corrupted or lacking them)."""
    path = root / f"{key_hash(key)}.zip"
    try:
        with zipfile.ZipFile(path) as archive:
            if archive.testzip() is not None:  # every member's CRC
                return None
            record = json.loads(archive.read("record.json"))
        if record["key"] != key or (signals and "signals.npz" not in record["flight_files"]) or (figures and record["figures"] is None):
            return None
        results = [BatchVerdict([Verdict(**m) for m in batch["members"]], None if batch["criterion"] is None else tuple(batch["criterion"]))
                   for batch in record["results"]]
        os.utime(path)  # used: the last to be pruned
        return Entry(path, results, record["fields"], record["stored_utc"], record["flight_files"], record["figures"])
    except (OSError, zipfile.BadZipFile, ValueError, KeyError, TypeError):
        return None


def store(root: Path, key: dict, results: list[BatchVerdict], fields: dict,
          figures: dict[str, bytes] | None, flight_files: dict[str, Path]) -> Path:
    """Write the entry for ``key`` (replacing any); ``fields``: JSON-able run fields;
    ``flight_files``: {name in the run directory: path}."""
    record = {
        "key": key,
        "stored_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "results": [{"members": [_verdict_dict(m) for m in batch.members], "criterion": batch.criterion} for batch in results],
        "fields": fields,
        "flight_files": sorted(flight_files),
        "figures": None if figures is None else sorted(figures),
    }
    root.mkdir(parents=True, exist_ok=True)
    path = root / f"{key_hash(key)}.zip"
    tmp = root / f".{path.stem}.tmp-{os.getpid()}-{secrets.token_hex(4)}.zip"
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as archive:
            archive.writestr("record.json", json.dumps(record, default=_plain))
            for name, source in flight_files.items():
                archive.write(source, name)
            for name, png in (figures or {}).items():
                archive.writestr(FIGURES + name, png)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    prune(root)
    return path


def prune(root: Path, *, max_bytes: float = MAX_BYTES, now: float | None = None) -> list[Path]:
    """Remove the least recently used entries beyond ``max_bytes`` in all, and stale temporary
    files; returns what was removed (a file a concurrent job removed first is skipped)."""
    import time

    now = time.time() if now is None else now
    entries, removed = [], []
    for path in root.iterdir():
        try:
            st = path.stat()
        except FileNotFoundError:
            continue
        if path.name.startswith(".") and ".tmp-" in path.name:
            if now - st.st_mtime > STALE_TMP_S:
                path.unlink(missing_ok=True)
                removed.append(path)
        elif path.suffix == ".zip":
            entries.append((st.st_mtime, st.st_size, path))
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries):  # oldest use first
        if total <= max_bytes:
            break
        path.unlink(missing_ok=True)
        removed.append(path)
        total -= size
    return removed


def _verdict_dict(v: Verdict) -> dict:
    """A member's verdict without its evidence (what the plots needed; they are stored drawn)."""
    return {f.name: getattr(v, f.name) for f in dataclasses.fields(v) if f.name != "evidence"}


def _plain(x):
    """numpy scalars as Python numbers (json.dumps' fallback)."""
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"cannot store {type(x).__name__} in the result cache")


def _verify_fingerprint() -> str:
    """The verify package's sources, as adcs.core.jit_cache fingerprints adcs's."""
    return tree_fingerprint(Path(verify.__file__).resolve().parent)
