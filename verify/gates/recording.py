"""One side of a back-to-back comparison: a run's signals.npz (or the run directory holding it),
or telemetry replayed from a CSV file.

The CSV's first column is ``t_s`` (strictly ascending, s); each other column is a signal in SI,
named as in signals.npz: ``name`` for a scalar, ``name[i]`` (i = 0, 1, ...) for its components
(e.g. ``omega_b[0],omega_b[1],omega_b[2]``). Empty cells and ``nan`` are NaN. A CSV is one
spacecraft: one batch member.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adcs.core.loader import ConfigError
from adcs.core.signals import Signals

_COLUMN = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


@dataclass(frozen=True)
class Recording:
    source: Path
    t_s: np.ndarray  # (T,)
    channels: dict[str, np.ndarray]  # (N, T, ...) SI


def load_recording(path: Path) -> Recording:
    """A signals.npz, a run directory holding one, or a CSV; raises ConfigError (file: message,
    or file:line:column: column: message for a CSV cell)."""
    path = Path(path)
    if path.is_dir():
        path = path / "signals.npz"
    if not path.is_file():
        raise ConfigError(path, "no such file (expected a signals.npz, a run directory holding one, or a CSV)")
    if path.suffix.lower() == ".csv":
        return _load_csv(path)
    try:
        signals = Signals.load(path)
    except Exception as exc:  # noqa: BLE001 - numpy, zipfile and JSON each raise their own: all mean "not a signals.npz"
        raise ConfigError(path, f"not a readable signals.npz ({type(exc).__name__}: {exc})") from None
    return Recording(path, np.asarray(signals.t_s, dtype=float), {n: c.values for n, c in signals.channels.items()})


def _load_csv(path: Path) -> Recording:
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(path, f"cannot read the CSV ({getattr(exc, 'strerror', None) or exc})") from None
    if not rows or not rows[0]:
        raise ConfigError(path, "empty; expected a header t_s,<signal>,... and rows of numbers")
    header = [h.strip() for h in rows[0]]

    def at(line: int, row: list[str], cell: int, message: str) -> ConfigError:
        name = header[cell] if cell < len(header) else f"column[{cell + 1}]"
        return ConfigError(path, message, line=line, column=1 + sum(len(c) + 1 for c in row[:cell]), field=name or f"column[{cell + 1}]")

    if header[0] != "t_s":
        raise at(1, rows[0], 0, f"the first column must be t_s (time, s), got {header[0]!r}")
    columns: dict[str, list[tuple[int | None, int]]] = {}  # name -> [(component, cell)]
    for cell, text in enumerate(header[1:], start=1):
        match = _COLUMN.match(text)
        if not match:
            raise at(1, rows[0], cell, f"expected a signal name or name[i], got {text!r}")
        name, index = match.group(1), None if match.group(2) is None else int(match.group(2))
        columns.setdefault(name, []).append((index, cell))
    for name, parts in columns.items():
        indices = [i for i, _ in parts]
        if indices != [None] and (None in indices or sorted(indices) != list(range(len(indices)))):
            raise at(1, rows[0], parts[0][1], f"{name}: expected one column {name} or the columns {name}[0] .. {name}[k-1] once each")
    values = []
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise ConfigError(path, f"expected {len(header)} cells (as the header), got {len(row)}", line=line, column=1, field="<row>")
        parsed = []
        for cell, text in enumerate(row):
            try:
                parsed.append(float(text) if text.strip() else float("nan"))
            except ValueError:
                raise at(line, row, cell, f"expected a number, got {text.strip()!r}") from None
        if not np.isfinite(parsed[0]) or (values and parsed[0] <= values[-1][0]):
            raise at(line, row, 0, f"t_s must be finite and strictly ascending, got {row[0].strip()!r}")
        values.append(parsed)
    if len(values) < 2:
        raise ConfigError(path, "fewer than two rows of samples")
    table = np.array(values)
    channels = {}
    for name, parts in columns.items():
        if parts[0][0] is None:
            channels[name] = table[None, :, parts[0][1]]  # (1, T)
        else:
            channels[name] = table[None][:, :, [cell for _, cell in sorted(parts)]]  # (1, T, k)
    return Recording(path, table[:, 0], channels)
