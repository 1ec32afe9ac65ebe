"""Dispersions: distributions on any numeric scenario parameter, drawn per Monte Carlo member.

A scenario's ``dispersions`` list names parameters by their path in the scenario file
(``spacecraft.inertia_kg_m2[2][2]``, ``spacecraft.wheels[*].viscous_damping_n_m_s``,
``initial.rate_deg_s``; a default the file does not write, such as a sensor's bias, is named
the same way) and gives each a distribution of its deviation d from the nominal value:

    normal            d ~ N(mean, sigma^2)
    uniform           d ~ U(low, high)
    truncated_normal  d ~ N(mean, sigma^2) restricted to [low, high]

in the parameter's own unit (the one its key names: ``_deg_s`` is deg/s), in another unit of
the same quantity (``unit: arcsec`` on a ``_deg`` key), or relative (``unit: "%"``: value =
nominal (1 + d / 100)). A vector or matrix parameter draws one d per element
(``per_element: true``, the default) or one d for all of them. ``[*]`` gives every entry of a
list its own draw; several paths in one entry share one draw (``parameter: [a, b]``: the two
products of inertia I_xy = I_yx).

Draws are reproducible per member: member m's deviation of a parameter comes from a generator
seeded by (run seed, m, the parameter's path) (numpy SeedSequence), so member m draws the
same values in a campaign of any size, alone (``--member m``), on any worker, and adding a
dispersion never changes another parameter's draws.

The member's scenario is the nominal file with the drawn values written in, validated by the
same schema: a draw the schema refuses is reported at the dispersion's line before anything
flies. What the flight software is designed on stays nominal (adcs.fly.build).
"""

from __future__ import annotations

import hashlib
import re
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Field, model_validator

from adcs.core.loader import ConfigModel as Strict, FieldError
from adcs.core.units import UNITS

#: key-name suffix -> the unit (adcs.core.units.UNITS) a parameter is written in; longest first
KEY_UNITS = (
    ("_mn_m_s", "mN m s"), ("_n_m_s", "N m s"), ("_mn_m", "mN m"), ("_n_m", "N m"), ("_deg_s", "deg/s"),
    ("_rad_s", "rad/s"), ("_rpm", "rpm"), ("_arcsec", "arcsec"), ("_arcmin", "arcmin"), ("_deg", "deg"),
    ("_rad", "rad"), ("_ut", "uT"), ("_nt", "nT"), ("_km", "km"), ("_s", "s"), ("_m", "m"),
)


class _Dispersion(Strict):
    parameter: str | list[str] = Field(description="path(s) in the scenario file; several share one draw")
    unit: str | None = Field(None, description='"%" (relative to nominal), or a unit of the parameter\'s quantity; absent: the key\'s own unit')
    per_element: bool = Field(True, description="a vector or matrix draws one deviation per element (else one for all)")

    @property
    def paths(self) -> list[str]:
        return [self.parameter] if isinstance(self.parameter, str) else list(self.parameter)

    @model_validator(mode="after")
    def _known_unit(self):
        if self.unit is not None and self.unit not in UNITS:
            raise FieldError(("unit",), f"unknown unit {self.unit!r}; expected \"%\" or one of {', '.join(u for u in UNITS if u != '%')}")
        for j, path in enumerate(self.paths):
            where = ("parameter",) if isinstance(self.parameter, str) else ("parameter", j)
            if "[*]" in path and len(self.paths) > 1:
                raise FieldError(where, "paths that share one draw cannot use [*] (list them one by one)")
            if "believed_" in path:
                raise FieldError(where, f"{path} is a belief of the flight software: a dispersion moves the truth only "
                                        "(a calibration residual is the truth dispersed around the stated belief)")
        return self


class NormalDispersion(_Dispersion):
    distribution: Literal["normal"]
    sigma: float = Field(ge=0)
    mean: float = 0.0

    def scale(self) -> float:
        return self.sigma

    def draw(self, rng: np.random.Generator, size: int) -> np.ndarray:
        return self.mean + self.sigma * rng.standard_normal(size)


class UniformDispersion(_Dispersion):
    distribution: Literal["uniform"]
    low: float
    high: float

    @model_validator(mode="after")
    def _ordered(self):
        if self.high < self.low:
            raise FieldError(("high",), f"high={self.high:g} is below low={self.low:g}")
        return self

    def scale(self) -> float:
        return (self.high - self.low) / 2.0

    def draw(self, rng: np.random.Generator, size: int) -> np.ndarray:
        return self.low + (self.high - self.low) * rng.random(size)


class TruncatedNormalDispersion(_Dispersion):
    distribution: Literal["truncated_normal"]
    sigma: float = Field(gt=0)
    mean: float = 0.0
    low: float
    high: float

    @model_validator(mode="after")
    def _ordered(self):
        if not self.low < self.high:
            raise FieldError(("high",), f"high={self.high:g} must exceed low={self.low:g}")
        return self

    def scale(self) -> float:
        return self.sigma

    def draw(self, rng: np.random.Generator, size: int) -> np.ndarray:
        from scipy.stats import truncnorm

        a, b = (self.low - self.mean) / self.sigma, (self.high - self.mean) / self.sigma
        return truncnorm.rvs(a, b, loc=self.mean, scale=self.sigma, size=size, random_state=rng)


