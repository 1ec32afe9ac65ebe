"""Bench data as CSV: a header of column names, then one row of numbers per reading.

A column's name carries its unit (``field_ut``, ``sweep_deg``, ``t_s``): :func:`read_table`
converts each to SI through adcs.core.units, the one place boundary units meet SI. Every
problem is an adcs.core.loader.ConfigError at ``file:line:column: column: message``: a missing
or unknown column (on the header line), a row of the wrong length, a cell that is not a finite
number, fewer rows than the fit needs.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adcs.core.loader import ConfigError
from adcs.core.units import to_si

__all__ = ["Column", "Table", "read_table"]


@dataclass(frozen=True)
class Column:
    """A column the data may hold: its name, the unit of its values (a key of adcs.core.units.UNITS)."""

    name: str
    unit: str


@dataclass(frozen=True)
class Table:
    """The columns read, SI, each (n,); ``lines`` the 1-based file line of each row."""

    path: Path
    columns: dict[str, np.ndarray]
    lines: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def has(self, *names: str) -> bool:
        return all(n in self.columns for n in names)

    def stack(self, *names: str) -> np.ndarray:
        """(n, len(names)) of the named columns."""
        return np.column_stack([self.columns[n] for n in names])

    def __len__(self) -> int:
        return len(self.lines)


def read_table(path: Path, allowed: list[Column], required: list[list[str]], *, min_rows: int, what: str) -> Table:
    """Read ``path``: every header name must be one of ``allowed``; the header must hold every
    name of at least one set in ``required`` (alternatives, e.g. a reference vector or a field
    magnitude); at least ``min_rows`` rows. ``what`` names the data in messages."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            rows = list(csv.reader(handle))
    except FileNotFoundError:
        raise ConfigError(path, f"no such file; expected {what} (CSV)") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(path, f"cannot read the CSV ({getattr(exc, 'strerror', None) or exc}); expected {what}") from None
    units = {c.name: c.unit for c in allowed}
    if not rows or not any(cell.strip() for cell in rows[0]):
        raise ConfigError(path, f"empty; expected a header line of column names ({', '.join(units)}) and rows of {what}",
                          line=1, column=1, field="<header>")
    header = [h.strip() for h in rows[0]]
    _check_header(path, rows[0], header, units, required)
    values, lines = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not row or not any(cell.strip() for cell in row):
            continue
        values.append(_parse_row(path, line, row, header))
        lines.append(line)
    if len(values) < min_rows:
        raise ConfigError(path, f"{len(values)} rows of data; the fit needs at least {min_rows} ({what})",
                          line=len(rows) + 1 if rows else 1, column=1, field="<rows>")
    table = np.array(values, dtype=np.float64)
    columns = {name: to_si(1.0, units[name]) * table[:, i] for i, name in enumerate(header)}
    return Table(path, columns, np.array(lines))


def _column_of(row: list[str], cell: int) -> int:
    """1-based character column where cell ``cell`` of a CSV row starts."""
    return 1 + sum(len(c) + 1 for c in row[:cell])


def _check_header(path: Path, raw: list[str], header: list[str], units: dict, required: list[list[str]]) -> None:
    for cell, name in enumerate(header):
        if name not in units:
            raise ConfigError(path, f"unknown column {name!r}; expected the columns {', '.join(units)}",
                              line=1, column=_column_of(raw, cell), field=name or f"column[{cell + 1}]")
        if header.index(name) != cell:
            raise ConfigError(path, f"column {name!r} appears twice", line=1, column=_column_of(raw, cell), field=name)
    if not any(all(n in header for n in option) for option in required):
        options = " or ".join("(" + ", ".join(o) + ")" for o in required)
        raise ConfigError(path, f"missing columns: the header needs {options}", line=1, column=1, field="<header>")


def _parse_row(path: Path, line: int, row: list[str], header: list[str]) -> list[float]:
    if len(row) != len(header):  # at the first cell too many, else at the last one there is
        cell = len(header) if len(row) > len(header) else len(row) - 1
        raise ConfigError(path, f"expected {len(header)} cells (as the header: {', '.join(header)}), got {len(row)}",
                          line=line, column=_column_of(row, cell), field=header[cell] if cell < len(header) else "<row>")
    parsed = []
    for cell, text in enumerate(row):
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is None or not np.isfinite(value):
            raise ConfigError(path, f"expected a finite number, got {text.strip()!r}", line=line,
                              column=_column_of(row, cell), field=header[cell])
        parsed.append(value)
    return parsed
