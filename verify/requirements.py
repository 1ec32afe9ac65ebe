"""Requirement file schema (pydantic v2): what a requirement may say and how it is measured.

A requirement names a recorded signal (adcs.signals), a metric that reduces it to one number
over a window or after a trigger, a comparison and a limit with its unit. Metrics of this
version: ``settling_time`` (2 % settling after each trigger, worst case), ``max`` and ``rms``
over a time window. The limit's unit must measure the signal's quantity (deg for a rad signal).
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, field_validator, model_validator

from adcs.config.loader import ConfigModel as Strict, FieldError  # unknown keys, non-finite numbers refused
from adcs.config.units import UNITS, si_unit


class Limit(Strict):
    value: float
    unit: str = Field(description="one of adcs.config.units.UNITS")

    @field_validator("unit")
    @classmethod
    def _known_unit(cls, unit):
        if unit not in UNITS:
            raise ValueError(f"unknown unit {unit!r}; expected one of {', '.join(repr(u) for u in UNITS)}")
        return unit


class Window(Strict):
    """[start_s, end_s] of the run; end_s absent means the end of the run."""

    start_s: float = Field(0.0, ge=0)
    end_s: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _ordered(self):
        if self.end_s is not None and self.end_s <= self.start_s:
            raise FieldError(("end_s",), f"end_s={self.end_s:g} must be after start_s={self.start_s:g}")
        return self


class _Common(Strict):
    id: str = Field(min_length=1)
    text: str
    applies_to: list[str] = Field(min_length=1, description="spacecraft names (scenario spacecraft.name)")
    signal: str = Field(description="name of a recorded signal, e.g. pointing_error_thruster")
    comparison: Literal["<=", "<", ">=", ">"] = "<="
    limit: Limit


class SettlingTime(_Common):
    """Time after each trigger after which |signal| stays within band_fraction of the step the
    trigger commands (e.g. 2 % of the slew angle); the worst trigger is the measured value."""

    metric: Literal["settling_time"]
    trigger: Literal["target_change"] = "target_change"
    band_fraction: float = Field(0.02, gt=0, lt=1)

    @field_validator("limit")
    @classmethod
    def _time_limit(cls, limit):
        if si_unit(limit.unit) != "s":
            raise ValueError(f"a settling time limit needs a time unit (s, min), got {limit.unit!r}")
        if limit.value <= 0:
            raise FieldError(("value",), f"a settling time limit must be positive, got {limit.value:g}")
        return limit


class WindowMetric(_Common):
    """max or RMS of |signal| (vector signals: of their norm) over a window of the run."""

    metric: Literal["max", "rms"]
    window: Window = Window()


Requirement = Annotated[Union[SettlingTime, WindowMetric], Field(discriminator="metric")]


class RequirementFile(Strict):
    requirements: list[Requirement] = Field(min_length=1)

    @field_validator("requirements")
    @classmethod
    def _unique_ids(cls, reqs):
        seen = set()
        for r in reqs:
            if r.id in seen:
                raise ValueError(f"requirement id {r.id!r} appears twice")
            seen.add(r.id)
        return reqs