DispersionSpec = Annotated[
    Union[NormalDispersion, UniformDispersion, TruncatedNormalDispersion], Field(discriminator="distribution")
]

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+|\*)\]|(\.)")


def parse_path(text: str) -> tuple:
    """``a.b[2][*].c`` -> ("a", "b", 2, "*", "c")."""
    parts, pos = [], 0
    for m in _PART.finditer(text):
        if m.start() != pos:
            break
        pos = m.end()
        if m.group(1):
            parts.append(m.group(1))
        elif m.group(2):
            parts.append("*" if m.group(2) == "*" else int(m.group(2)))
    if pos != len(text) or not parts or not isinstance(parts[0], str):
        raise ValueError(f"{text!r} is not a parameter path (expected keys and [index]es, e.g. spacecraft.wheels[0].max_torque_mn_m)")
    return tuple(parts)


def path_text(path: tuple) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else (f".{p}" if i else p) for i, p in enumerate(path))


def _get(tree: Any, path: tuple) -> Any:
    for part in path:
        tree = tree[part]
    return tree


def _expand(tree: Any, path: tuple, done: tuple = ()) -> list[tuple]:
    """Concrete paths of ``path`` in ``tree`` ([*] -> every index); KeyError/IndexError if absent."""
    for i, part in enumerate(path):
        if part == "*":
            node = _get(tree, done + path[:i])
            if not isinstance(node, list):
                raise KeyError(path_text(done + path[: i + 1]))
            return [p for j in range(len(node)) for p in _expand(tree, path[i + 1:], done + path[:i] + (j,))]
    return [done + path]


def _absent(tree: Any, path: tuple) -> str:
    """Which first part of ``path`` the scenario does not have, in words."""
    for i, part in enumerate(path):
        here = path_text(path[: i + 1])
        if isinstance(part, str):
            if not isinstance(tree, dict) or part not in tree:
                return f"{here} is not there" if isinstance(tree, dict) else f"{path_text(path[:i])} is not a section with keys"
        elif part == "*" or not isinstance(tree, list) or part >= len(tree):
            return f"{path_text(path[:i])} is not a list" if not isinstance(tree, list) else f"{here} is not there (the list has {len(tree)} entr{'y' if len(tree) == 1 else 'ies'})"
        if part == "*":
            return f"{here}: [*] over an empty list"
        tree = tree[part]
        if tree is None:
            return f"{here} is not in this scenario"
    return "absent"


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def leaves(x) -> list[float] | None:
    """The numbers of a scalar, vector or matrix, flattened (None if ``x`` is not one)."""
    if _is_number(x):
        return [float(x)]
    if isinstance(x, (list, tuple)) and x:
        parts = [leaves(e) for e in x]
        if all(p is not None for p in parts):
            return [v for p in parts for v in p]
    return None


def rebuild(like, flat: list[float]):
    """``flat`` in the nesting of ``like``."""
    if _is_number(like):
        return flat.pop(0)
    return [rebuild(e, flat) for e in like]


def _key_unit(path: tuple) -> str | None:
    key = next(p for p in reversed(path) if isinstance(p, str))
    return next((unit for suffix, unit in KEY_UNITS if key.endswith(suffix)), None)


def stream_of(path: tuple) -> int:
    """A parameter's draw stream: 64 bits of SHA-256 of its path text (stable across versions)."""
    return int.from_bytes(hashlib.sha256(path_text(path).encode()).digest()[:8], "little")


class Parameter:
    """One dispersed parameter: its concrete path(s), each path's nominal value, and the
    distribution of the deviation they share. A shared draw moves every path from its own
    nominal, in its own key's unit: d (the spec's unit) * factors[j] is path j's deviation."""

    def __init__(self, spec, index: int, paths: list[tuple], nominals: list):
        self.spec, self.index, self.paths, self.nominals = spec, index, paths, nominals
        self.n = len(leaves(nominals[0]))
        self.stream = stream_of(paths[0])
        self.factors = [_factor(spec, index, path) for path in paths]
        if spec.unit is None and len({_key_unit(path) for path in paths}) > 1:
            raise FieldError(("dispersions", index, "unit"), "the paths that share this draw are written in different units ("
                             + ", ".join(f"{path_text(p)}: {_key_unit(p) or 'none'}" for p in paths)
                             + "): give the deviation's unit (\"%\" or one unit of their common quantity)")

    @property
    def name(self) -> str:
        return path_text(self.paths[0])

    @property
    def nominal(self):
        """The first path's nominal (the one a search coordinate is named and shown by)."""
        return self.nominals[0]

    def deviation(self, seed: int, member: int) -> np.ndarray:
        """Member ``member``'s deviation per element, in the spec's unit."""
        rng = np.random.default_rng(np.random.SeedSequence([int(seed) % 2**64, int(member), self.stream]))
        return np.broadcast_to(self.spec.draw(rng, self.n if self.spec.per_element else 1), (self.n,))

    def moved(self, d) -> dict[str, Any]:
        """{path text: value} of every path moved by the deviation ``d`` (per element, the spec's unit)."""
        d = np.broadcast_to(np.asarray(d, dtype=float), (self.n,))
        return {path_text(path): rebuild(nominal, [shift(v, di * factor, self.spec.unit) for v, di in zip(leaves(nominal), d)])
                for path, nominal, factor in zip(self.paths, self.nominals, self.factors)}

    def values(self, seed: int, member: int) -> dict[str, Any]:
        """{path text: value} of member ``member`` (each path in its key's unit)."""
        return self.moved(self.deviation(seed, member))

    def probe(self) -> dict[str, Any]:
        """Every path moved by one scale of the distribution (a check that the simulator sees it)."""
        return self.moved(self.spec.scale())


