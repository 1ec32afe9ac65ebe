"""Global sensitivity analysis: which of a scenario's dispersed parameters drive one
requirement's value, and how much of its variance is the members' noise.

``adcs-verify sensitivity SCENARIO.yaml --requirement ID [--method sobol|morris] --budget N
--out DIR [--seed S] [--workers N | --scheduler ADDR] [--report FILE.html]``

The space is falsification's (verify.search_space): one coordinate per dispersed number, its
deviation from nominal, on its distribution's support (uniform and truncated normal [low,
high], normal mean +- 3 sigma), sampled uniformly over that box: the indices rank the
parameters over their whole tolerance, not under the draws' distribution. SALib gives the
designs and the estimators:

* ``sobol`` (default): Saltelli's extension of the scrambled Sobol' sequence without second
  order (``SALib.sample.sobol``: N (D + 2) points for D coordinates) and the first- and
  total-order indices S1, ST with bootstrap 95 % intervals (``SALib.analyze.sobol``). N is a
  power of 2 (the sequence's balance) and at least 8.
* ``morris``: N trajectories of D + 1 points on a 4-level grid (``SALib.sample.morris``) and
  the elementary effects' mean absolute value mu_star and spread sigma (``SALib.analyze.morris``),
  in the requirement's unit; N at least 4.

Noise. Every design point flies twice, each batch of points as one ``fly_scenarios`` batch:
with member 0's noise for every point (as falsification flies: the indices are those of the
value as a function of the parameters alone) and with its own (point k as member k + 1). With
Y_f the first value and Y_o the second, the noise variance is sigma_n^2 = mean((Y_o - Y_f)^2) / 2
(two independent noise draws at the same parameters) and ``explained_by_dispersions`` =
1 - sigma_n^2 / Var(Y_o), clipped to [0, 1]: the share of the value's variance over the box that
the dispersions explain. The flights are 2 N (D + 2) (Sobol) or 2 N (D + 1) (Morris); N is the
largest the budget allows, and a budget below the smallest N is bad input.

Writes ``DIR/sensitivity.json`` {requirement, method, samples (flights), base_samples (N), seed,
parameters: [{parameter, S1, S1_conf, ST, ST_conf, mu_star, sigma}] ranked by ST (Morris:
mu_star), a field the method does not compute null, explained_by_dispersions} and
``DIR/sensitivity_<ID>.png``; ``--report`` an HTML page with the block. Exit codes: 0 written,
1 a design point's flight gave no value (untested or error: the estimators need every one;
nothing written), 2 bad input, 3 internal error.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from adcs.core.loader import ConfigError
from verify.plan import EXIT_NOT_ALL_PASS, EXIT_PASS, bad_input, guarded, prepare
from verify.search_space import Coordinate, coordinates, search_problem, values_of

METHODS = ("sobol", "morris")
#: the smallest base sample of each method (Sobol: a power of 2)
MIN_BASE = {"sobol": 8, "morris": 4}
#: Morris grid levels
MORRIS_LEVELS = 4
#: bootstrap resamples of the confidence intervals
RESAMPLES = 1000


def points_per_base(method: str, dim: int) -> int:
    """Design points per base sample: D + 2 (Sobol without second order), D + 1 (a Morris trajectory)."""
    return dim + 2 if method == "sobol" else dim + 1


def flights(method: str, dim: int, base: int) -> int:
    """Flights of a design of base sample ``base``: each point with member 0's noise and its own."""
    return 2 * base * points_per_base(method, dim)


def base_sample(method: str, dim: int, budget: int) -> int | None:
    """The largest base sample within ``budget`` flights (Sobol: a power of 2), None below MIN_BASE."""
    n = budget // flights(method, dim, 1)
    if method == "sobol":
        n = 1 << (n.bit_length() - 1) if n >= 1 else 0
    return n if n >= MIN_BASE[method] else None


def problem_of(coords: list[Coordinate]) -> dict:
    """SALib's problem: one variable per coordinate, bounded by its support."""
    return {"num_vars": len(coords), "names": [c.name for c in coords], "bounds": [[c.lo, c.hi] for c in coords]}


def design(method: str, problem: dict, base: int, seed: int) -> np.ndarray:
    """The design's deviations, (points, D)."""
    if method == "sobol":
        from SALib.sample import sobol

        return sobol.sample(problem, base, calc_second_order=False, seed=seed)
    from SALib.sample import morris

    return morris.sample(problem, base, num_levels=MORRIS_LEVELS, seed=seed)


