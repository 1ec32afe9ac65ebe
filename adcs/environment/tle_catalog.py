"""Packaged TLE catalogue: read a named two-line element set from adcs/data/tle/gnb.tle.

The file is three-line format (name, line 1, line 2); provenance in adcs/data/tle/README.md.
Lookup is by the full name line or a unique case-insensitive prefix of it.
"""

from __future__ import annotations

from importlib.resources import files

__all__ = ["CATALOGUE", "list_tles", "load_tle"]

CATALOGUE = "gnb.tle"


def _entries(catalogue: str = CATALOGUE) -> list[tuple[str, str, str]]:
    text = files("adcs").joinpath("data", "tle", catalogue).read_text(encoding="ascii")
    lines = [ln.rstrip() for ln in text.splitlines() if ln.strip()]
    entries = []
    i = 0
    while i < len(lines):
        if lines[i].startswith("1 ") and i + 1 < len(lines) and lines[i + 1].startswith("2 "):
            entries.append(("", lines[i], lines[i + 1]))
            i += 2
        elif i + 2 < len(lines) and lines[i + 1].startswith("1 ") and lines[i + 2].startswith("2 "):
            entries.append((lines[i].strip(), lines[i + 1], lines[i + 2]))
            i += 3
        else:
            raise ValueError(f"{catalogue}: line {i + 1} ({lines[i]!r}) is neither a name nor a TLE line 1")
    return entries


def list_tles(catalogue: str = CATALOGUE) -> list[str]:
    """Names of the element sets in the catalogue, in file order."""
    return [name for name, _, _ in _entries(catalogue)]


def load_tle(name: str, catalogue: str = CATALOGUE) -> tuple[str, str, str]:
    """(name, line1, line2) of the set whose name is ``name`` or starts with it (case-insensitive)."""
    entries = _entries(catalogue)
    key = name.strip().casefold()
    exact = [e for e in entries if e[0].casefold() == key]
    if len(exact) == 1:
        return exact[0]
    matches = [e for e in entries if e[0].casefold().startswith(key)]
    if len(matches) == 1:
        return matches[0]
    names = [e[0] for e in (matches or entries)]
    what = "is ambiguous; it matches" if matches else "matches none of"
    raise ValueError(f"tle_name={name!r} {what}: {names}")
