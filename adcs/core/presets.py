"""Named hardware presets: a part's vendor values, selected by name in a scenario (``preset:``).

A configuration model that takes presets (a wheel, a gyro, a magnetometer, the sun sensors)
has a field ``preset`` and a before-validator calling :func:`merged`: the preset's values are
laid under the mapping the scenario wrote, so every key the scenario states overrides the
preset's value (a stated ``null`` included), and every key neither states keeps the model's
own default: the ideal part's where the model has an ideal (no lag, no noise, no bias), else the
part's design value (a converter's LSB, a detector's geometry; docs/hardware.md lists each). The catalogue itself is data beside each model
(adcs.actuators.reaction_wheel.WHEEL_PRESETS, adcs.sensors.*.PRESETS); adcs.scenario.catalogue
gathers them for the docs and the report.

Each value carries the note it is reported with (verify.report.parameters): its section of the
GNB reference, or ``ASSUMPTION: ...`` where the source is silent.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from adcs.core.loader import FieldError


@dataclass(frozen=True)
class Preset:
    """One named part: ``values`` maps a field (in the schema's boundary units; ``fine.gap_mm`` a
    field of a nested section) to (value, note)."""

    name: str
    description: str
    values: Mapping[str, tuple[Any, str]]

    def value_of(self, field: str) -> Any:
        return self.values[field][0]


def from_defaults(model_cls: Any, fields: tuple[str, ...], prefix: str = "") -> dict[str, tuple[Any, str]]:
    """(default, description) of ``fields`` of ``model_cls``, for a preset's fields whose model default
    is the part's own design value (each description gives its source or its ASSUMPTION)."""
    return {prefix + name: (model_cls.model_fields[name].default, model_cls.model_fields[name].description)
            for name in fields}


def catalogue_of(*presets: Preset) -> dict[str, Preset]:
    """{name: preset}, refusing a name given twice."""
    found: dict[str, Preset] = {}
    for preset in presets:
        if preset.name in found:
            raise ValueError(f"preset {preset.name!r} is defined twice")
        found[preset.name] = preset
    return found


def merged(data: Any, catalogue: Mapping[str, Preset], kind: str) -> Any:
    """``data`` (a scenario mapping) with the values of the preset it names laid under it.

    An unknown name is a FieldError at ``preset`` listing the known ones, with the closest as
    "did you mean"; data that is not a mapping, or names no preset, is returned unchanged."""
    if not isinstance(data, Mapping) or data.get("preset") is None:
        return data
    name = data["preset"]
    if not isinstance(name, str) or name not in catalogue:
        known = sorted(catalogue)
        close = difflib.get_close_matches(str(name), known, n=1)
        raise FieldError(("preset",), f"unknown {kind} preset {name!r} (known: {', '.join(known) or 'none'})"
                         + (f"; did you mean {close[0]!r}?" if close else ""))
    laid: dict = {}
    for field, (value, _) in catalogue[name].values.items():
        *sections, leaf = field.split(".")
        node = laid
        for section in sections:
            node = node.setdefault(section, {})
        node[leaf] = value
    return _under(laid, data)


def _under(preset: dict, stated: Mapping) -> dict:
    """``stated`` over ``preset``: a stated key wins, except that a mapping stated where the preset
    has one is merged into it key by key."""
    out = dict(preset)
    for key, value in stated.items():
        inner = out.get(key)
        out[key] = _under(inner, value) if isinstance(inner, dict) and isinstance(value, Mapping) else value
    return out


def preset_notes(model: Any, catalogue: Mapping[str, Preset]) -> dict[str, str]:
    """{field: note} of every field the preset of validated ``model`` (None: none) supplies a value for;
    whether the scenario overrode it is the reader's to tell (the field's line in the file)."""
    name = None if model is None else model.preset
    if name is None:
        return {}
    return {field: note for field, (_, note) in catalogue[name].values.items()}