def analyse(method: str, problem: dict, x: np.ndarray, y: np.ndarray, seed: int) -> list[dict]:
    """Each coordinate's indices ({parameter, S1, S1_conf, ST, ST_conf, mu_star, sigma}, None
    where the method computes none), ranked by ST (Morris: mu_star), largest first."""
    nothing = dict.fromkeys(("S1", "S1_conf", "ST", "ST_conf", "mu_star", "sigma"))
    if method == "sobol":
        from SALib.analyze import sobol

        si = sobol.analyze(problem, y, calc_second_order=False, num_resamples=RESAMPLES, seed=seed)
        keys, rank = ("S1", "S1_conf", "ST", "ST_conf"), "ST"
    else:
        from SALib.analyze import morris

        si = morris.analyze(problem, x, y, num_resamples=RESAMPLES, num_levels=MORRIS_LEVELS, seed=seed)
        keys, rank = ("mu_star", "sigma"), "mu_star"
    rows = [{"parameter": name} | nothing | {k: _number(si[k][i]) for k in keys} for i, name in enumerate(problem["names"])]
    return sorted(rows, key=lambda r: -r[rank] if r[rank] is not None else np.inf)


def _number(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def explained_by_dispersions(fixed: np.ndarray, own: np.ndarray) -> float | None:
    """1 - sigma_n^2 / Var(own), sigma_n^2 = mean((own - fixed)^2) / 2, clipped to [0, 1]; None
    when the value does not vary."""
    total = float(np.var(own))
    if not total > 0.0:
        return None
    return float(np.clip(1.0 - 0.5 * float(np.mean((own - fixed) ** 2)) / total, 0.0, 1.0))


def design_scenarios(plan, coords: list[Coordinate], x: np.ndarray) -> list:
    """The scenario of every design point (ConfigError at the dispersion whose value the schema refuses)."""
    return [plan.draws.with_values(values_of(plan.draws.params, coords, d), "a design point's values") for d in x]


def fly_design(plan, scenarios: list, engine=None):
    """Every requirement's verdicts at every design point (two verify.campaign.ChunkResults):
    with member 0's noise, and with its own (point k as member k + 1); a batch of points at a
    time (verify.campaign.fly_batches)."""
    from verify.campaign import fly_batches

    return fly_batches(plan, scenarios, noise_of=0, engine=engine), fly_batches(plan, scenarios, first=1, engine=engine)


def sensitivity_document(requirement: str, method: str, seed: int, base: int, parameters: list[dict],
                         fixed: np.ndarray, own: np.ndarray) -> dict:
    """sensitivity.json's document."""
    return {"requirement": requirement, "method": method, "samples": int(fixed.size + own.size), "base_samples": base,
            "seed": seed, "parameters": parameters, "explained_by_dispersions": explained_by_dispersions(fixed, own)}


def summary_table(doc: dict, plan, budget: int, dim: int, unit: str, seconds: float) -> str:
    """The printed result: the base sample and flights chosen, the ranked indices, the noise's share."""
    n, method = doc["base_samples"], doc["method"]
    per = f"{n} x ({dim} + {points_per_base(method, dim) - dim})"
    lines = [f"sensitivity of {doc['requirement']} on {plan.path} ({method}, run seed {doc['seed']}):",
             f"  base sample N = {n}: {per} design points, each flown with member 0's noise and with its own: "
             f"{doc['samples']} flights of the budget {budget}"]
    w = max(len(p["parameter"]) for p in doc["parameters"])
    f = lambda x, c: "-" if x is None else (f"{x:.3f}" if c is None else f"{x:.3f} +- {c:.3f}")  # noqa: E731
    if method == "sobol":
        lines.append(f"    {'parameter':<{w}}  {'S1 (95 %)':>16}  {'ST (95 %)':>16}")
        lines += [f"    {p['parameter']:<{w}}  {f(p['S1'], p['S1_conf']):>16}  {f(p['ST'], p['ST_conf']):>16}" for p in doc["parameters"]]
    else:
        lines.append(f"    {'parameter':<{w}}  {'mu_star [' + unit + ']':>16}  {'sigma [' + unit + ']':>16}")
        lines += [f"    {p['parameter']:<{w}}  {f(p['mu_star'], None):>16}  {f(p['sigma'], None):>16}" for p in doc["parameters"]]
    e = doc["explained_by_dispersions"]
    lines.append("  explained by the dispersions   " + ("- (the value does not vary)" if e is None else
                                                      f"{100 * e:.1f} % of the variance (noise {100 * (1 - e):.1f} %)"))
    lines.append(f"  flights                        {doc['samples']} ({seconds:.1f} s wall, {doc['samples'] / seconds:.1f} flights/s)")
    return "\n".join(lines)


def sensitivity_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="adcs-verify sensitivity",
        description="Global sensitivity analysis of one requirement over a scenario's dispersions (SALib: Sobol or Morris), "
                    "with the share of its variance that is noise.")
    parser.add_argument("scenario", type=Path, metavar="SCENARIO.yaml")
    parser.add_argument("--requirement", required=True, metavar="ID", help="the requirement whose value is analysed")
    parser.add_argument("--method", choices=METHODS, default="sobol", help="sobol (S1, ST; default) or morris (mu_star, sigma)")
    parser.add_argument("--budget", type=int, required=True, metavar="N", help="most flights; the base sample is the largest it allows")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="write sensitivity.json and sensitivity_<ID>.png here")
    parser.add_argument("--report", type=Path, metavar="FILE.html", help="also write the result as an HTML report")
    parser.add_argument("--seed", type=int, help="the run seed, of the noise, the design and the bootstrap (default: the scenario's)")
    parser.add_argument("--workers", type=int, metavar="N", help="fly the batches on a local Dask cluster of N worker processes")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="fly the batches on the Dask cluster at ADDRESS (tcp://host:8786)")
    args = parser.parse_args(argv)
    if args.budget < 1:
        parser.error(f"--budget={args.budget}: expected at least 1 flight")
    if args.seed is not None and not 0 <= args.seed <= 2**63 - 1:
        parser.error(f"--seed={args.seed}: expected a whole number from 0 to 2**63 - 1")
    if args.workers is not None and not 1 <= args.workers <= 512:
        parser.error(f"--workers={args.workers}: expected a whole number from 1 to 512")
    if args.workers is not None and args.scheduler is not None:
        parser.error("give --workers (a local cluster) or --scheduler (an existing one), not both")
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    return guarded(lambda: _sensitivity(args, log))


