"""Calibration fragments: a scenario takes in the values a calibration wrote (adcs-verify calibrate).

A fragment is a YAML file whose ``values`` are keys of one section of the scenario schema,
in its units (e.g. ``believed_gain_counts_per_ut`` of ``spacecraft.sensors.magnetometer``),
with their 1-sigma uncertainties, the fit's covariance and what the method cannot observe:

    kind: magnetometer                       # the calibration that wrote it
    method: many-point
    data: mag_bench.csv                      # the bench data it was fitted from
    section: spacecraft.sensors.magnetometer # where its values belong (wheels: spacecraft.wheels[i])
    values: {believed_gain_counts_per_ut: [20.01, 19.98, 10.02], ...}
    uncertainty_1sigma: {believed_gain_counts_per_ut: [0.003, 0.003, 0.003], ...}
    covariance: {parameters: [believed_gain_counts_per_ut[0], ...], matrix: [[...], ...]}
    not_observable: [...]
    summary: [...]

A mapping of the scenario takes fragments in with ``calibration_file: FILE`` (or a list of
files), resolved relative to the scenario file: each fragment's ``values`` are written into
that mapping before the scenario is validated. The fragment's section must be that mapping's
(list indices written ``[i]``); a key the scenario writes itself, or two fragments write, is
an error at the ``calibration_file`` key (one source for each value). A value the schema
refuses is reported at its line in the fragment. :func:`sources` gives, for every value taken
in, the fragment it came from (the run's report lists them).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pydantic

from adcs.core.loader import ConfigError, ConfigModel, FieldError, Marks, dotted_path, load_yaml, locate, validate

__all__ = ["KEY", "Fragment", "Covariance", "with_calibrations", "validate_with_calibrations", "calibration_files",
           "calibration_mappings", "section_of"]

KEY = "calibration_file"


class Covariance(ConfigModel):
    parameters: list[str]
    matrix: list[list[float]]


class Fragment(ConfigModel):
    """The schema of a calibration fragment (module docstring)."""

    kind: str
    method: str
    data: str
    section: str
    values: dict[str, Any]
    uncertainty_1sigma: dict[str, Any] = pydantic.Field(default_factory=dict)
    covariance: Covariance | None = None
    not_observable: list[str] = pydantic.Field(default_factory=list)
    summary: list[str] = pydantic.Field(default_factory=list)


def section_of(path: tuple) -> str:
    """The dotted section name of a data path, list indices as ``[i]``."""
    return "".join("[i]" if type(p) is int else f".{p}" if n else str(p) for n, p in enumerate(path))


def _files(value: Any, where: tuple) -> list[str]:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise FieldError(where, f"{KEY} must name a calibration fragment file (or a list of them), relative to the scenario")
    return names


def calibration_mappings(node: Any, path: tuple = ()):
    """(path, mapping) of every mapping of ``node`` that holds a ``calibration_file`` key, depth first."""
    if isinstance(node, dict):
        if KEY in node:
            yield path, node
        for key, value in node.items():
            if key != KEY:
                yield from calibration_mappings(value, (*path, key))
    elif isinstance(node, list):
        for i, item in enumerate(node):
            yield from calibration_mappings(item, (*path, i))


def _take_in(mapping: dict, path: tuple, scenario_path: Path, sources: dict, frag_marks: dict) -> None:
    where = (*path, KEY)
    written = {k for k in mapping if k != KEY}
    for i, name in enumerate(_files(mapping[KEY], where)):
        at = where if isinstance(mapping[KEY], str) else (*where, i)
        file = (scenario_path.parent / name).resolve()
        if not file.is_file():
            raise FieldError(at, f"calibration fragment {name!r} not found (looked for {file})")
        data, marks = load_yaml(file)
        fragment = validate(Fragment, data, marks, file)
        if fragment.section != section_of(path):
            raise FieldError(at, f"{name} holds values of {fragment.section}, not of {section_of(path)}")
        for key, value in fragment.values.items():
            if key in written:
                raise FieldError(at, f"{key} is set both by {name} and {sources.get(dotted_path((*path, key)), 'this scenario')}; "
                                     "give each value one source")
            mapping[key] = copy.deepcopy(value)
            written.add(key)
            sources[dotted_path((*path, key))] = file
            frag_marks[dotted_path((*path, key))] = (file, marks, ("values", key))
    del mapping[KEY]


def with_calibrations(data: dict, marks: Marks, scenario_path: Path) -> tuple[dict, dict[str, Path], dict]:
    """(the scenario's data with every fragment's values written in, {dotted path: fragment file},
    where each value is written in its fragment: {dotted path: (file, marks, data path)}).
    ConfigError at the scenario's or the fragment's line for a problem."""
    merged = copy.deepcopy(data)
    sources, frag_marks = {}, {}
    try:
        for path, mapping in list(calibration_mappings(merged)):
            _take_in(mapping, path, Path(scenario_path), sources, frag_marks)
    except FieldError as err:
        raise locate(scenario_path, marks, err) from None
    return merged, sources, frag_marks


def validate_with_calibrations(model_cls, data: dict, marks: Marks, scenario_path: Path):
    """(model, the data with the fragments' values written in, {dotted path: fragment file}):
    :func:`with_calibrations` then validation, a refused value that came from a fragment
    reported at its line there."""
    merged, sources, frag_marks = with_calibrations(data, marks, scenario_path)
    try:
        return validate(model_cls, merged, marks, scenario_path), merged, sources
    except ConfigError as err:
        problems = [_relocated(p, frag_marks) for p in err.problems]
        raise ConfigError(problems[0].path, problems[0].message, line=problems[0].line, column=problems[0].column,
                          field=problems[0].field, problems=problems) from None


def _relocated(problem: ConfigError, frag_marks: dict) -> ConfigError:
    for field, (file, marks, where) in frag_marks.items():
        if problem.field and (problem.field == field or problem.field.startswith(field + "[")):
            line, column = marks.of_field(where) or (1, 1)
            return ConfigError(file, f"{problem.message} (taken in as {problem.field})", line=line, column=column,
                               field=dotted_path(where))
    return problem


def calibration_files(scenario_path: Path) -> dict[str, Path]:
    """{name as the scenario writes it: path} of every fragment the scenario file takes in."""
    data, _ = load_yaml(scenario_path)
    found = {}
    for path, mapping in calibration_mappings(data):
        value = mapping[KEY]
        for name in [value] if isinstance(value, str) else value if isinstance(value, list) else []:
            if isinstance(name, str):
                found[name] = (Path(scenario_path).parent / name).resolve()
    return found
