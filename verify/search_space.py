"""The space a dispersion search walks: one coordinate per searched number of a scenario's
dispersed parameters, its support, and the parameter values at a point (verify.falsify searches
it, verify.sensitivity samples it; verify.counterexample writes a point of it back as a scenario).

A coordinate is a deviation from nominal in its key's unit (or "%"), within [low, high] of a
uniform or truncated normal, or mean +- 3 sigma of a normal (adcs.scenario.dispersions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adcs.core.loader import FieldError, load_yaml, locate
from adcs.scenario.dispersions import Parameter, leaves, shift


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
        """This coordinate's value (of the parameter's first path) at deviation ``d``, in its key's unit."""
        return shift(self.nominal, d * self.param.factors[0], self.param.spec.unit)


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


def values_of(params: list[Parameter], coords: list[Coordinate], d: np.ndarray) -> dict:
    """{path text: value} of every dispersed parameter at deviations ``d`` (one per coordinate;
    a parameter without a coordinate, of zero width, at its only deviation)."""
    deviations: dict[int, np.ndarray] = {}
    for c, di in zip(coords, d):
        deviation = deviations.setdefault(id(c.param), np.full(c.param.n, np.nan))
        deviation[slice(None) if c.element is None else c.element] = di
    values = {}
    for p in params:
        values |= p.moved(deviations.get(id(p), bounds(p.spec)[0]))
    return values


def search_problem(plan, requirement: str, purpose: str) -> str | None:
    """The problem (one line, at the scenario's line) that leaves a search of ``plan``'s space
    for ``requirement`` nothing to do, or None: the requirement is not among those the scenario
    verifies, it has no dispersions (``purpose`` says why they are needed), or all have zero width."""
    ids = [s.requirement.id for s in plan.selected]
    if requirement in ids and plan.draws is not None and coordinates(plan.draws.params):
        return None
    if requirement not in ids:
        err = FieldError(("requirements",), f"--requirement {requirement}: not among the requirements this scenario "
                                            f"verifies ({', '.join(ids) or 'none'})")
    elif plan.draws is None:
        err = FieldError(("dispersions",), f"the scenario has no dispersions: {purpose} "
                                           "(add a 'dispersions' list, docs/robustness.md)")
    else:
        err = FieldError(("dispersions",), "every dispersion has zero width: there is nothing to search")
    _, marks = load_yaml(plan.path)
    return locate(plan.path, marks, err).one_line()