def _checked(args) -> tuple[object, list, int, np.ndarray, list] | list[str]:
    """(plan, coordinates, base sample, design, the design's scenarios), or the problems (bad input)."""
    from verify.output import OutputDirError, check_output_dir, check_output_file

    try:
        plan = prepare(args.scenario, args.seed)
    except ConfigError as err:
        return [problem.one_line() for problem in err.problems]
    problem = search_problem(plan, args.requirement, "a sensitivity analysis varies them")
    if problem is not None:
        return [problem]
    coords = coordinates(plan.draws.params)
    base = base_sample(args.method, len(coords), args.budget)
    if base is None:
        least = flights(args.method, len(coords), MIN_BASE[args.method])
        return [f"--budget={args.budget}: too small for {args.method} over {len(coords)} dispersed parameters: at least "
                f"{least} flights (base sample {MIN_BASE[args.method]} x {points_per_base(args.method, len(coords))} design "
                "points, each flown with member 0's noise and with its own)"]
    try:
        check_output_dir(args.out)
        if args.report is not None:
            check_output_file(args.report, "--report")
    except OutputDirError as err:
        return [str(err)]
    x = design(args.method, problem_of(coords), base, plan.seed)
    try:
        scenarios = design_scenarios(plan, coords, x)
    except ConfigError as err:
        return [problem.one_line() for problem in err.problems]
    return plan, coords, base, x, scenarios


def _sensitivity(args, log) -> int:
    from verify.output import write_bytes
    from verify.report.plots import plot_sensitivity
    from verify.report.results import dumps, finite_tree

    checked = _checked(args)
    if isinstance(checked, list):
        return bad_input(checked)
    plan, coords, base, x, scenarios = checked
    engine = _engine(args, log)
    if isinstance(engine, str):
        return bad_input([engine])
    ireq = [s.requirement.id for s in plan.selected].index(args.requirement)
    log(f"sensitivity of {args.requirement} ({args.method}): {len(coords)} dispersed parameters, base sample {base}, "
        f"{2 * len(scenarios)} flights ...")
    started = time.perf_counter()
    try:
        fixed, own = (result.verdicts[ireq] for result in fly_design(plan, scenarios, engine))
    finally:
        if engine is not None:
            engine.close()
    seconds = time.perf_counter() - started
    missing = [v for v in fixed + own if v.value is None]
    if missing:
        log(f"adcs-verify: {len(missing)} of {2 * len(scenarios)} flights gave {args.requirement} no value "
            f"({missing[0].verdict}: {missing[0].note}); the estimators need every design point: nothing written")
        return EXIT_NOT_ALL_PASS
    y_fixed, y_own = (np.array([v.value for v in vs], dtype=float) for vs in (fixed, own))
    parameters = analyse(args.method, problem_of(coords), x, y_fixed, plan.seed)
    doc = finite_tree(sensitivity_document(args.requirement, args.method, plan.seed, base, parameters, y_fixed, y_own))
    print(summary_table(doc, plan, args.budget, len(coords), fixed[0].unit, seconds))
    png = args.out / f"sensitivity_{args.requirement}.png"
    write_bytes(args.out / "sensitivity.json", dumps(doc).encode())
    write_bytes(png, plot_sensitivity(doc, fixed[0].unit, scenario_name=plan.scenario.name))
    log(f"wrote {args.out / 'sensitivity.json'} and {png}")
    if args.report is not None:
        from verify.report.html import sensitivity_report

        write_bytes(args.report, sensitivity_report(doc, png.read_bytes(), scenario=str(plan.path)))
        log(f"wrote {args.report}")
    return EXIT_PASS


def _engine(args, log):
    """The Dask engine the batches fly on (None: in this process), or the problem (an unreachable scheduler)."""
    if args.workers is None and args.scheduler is None:
        return None
    from verify.distributed import DaskEngine, SchedulerUnreachable

    try:
        return DaskEngine(scheduler=args.scheduler, workers=args.workers, log=log)
    except SchedulerUnreachable as err:
        return str(err)
