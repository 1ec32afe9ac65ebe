"""The tolerances file (``--tolerances FILE.yaml``): how far a margin may shrink against the
baseline, and how far two runs' signals may differ and still be equivalent.

    requirements:            # adcs-verify --baseline
      default: {abs: 0, rel: 0.05}
      AC.16: {abs: 2.0}      # in the requirement's unit (that of its margin); rel from default
    signals:                 # adcs-verify compare
      default: {abs: 1.0e-9, rel: 0, time_shift_s: 0}
      pointing_error_thruster: {abs: 1.0e-3, time_shift_s: 1.0}   # SI, as signals.npz

An entry's missing fields come from ``default``, then from the built-in defaults
(:data:`REQUIREMENT_DEFAULT`, :data:`SIGNAL_DEFAULT`). A margin regresses when it shrinks by
more than ``abs + rel * |baseline margin|``; a signal sample violates when it is further than
``abs + rel * |its value|`` from every value of the other signal within ``time_shift_s`` of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydantic import Field

from adcs.core.loader import ConfigModel, load_model


@dataclass(frozen=True)
class Tolerance:
    abs: float
    rel: float
    time_shift_s: float = 0.0

    def allowed(self, reference: float) -> float:
        return self.abs + self.rel * abs(reference)


REQUIREMENT_DEFAULT = Tolerance(abs=0.0, rel=0.05)  # a margin may shrink by 5 % of itself
SIGNAL_DEFAULT = Tolerance(abs=0.0, rel=0.0, time_shift_s=0.0)  # equivalent: equal


class _Entry(ConfigModel):
    abs: float | None = Field(default=None, ge=0.0, description="absolute, in the quantity's unit")
    rel: float | None = Field(default=None, ge=0.0, description="relative to |the reference value|")


class _SignalEntry(_Entry):
    time_shift_s: float | None = Field(default=None, ge=0.0, description="how far B may lag or lead A, s")


class TolerancesFile(ConfigModel):
    requirements: dict[str, _Entry] = Field(default_factory=dict, description="by requirement id, or default")
    signals: dict[str, _SignalEntry] = Field(default_factory=dict, description="by signal name, or default")


@dataclass(frozen=True)
class Tolerances:
    """The resolved tolerances of one invocation."""

    file: TolerancesFile

    @classmethod
    def load(cls, path: Path | None) -> Tolerances:
        """From ``path`` (None: the built-in defaults); raises ConfigError naming file, line and field."""
        return cls(TolerancesFile() if path is None else load_model(path, TolerancesFile))

    def requirement(self, rid: str) -> Tolerance:
        return _resolve(self.file.requirements, rid, REQUIREMENT_DEFAULT)

    def signal(self, name: str) -> Tolerance:
        return _resolve(self.file.signals, name, SIGNAL_DEFAULT)

    def named_signals(self) -> list[str]:
        return [name for name in self.file.signals if name != "default"]

    def named_requirements(self) -> list[str]:
        return [rid for rid in self.file.requirements if rid != "default"]


def _resolve(entries: dict, name: str, builtin: Tolerance) -> Tolerance:
    own, default = entries.get(name), entries.get("default")
    values = {}
    for field in ("abs", "rel", "time_shift_s"):
        chain = [getattr(e, field, None) for e in (own, default) if e is not None] + [getattr(builtin, field)]
        values[field] = next(v for v in chain if v is not None)
    return Tolerance(**values)
