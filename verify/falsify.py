"""Falsification: search a scenario's dispersion space for the smallest margin of one
requirement and shrink a violation to a minimal counterexample.

``adcs-verify falsify SCENARIO.yaml --requirement ID --budget N [--seed S] [--out DIR]``

The space. Each dispersed number is one coordinate (a vector or matrix parameter with
``per_element`` has one per element; tied paths are one): its deviation d from the nominal, in
the dispersion's own unit (``%`` for a relative one), bounded by its distribution's support --
uniform and truncated normal [low, high], normal mean +- 3 sigma. The reference point of a
coordinate is its nominal (d = 0), or the bound nearest it when the distribution excludes it.
Zero-width dispersions are held at their only value and not searched.

The search. The simulator is batched: a batch of 20 members costs little more than one (the
kernel's per-member work is small against the per-batch build, evaluation and threading), so
every stage proposes a whole population and flies it as one ``fly_scenarios`` batch.

1. Global: differential evolution (``scipy.optimize.differential_evolution``, ``vectorized``:
   one batch per generation) minimising the requirement's normalised margin (margin / |limit|,
   the margin where the limit is 0). DE needs no gradient (a settling time or a count is
   piecewise constant in the parameters), copes with interactions between parameters, and its
   population maps one to one onto a batch. Its first generation is a Latin hypercube of the
   box with the nominal as its first row (the baseline, and a nominal that already fails is
   found at once). It stops at its share of the budget, when DE converges, or once a
   violation has been found and the best margin has not improved for three generations.
2. Shrink, greedy and batched. (a) Reset: every coordinate off its reference is reset alone,
   all in one batch; those whose reset keeps the violation are sorted (most violating first)
   and resetting the first 2, 3, ... of them together is tried in the next batch; the largest
   set that keeps the violation is reset; repeated until no single reset keeps it. This
   minimises the number of parameters off nominal. (b) Bisect: each remaining coordinate is
   moved toward its reference by a k-ary search (7 points a batch between the last passing and
   the first failing value, others held), down to 0.2 % of its range: the smallest deviations
   that still fail, one coordinate after the other.
3. Confirm: the counterexample file is written and flown exactly as ``adcs-verify FILE`` flies
   it (verify.counterexample: the values written in; if that does not fail -- the flight
   software is then designed on them -- the nominal with its dispersions pinned to them).

Noise. Every candidate flies with member 0's noise (``fly_scenarios(noise_of=0)``), the noise
the counterexample file flies with, so two candidates differ only in their parameters and a
violation found is the file's; stage 3 confirms it by flying the file.

The budget counts every flight (search, shrink, confirmation); invalid candidates (values the
schema refuses, e.g. a non-positive-definite inertia) are not flown and not counted.
Exit codes: 0 no violation within the budget, 1 a violation (counterexample written), 2 bad
input, 3 internal error.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from adcs.core.loader import ConfigError
from verify.plan import EXIT_NOT_ALL_PASS, EXIT_PASS, bad_input, guarded, prepare
from verify.search_space import Coordinate, coordinates, search_problem, values_of
from verify.verdicts import FAIL, Verdict

EXIT_NONE, EXIT_FOUND = EXIT_PASS, EXIT_NOT_ALL_PASS  # no violation within the budget; a counterexample
#: objective of a candidate that could not be judged (invalid, untested, error)
PENALTY = 1e6
#: bisection stops when the interval is below this fraction of the coordinate's range
BISECT_TOL = 0.002
#: points per bisection batch
BISECT_POINTS = 7
#: most simulations a search may take: as many as the largest campaign (--monte-carlo)
MAX_BUDGET = 100_000


@dataclass
class Eval:
    d: np.ndarray
    verdict: Verdict | None  # None: the schema refused the values
    objective: float
    note: str = ""

    @property
    def violated(self) -> bool:
        return self.verdict is not None and self.verdict.verdict == FAIL


def objective_of(v: Verdict | None) -> float:
    if v is None or v.margin is None or v.verdict not in ("pass", "fail"):
        return PENALTY
    return float(v.margin_normalised if v.margin_normalised is not None else v.margin)


class BudgetExhausted(Exception):
    pass


class Evaluator:
    """Flies candidate deviation vectors as batches, counting flights against the budget."""

    def __init__(self, plan, coords: list[Coordinate], requirement_index: int, budget: int, log=None):
        self.plan, self.coords, self.ireq, self.budget = plan, coords, requirement_index, budget
        self.used, self.history = 0, []
        self.log = log or (lambda msg: None)

    @property
    def remaining(self) -> int:
        return self.budget - self.used

    def values(self, d) -> dict:
        return values_of(self.plan.draws.params, self.coords, np.asarray(d, dtype=float))

    def __call__(self, points: list[np.ndarray], *, stage: str = "") -> list[Eval]:
        """Evaluate ``points`` (BudgetExhausted if they do not fit in what is left)."""
        from verify.campaign import fly_batches

        points = [np.asarray(p, dtype=float) for p in points]
        out: list[Eval | None] = [None] * len(points)
        scenarios, where = [], []
        for k, d in enumerate(points):
            try:
                scenarios.append(self.plan.draws.with_values(self.values(d)))
                where.append(k)
            except ConfigError as err:
                out[k] = Eval(d, None, PENALTY, note=err.problems[0].message)
        if len(scenarios) > self.remaining:
            raise BudgetExhausted
        if scenarios:
            result = fly_batches(self.plan, scenarios, noise_of=0)
            self.used += len(scenarios)
            for k, v in zip(where, result.verdicts[self.ireq]):
                out[k] = Eval(points[k], v, objective_of(v))
        self.history += [(stage, e) for e in out]
        return out


@dataclass
class Outcome:
    requirement: str
    coords: list[Coordinate]
    used: int
    budget: int
    best: Eval | None  # the search's smallest margin
    counterexample: Eval | None  # the shrunk violation (None: none found)
    confirmed: bool = False  # the written file, flown alone, fails the requirement
    form: str = ""  # the counterexample file's form (verify.counterexample): values or pinned
    file_verdict: Verdict | None = None  # the written file's own flight
    stages: dict = field(default_factory=dict)  # simulations per stage
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def off_nominal(self, e: Eval | None = None) -> list[tuple[Coordinate, float]]:
        e = e or self.counterexample
        return [(c, float(di)) for c, di in zip(self.coords, e.d) if di != c.ref]


def search(ev: Evaluator, seed: int, budget: int, log) -> Eval:
    """Stage 1: DE (a Latin hypercube first generation with the reference point first)."""
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    coords = ev.coords
    dim = len(coords)
    lo = np.array([c.lo for c in coords])
    hi = np.array([c.hi for c in coords])
    ref = np.array([c.ref for c in coords])
    size = int(np.clip(5 * dim, 10, 40))
    size = min(size, budget)
    rng = np.random.default_rng(seed)
    best: list[Eval] = []

    def keep(evals):
        for e in evals:
            if not best or e.objective < best[0].objective:
                best[:] = [e]

    if budget < 2 * size or size < 5:  # too little for DE: one Latin hypercube batch
        pts = [ref] + list(lo + (hi - lo) * qmc.LatinHypercube(d=dim, seed=rng).random(max(0, budget - 1)))
        keep(ev(pts, stage="search"))
        return best[0]
    init = lo + (hi - lo) * qmc.LatinHypercube(d=dim, seed=rng).random(size)
    init[0] = ref
    generations = budget // size - 1
    stall = {"best": math.inf, "since": 0, "gen": 0}

    def func(x):  # x: (dim, S)
        evals = ev([x[:, s] for s in range(x.shape[1])], stage="search")
        keep(evals)
        return np.array([e.objective for e in evals])

    def callback(intermediate_result):
        stall["gen"] += 1
        f = float(intermediate_result.fun)
        if f < stall["best"] - 1e-12:
            stall["best"], stall["since"] = f, 0
        else:
            stall["since"] += 1
        found = bool(best) and best[0].violated
        log(f"  generation {stall['gen']}: best normalised margin {f:+.4g}{' (violation)' if found else ''}, "
            f"{ev.used} simulations")
        return found and stall["since"] >= 3

    if generations >= 1:
        differential_evolution(func, list(zip(lo, hi)), init=init, maxiter=generations, vectorized=True,
                               updating="deferred", polish=False, tol=1e-6, atol=0.0, rng=rng, callback=callback)
    else:
        keep(ev(list(init), stage="search"))
    return best[0]


def shrink(ev: Evaluator, start: Eval, log) -> Eval:
    """Stage 2: fewest coordinates off their reference, then the smallest deviations."""
    coords = ev.coords
    ref = np.array([c.ref for c in coords])
    cur = start
    try:
        while True:  # (a) reset
            active = [i for i in range(len(coords)) if cur.d[i] != ref[i]]
            if not active:
                break
            # smallest normalised deviation first: the likeliest to be irrelevant
            active.sort(key=lambda i: abs(cur.d[i] - ref[i]) / (coords[i].hi - coords[i].lo))
            n = min(len(active), ev.remaining)
            if n == 0:
                break
            singles = []
            for i in active[:n]:
                d = cur.d.copy()
                d[i] = ref[i]
                singles.append(d)
            results = ev(singles, stage="shrink")
            ok = sorted([(e.objective, i, e) for i, e in zip(active[:n], results) if e.violated], key=lambda t: t[0])
            if not ok:
                break
            chosen = ok[0][2]
            if len(ok) > 1 and ev.remaining > 0:
                combos = []
                for j in range(2, min(len(ok), ev.remaining + 1) + 1):
                    d = cur.d.copy()
                    for _, i, _ in ok[:j]:
                        d[i] = ref[i]
                    combos.append(d)
                for e in ev(combos, stage="shrink"):
                    if e.violated:
                        chosen = e  # the last violating combination resets the most
            log(f"  reset: {sum(chosen.d != ref)} of {len(coords)} parameters off nominal, margin {chosen.verdict.margin:+.4g}")
            cur = chosen
        for i in sorted((i for i in range(len(coords)) if cur.d[i] != ref[i]),
                        key=lambda i: -abs(cur.d[i] - ref[i]) / (coords[i].hi - coords[i].lo)):  # (b) bisect
            passing, failing = ref[i], cur.d[i]  # resetting i lost the violation
            tol = BISECT_TOL * (coords[i].hi - coords[i].lo)
            while abs(failing - passing) > tol and ev.remaining > 0:
                q = min(BISECT_POINTS, ev.remaining)
                ts = passing + (failing - passing) * np.arange(1, q + 1) / (q + 1)
                cands = []
                for t in ts:
                    d = cur.d.copy()
                    d[i] = t
                    cands.append(d)
                results = ev(cands, stage="shrink")
                k = next((k for k, e in enumerate(results) if e.violated), None)
                if k is None:
                    passing = ts[-1]
                else:
                    cur, failing = results[k], ts[k]
                    passing = ts[k - 1] if k > 0 else passing
            log(f"  bisect {coords[i].name}: {failing:+.6g} {coords[i].unit} (passes at {passing:+.6g}), margin {cur.verdict.margin:+.4g}")
    except BudgetExhausted:
        log("  budget exhausted while shrinking")
    return cur


def falsify(plan, requirement: str, budget: int, log=None) -> Outcome:
    """Search and shrink within ``budget`` simulations; ``plan`` from verify.plan.prepare (a
    scenario with dispersions). The caller confirms the counterexample (verify.counterexample)."""
    log = log or (lambda msg: None)
    started = time.perf_counter()
    ireq = [s.requirement.id for s in plan.selected].index(requirement)
    coords = coordinates(plan.draws.params)
    ev = Evaluator(plan, coords, ireq, budget, log)
    reserve = min(budget // 3, 4 * len(coords) + 3 * BISECT_POINTS + 2)
    log(f"searching {len(coords)} dispersed parameters for the smallest margin of {requirement} "
        f"(differential evolution, budget {budget}: {budget - reserve} for the search) ...")
    best = search(ev, plan.seed, max(1, budget - reserve), log)
    if not best.violated and ev.remaining > 0:  # the shrink's reserve, unused: one more Latin hypercube batch
        from scipy.stats import qmc

        lo, hi = np.array([c.lo for c in coords]), np.array([c.hi for c in coords])
        extra = lo + (hi - lo) * qmc.LatinHypercube(d=len(coords), seed=np.random.default_rng(plan.seed + 1)).random(ev.remaining)
        best = min([best] + ev(list(extra), stage="search"), key=lambda e: e.objective)
    stages = {"search": ev.used}
    out = Outcome(requirement, coords, ev.used, budget, best, None, stages=stages)
    if not best.violated:
        out.seconds = time.perf_counter() - started
        return out
    log(f"violation found (margin {best.verdict.margin:+.4g} {best.verdict.unit}); shrinking ...")
    out.counterexample = shrink(ev, best, log)
    stages["shrink"] = ev.used - stages["search"]
    out.used = ev.used
    out.seconds = time.perf_counter() - started
    return out


# -- the command ---------------------------------------------------------------------------------------

def _fmt(x: float) -> str:
    return f"{x:.6g}"


def summary_table(outcome: Outcome, plan) -> str:
    e = outcome.counterexample or outcome.best
    v = e.verdict
    lines = [f"falsify {outcome.requirement} on {plan.path} (run seed {plan.seed}):"]
    b = outcome.best.verdict
    if b is not None:
        lines.append(f"  smallest margin of the search  {b.margin:+.6g} {b.unit} ({b.verdict}: {b.value:.6g} {b.comparison} {b.limit:g})")
    if outcome.counterexample is not None:
        lines.append(f"  counterexample margin          {v.margin:+.6g} {v.unit} ({v.verdict}: {v.value:.6g} {v.comparison} {v.limit:g})")
        f = outcome.file_verdict
        if f is not None:
            lines.append(f"  the written file, flown alone  {f.margin:+.6g} {f.unit} ({f.verdict}; {outcome.form} form)"
                         + ("" if outcome.confirmed else "  NOT REPRODUCED"))
        off = outcome.off_nominal()
        lines.append(f"  parameters off nominal         {len(off)} of {len(outcome.coords)}")
        if off:
            w = max(len(c.name) for c, _ in off)
            lines.append(f"    {'parameter':<{w}}  {'nominal':>12}  {'deviation':>14}  {'value':>12}")
            for c, d in off:
                lines.append(f"    {c.name:<{w}}  {_fmt(c.nominal):>12}  {f'{d:+.4g} {c.unit}'.rstrip():>14}  {_fmt(c.value(d)):>12}")
    st = ", ".join(f"{k} {n}" for k, n in outcome.stages.items())
    lines.append(f"  simulations used               {outcome.used} of {outcome.budget} ({st}; {outcome.seconds:.1f} s wall)")
    lines += [f"  note: {n}" for n in outcome.notes]
    return "\n".join(lines)


def falsify_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="adcs-verify falsify",
        description="Search a scenario's dispersions for a violation of one requirement and write the minimal counterexample.")
    parser.add_argument("scenario", type=Path, metavar="SCENARIO.yaml")
    parser.add_argument("--requirement", required=True, metavar="ID", help="the requirement to falsify (one the scenario verifies)")
    parser.add_argument("--budget", type=int, default=200, metavar="N", help="most simulations, shrinking included (default 200)")
    parser.add_argument("--seed", type=int, help="the run seed (default: the scenario's)")
    parser.add_argument("--out", type=Path, default=Path("."), metavar="DIR",
                        help="write the counterexample and falsify.json here (default: the current directory)")
    args = parser.parse_args(argv)
    if not 1 <= args.budget <= MAX_BUDGET:
        parser.error(f"--budget={args.budget}: expected a whole number of simulations from 1 to {MAX_BUDGET}")
    if args.seed is not None and not 0 <= args.seed <= 2**63 - 1:
        parser.error(f"--seed={args.seed}: expected a whole number from 0 to 2**63 - 1")
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    return guarded(lambda: _falsify(args, argv, log))


def _falsify(args, argv, log) -> int:
    from verify.counterexample import counterexample_path, write_confirmed
    from verify.output import OutputDirError, check_output_dir, write_bytes

    try:
        plan = prepare(args.scenario, args.seed)
    except ConfigError as err:
        return bad_input([problem.one_line() for problem in err.problems])
    problem = search_problem(plan, args.requirement, "falsification searches their space")
    if problem is not None:
        return bad_input([problem])
    try:
        check_output_dir(args.out)
    except OutputDirError as err:
        return bad_input([str(err)])
    outcome = falsify(plan, args.requirement, max(1, args.budget - 2), log)  # 2 left to confirm the file
    outcome.budget = args.budget
    command = "adcs-verify falsify " + " ".join(shlex.quote(a) for a in argv)
    report = {
        "scenario": str(args.scenario), "requirement": args.requirement, "seed": plan.seed, "budget": args.budget,
        "command": command, "best": _eval_json(outcome, outcome.best),
    }
    if outcome.counterexample is None:
        print(summary_table(outcome, plan))
        report |= {"simulations": outcome.used, "stages": outcome.stages, "counterexample": None}
        write_bytes(args.out / "falsify.json", json.dumps(report, indent=2).encode() + b"\n")
        log(f"no violation of {args.requirement} found in {outcome.used} simulations; wrote {args.out / 'falsify.json'}")
        return EXIT_NONE
    target = counterexample_path(args.out, plan.path, args.requirement)
    before = outcome.used
    ev = _Counter(before)
    form, verdict, reproduced = write_confirmed(target, plan, outcome, command, ev)
    outcome.used, outcome.stages["confirm"] = ev.used, ev.used - before
    outcome.confirmed, outcome.form, outcome.file_verdict = reproduced, form, verdict
    if not reproduced:
        outcome.notes.append(f"flown alone ({form} form) the file gives {verdict.verdict} (margin {verdict.margin}): "
                             "the search's violation does not reproduce (the flight software designed on the written values?)")
    print(summary_table(outcome, plan))
    report |= {"simulations": outcome.used, "stages": outcome.stages, "notes": outcome.notes,
               "counterexample": _eval_json(outcome, outcome.counterexample) | {"file": str(target), "form": form,
                                                                               "reproduced": reproduced, "file_margin": verdict.margin}}
    write_bytes(args.out / "falsify.json", json.dumps(report, indent=2).encode() + b"\n")
    print(f"wrote {target} ({form} form{'' if reproduced else ', NOT reproduced'}; reproduce: adcs-verify {shlex.quote(str(target))})")
    return EXIT_FOUND


class _Counter:
    def __init__(self, used: int):
        self.used = used


def _eval_json(outcome: Outcome, e: Eval) -> dict:
    v = e.verdict
    return {
        "verdict": None if v is None else v.verdict, "value": None if v is None else v.value,
        "margin": None if v is None else v.margin, "margin_normalised": None if v is None else v.margin_normalised,
        "off_nominal": [{"parameter": c.name, "deviation": d, "unit": c.unit, "value": c.value(d)}
                        for c, d in outcome.off_nominal(e)],
    }