def shift(value: float, d: float, unit: str | None) -> float:
    """A nominal element moved by a deviation ``d`` already in its key's unit (or in percent)."""
    return float(value * (1.0 + d / 100.0) if unit == "%" else value + d)


def _factor(spec, index: int, path: tuple) -> float:
    """Key units per unit of the deviation, for one path (FieldError if the unit cannot measure it)."""
    if spec.unit is None or spec.unit == "%":
        return 1.0
    key_unit = _key_unit(path)
    if key_unit is None:
        raise FieldError(("dispersions", index, "unit"), f"{path_text(path)}'s key names no unit: give the deviation in the key's own unit (omit 'unit') or in \"%\"")
    if UNITS[spec.unit][1] != UNITS[key_unit][1]:
        raise FieldError(("dispersions", index, "unit"), f"{spec.unit!r} does not measure {path_text(path)} ({key_unit})")
    return UNITS[spec.unit][0] / UNITS[key_unit][0]


def parameters(dispersions, nominal_tree: dict) -> list[Parameter]:
    """The dispersed parameters of a scenario, from its nominal values (``Scenario.model_dump``:
    every default included). FieldError at the dispersion's line for a path that names no
    number, vector or matrix of numbers, or a parameter dispersed twice."""
    out, seen = [], {}
    for i, spec in enumerate(dispersions):
        groups: list[list[tuple]] = []
        for j, text in enumerate(spec.paths):
            where = ("dispersions", i, "parameter") + (() if isinstance(spec.parameter, str) else (j,))
            try:
                concrete = _expand(nominal_tree, parse_path(text))
                values = [_get(nominal_tree, p) for p in concrete]
            except ValueError as exc:
                raise FieldError(where, str(exc)) from None
            except (KeyError, IndexError, TypeError):
                raise FieldError(where, f"{text!r} names no parameter of this scenario ({_absent(nominal_tree, parse_path(text))}; "
                                 "an optional model must be in the file for its parameters to be dispersed)") from None
            for p, v in zip(concrete, values):
                if leaves(v) is None:
                    raise FieldError(where, f"{path_text(p)} is {v!r}: only numbers, vectors and matrices of numbers can be dispersed")
                overlap = next((q for q in seen if p[:len(q)] == q or q[:len(p)] == p), None)
                if overlap == p:
                    raise FieldError(where, f"{path_text(p)} is already dispersed by dispersions[{seen[p]}]")
                if overlap is not None:
                    raise FieldError(where, f"{path_text(p)} overlaps {path_text(overlap)}, dispersed by dispersions[{seen[overlap]}] "
                                            "(a vector and its elements cannot both be dispersed)")
                seen[p] = i
            groups.append(concrete)
        if len(groups) == 1:  # [*]: each entry its own parameter
            out += [Parameter(spec, i, [p], [_get(nominal_tree, p)]) for p in groups[0]]
        else:  # tied paths share one draw: they must have the same shape
            shapes = {len(leaves(_get(nominal_tree, g[0]))) for g in groups}
            if len(shapes) != 1:
                raise FieldError(("dispersions", i, "parameter"), "paths that share one draw must have the same number of elements")
            out.append(Parameter(spec, i, [g[0] for g in groups], [_get(nominal_tree, g[0]) for g in groups]))
    return out


def member_values(params: list[Parameter], seed: int, member: int) -> dict[str, Any]:
    """{path text: value} of one member (every tied path listed)."""
    return {text: v for p in params for text, v in p.values(seed, member).items()}


def with_values(raw: dict, values: dict[str, Any]) -> dict:
    """A copy of the scenario file's data with ``values`` written at their paths (absent keys
    created: a default becomes explicit). Containers are copied, never shared (YAML aliases
    would otherwise carry one member's value into another entry)."""
    tree = _unshared(raw)
    for text, value in values.items():
        path = parse_path(text)
        node = tree
        for part, nxt in zip(path[:-1], path[1:]):
            if isinstance(node, dict) and part not in node:
                node[part] = [] if isinstance(nxt, int) else {}
            node = node[part]
        node[path[-1]] = value
    return tree


def _unshared(x):
    if isinstance(x, dict):
        return {k: _unshared(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_unshared(v) for v in x]
    return x
