"""The space a dispersion search walks: one coordinate per searched number of a scenario's
dispersed parameters, its support, and the parameter values at a point (verify.falsify searches
it; verify.counterexample writes a point of it back as a scenario).

A coordinate is a deviation from nominal in its key's unit (or "%"), within [low, high] of a
uniform or truncated normal, or mean +- 3 sigma of a normal (adcs.scenario.dispersions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs.scenario.dispersions import Parameter, leaves, path_text, rebuild


@dataclass(frozen=True)
class Coordinate:
    """One searched number: element ``element`` of parameter ``param``'s deviation (None: one
    deviation for all its elements)."""

    param: Parameter
    element: int | None
    name: str
    lo: float
    hi: float

    @property
    def ref(self) -> float:
        """The nominal (d = 0), or the bound nearest it."""
        return float(min(max(0.0, self.lo), self.hi))

    @property
    def unit(self) -> str:
        return self.param.spec.unit or ""

    @property
    def nominal(self) -> float:
        flat = leaves(self.param.nominal)
        return flat[self.element or 0]

    def value(self, d: float) -> float:
        """This coordinate's parameter value at deviation ``d`` (the key's unit)."""
        return moved(self.nominal, d, self.param)


def bounds(spec) -> tuple[float, float]:
    """The searched support of a deviation: [low, high], or mean +- 3 sigma."""
    if spec.distribution == "normal":
        return spec.mean - 3.0 * spec.sigma, spec.mean + 3.0 * spec.sigma
    return float(spec.low), float(spec.high)


def element_names(nominal, name: str) -> list[str]:
    """The path text of every element of a vector or matrix parameter: ``name[i]``, ``name[i][j]``."""
    if isinstance(nominal, (list, tuple)):
        return [n for i, e in enumerate(nominal) for n in element_names(e, f"{name}[{i}]")]
    return [name]


def coordinates(params: list[Parameter]) -> list[Coordinate]:
    """Every searched coordinate of a scenario's dispersed parameters (zero-width ones left out)."""
    out = []
    for p in params:
        lo, hi = bounds(p.spec)
        if not hi > lo:
            continue
        if p.n > 1 and p.spec.per_element:
            out += [Coordinate(p, i, n, lo, hi) for i, n in enumerate(element_names(p.nominal, p.name))]
        else:
            out.append(Coordinate(p, None, p.name, lo, hi))
    return out


def moved(v: float, d: float, p: Parameter) -> float:
    """A nominal element moved by deviation ``d`` (adcs.scenario.dispersions.Parameter.value's rule)."""
    return v * (1.0 + d * p.factor / 100.0) if p.spec.unit == "%" else v + d * p.factor


def values_of(params: list[Parameter], coords: list[Coordinate], d: np.ndarray) -> dict:
    """{path text: value} of every dispersed parameter at deviations ``d`` (one per coordinate;
    a parameter without a coordinate, of zero width, at its only deviation)."""
    per_param: dict[int, list] = {}
    for c, di in zip(coords, d):
        per_param.setdefault(id(c.param), []).append((c.element, float(di)))
    values = {}
    for p in params:
        nominal = leaves(p.nominal)
        flat = list(nominal)
        for element, di in per_param.get(id(p)) or [(None, bounds(p.spec)[0])]:
            for i in (range(len(flat)) if element is None else [element]):
                flat[i] = moved(nominal[i], di, p)
        value = rebuild(p.nominal, [float(v) for v in flat])
        values |= {path_text(path): value for path in p.paths}
    return values
