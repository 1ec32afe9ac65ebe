"""Property-based robustness tests with hypothesis: draw scenarios from a scenario's dispersions.

    from hypothesis import given, settings
    from verify.properties import dispersion_strategy

    @settings(max_examples=10, deadline=None)
    @given(dispersion_strategy("scenarios/canx45_slew90.yaml"))
    def test_ac16_holds(case):
        assert case.verify("AC.16").passed, case

:func:`dispersion_strategy` gives a hypothesis strategy of :class:`DispersedScenario`: one
deviation per dispersed coordinate (verify.falsify.coordinates: per element of a vector or
matrix, tied paths as one) within its distribution's support (uniform and truncated normal
[low, high], normal mean +- 3 sigma). Each deviation is ``one_of(just(nominal), floats(lo,
hi))``, so hypothesis shrinks a failure toward the nominal: parameters that do not matter go
back to nominal, and the failing example's repr lists only the parameters off nominal.
The strategy does not sample the distributions (a property must hold on the whole support);
for probabilities use ``adcs-verify --monte-carlo``; to search for the worst case within a
simulation budget use ``adcs-verify falsify``.

A case flies as one member of the scenario's campaign (its flight software designed on the
nominal spacecraft, member 0's noise of the run seed), one flight per example: keep
``max_examples`` small and ``deadline=None``. ``case.write(path)`` writes it as a scenario file
that ``adcs-verify`` reproduces (verify.counterexample's pinned form).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np


class Verdicts(dict):
    """{requirement id: Verdict} of one flight; ``.passed`` when every one passes."""

    @property
    def passed(self) -> bool:
        return all(v.passed for v in self.values())

    def __repr__(self) -> str:
        return "Verdicts(" + ", ".join(f"{k}: {v.verdict} {v.value} {v.unit} (margin {v.margin})" for k, v in self.items()) + ")"


@lru_cache(maxsize=16)
def _plan(path: str, mtime: float, seed: int | None):
    from verify.falsify import coordinates
    from verify.plan import prepare

    plan = prepare(Path(path), seed)
    if plan.draws is None:
        raise ValueError(f"{path}: the scenario has no dispersions to draw from")
    return plan, coordinates(plan.draws.params)


@dataclass(frozen=True, eq=False, repr=False)
class DispersedScenario:
    """One draw: a deviation per dispersed coordinate of ``plan``'s scenario."""

    plan: object
    coords: tuple
    d: tuple

    @property
    def deviations(self) -> dict:
        """{coordinate name: deviation} of the coordinates off nominal."""
        return {c.name: di for c, di in zip(self.coords, self.d) if di != c.ref}

    @property
    def values(self) -> dict:
        """{parameter path: value} of every dispersed parameter (the scenario file's units)."""
        from verify.falsify import values_of

        return values_of(self.plan.draws.params, list(self.coords), np.array(self.d, dtype=float))

    @property
    def scenario(self):
        """The validated member scenario (ConfigError for values the schema refuses)."""
        return self.plan.draws.with_values(self.values, "the drawn values")

    @property
    def valid(self) -> bool:
        from adcs.core.loader import ConfigError

        try:
            self.scenario
        except ConfigError:
            return False
        return True

    def fly(self):
        """Fly this case (one member, member 0's noise): verify.campaign.ChunkResult with signals."""
        from verify.campaign import fly_scenarios

        return fly_scenarios(self.plan, [self.scenario], 0, 1, self.plan.seed, keep_signals=True)

    def verify(self, requirement_ids=None) -> Verdicts:
        """Fly and judge the scenario's requirements (``requirement_ids``: one id, a list, or None: all)."""
        ids = [s.requirement.id for s in self.plan.selected]
        wanted = ids if requirement_ids is None else [requirement_ids] if isinstance(requirement_ids, str) else list(requirement_ids)
        unknown = [r for r in wanted if r not in ids]
        if unknown:
            raise KeyError(f"{', '.join(unknown)}: not among the requirements {self.plan.path} verifies ({', '.join(ids)})")
        result = self.fly()
        return Verdicts({r: result.verdicts[ids.index(r)][0] for r in wanted})

    def write(self, path: Path, requirement: str | None = None) -> Path:
        """This case as a scenario file (the nominal with its dispersions pinned to these deviations)."""
        import yaml

        from verify.counterexample import pinned_data
        from verify.falsify import Eval, Outcome
        from verify.output import write_bytes

        path = Path(path)
        outcome = Outcome(requirement or "", list(self.coords), 0, 0, None, Eval(np.array(self.d), None, 0.0))
        data = pinned_data(self.plan.path, outcome, path, self.plan.seed)
        write_bytes(path, (f"# {self!r}\n" + yaml.safe_dump(data, sort_keys=False)).encode())
        return path

    def __repr__(self) -> str:
        off = [(c, di) for c, di in zip(self.coords, self.d) if di != c.ref]
        what = ", ".join(f"{c.name}={c.value(di):.6g} ({di:+.4g}{(' ' + c.unit) if c.unit else ''})" for c, di in off)
        return f"DispersedScenario({self.plan.path.name}: {what or 'nominal'})"

    def _repr_pretty_(self, printer, cycle):  # hypothesis prints examples with its pretty printer
        printer.text(repr(self))


def dispersion_strategy(scenario: str | Path, *, seed: int | None = None):
    """A hypothesis strategy of :class:`DispersedScenario` drawn within ``scenario``'s
    dispersions (a path to a scenario file; ``seed``: the run seed, default the scenario's),
    shrinking toward the nominal. The scenario is prepared (validated, requirements checked)
    once per process."""
    from hypothesis import strategies as st

    path = Path(scenario).resolve()
    plan, coords = _plan(str(path), path.stat().st_mtime, seed)

    def one(c):
        return st.one_of(st.just(c.ref), st.floats(c.lo, c.hi, allow_nan=False, allow_infinity=False))

    return (st.tuples(*(one(c) for c in coords))
            .map(lambda d: DispersedScenario(plan, tuple(coords), tuple(float(x) for x in d)))
            .filter(lambda case: case.valid))
