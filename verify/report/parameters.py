"""Every effective parameter value of a scenario: where it is written and what its comment says.

Leaves of the validated scenario (``model_dump(mode="json")``): dicts flatten with ".", lists of
mappings with "[i]"; any other list (a vector, a matrix, a list of names) is one leaf. ``line``
is the 1-based line of the leaf's key in the YAML file (from the loader's marks), None for a
default the file does not write. A key a merge (``<<: *anchor``) inherits has the anchor's line,
and so its comment: an inherited value carries the anchor's assumption. ``comment`` is the text
after ``#`` on that line or, when there is none, the contiguous full-line comments directly
above it; the file's header (a comment block starting on line 1) belongs to no key.
``assumption``: that comment contains ``ASSUMPTION``. A true sensor error the flight software
is not told of (no ``believed_*`` stated: adcs.scenario.schema.SensorsSpec.uncalibrated) is an
assumption too, its comment saying what the flight software assumes instead. A value taken in
from a calibration fragment (adcs.scenario.calibration_files) has ``source`` the fragment's
path (relative to the scenario's directory where it lies below it) and ``line`` None; every
other value has ``source`` None. A value a named preset supplies (``preset:``, adcs.scenario.catalogue)
and the file does not write has ``preset`` the preset's name (else None) and the preset's note as its
comment: ``from preset NAME: `` and the value's source section or its ASSUMPTION.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from adcs.core.loader import dotted_path, load_yaml  # the one dotted-path spelling (file:line: field:)
from adcs.scenario.calibration_files import with_calibrations
from adcs.scenario.catalogue import preset_value_notes

MARKER = "ASSUMPTION"


def effective_parameters(scenario_model, scenario_path: Path) -> list[dict]:
    """[{"path", "value", "assumption", "comment", "line", "source", "preset"}] for every leaf, in schema order."""
    data, marks = load_yaml(scenario_path)
    sources = with_calibrations(data, marks, scenario_path)[1]
    lines = Path(scenario_path).read_text(encoding="utf-8-sig").splitlines()
    uncalibrated = scenario_model.spacecraft.sensors.uncalibrated()
    from_presets = preset_value_notes(scenario_model.spacecraft)
    rows = []
    for key, value in _leaves(scenario_model.model_dump(mode="json"), ()):
        pos = marks.keys.get(key)
        line = pos[0] if pos else None
        path = dotted_path(key) or ""
        preset, note = from_presets[path] if path in from_presets and not line else (None, "")
        comment = _comment(lines, line) if line else f"from preset {preset}: {note}" if preset else ""
        if path in uncalibrated:  # a true error the flight software is not told of
            comment = " ".join(filter(None, [f"{MARKER}: {uncalibrated[path]}.", comment]))
        source = _shown(sources[path], scenario_path) if path in sources else None
        if source:
            comment = " ".join(filter(None, [f"from calibration file {source}.", comment]))
        rows.append({"path": path, "value": value, "assumption": MARKER in comment, "comment": comment, "line": line,
                     "source": source, "preset": preset})
    return rows


def _shown(file: Path, scenario_path: Path) -> str:
    """A fragment's path relative to the scenario's directory where it lies below it, else absolute."""
    try:
        return str(Path(file).relative_to(Path(scenario_path).resolve().parent))
    except ValueError:
        return str(file)


def _leaves(value: Any, key: tuple):
    """(path tuple, value) for every leaf below ``value``."""
    if isinstance(value, dict) and value:
        for name, item in value.items():
            yield from _leaves(item, (*key, name))
    elif isinstance(value, list) and any(isinstance(item, dict) for item in value):
        for i, item in enumerate(value):
            yield from _leaves(item, (*key, i))
    else:
        yield key, value


def _comment(lines: list[str], line: int) -> str:
    """The comment on 1-based ``line``, else the full-line comment block directly above it."""
    own = _trailing_comment(lines[line - 1])
    if own:
        return own
    block = []
    n = line - 2
    while n >= 0 and lines[n].lstrip().startswith("#"):
        block.insert(0, lines[n].lstrip()[1:].strip())
        n -= 1
    return "" if n < 0 else " ".join(block)  # n < 0: the file's header


def _trailing_comment(text: str) -> str:
    """Text after a ``#`` that starts a YAML comment (outside quotes, after a blank or at the start)."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"" and text[:i].rstrip()[-1:] in ("", ":", "-", "[", "{", ","):  # a quoted scalar starts
            quote = ch
        elif ch == "#" and (i == 0 or text[i - 1] in " \t"):
            return text[i + 1 :].strip()
    return ""

