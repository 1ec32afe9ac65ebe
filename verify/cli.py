"""adcs-verify SCENARIO.yaml [MORE.yaml ...] [--out DIR] [--report FILE.html] [--seed N] [--monte-carlo N | --member K]
[--workers N | --scheduler ADDRESS] [--format text|markdown]
[--baseline FILE.json [--update-baseline] [--tolerances FILE.yaml]] [--tap FILE] [--no-cache]
adcs-verify falsify SCENARIO.yaml --requirement ID [--budget N] [--seed N] [--out DIR] (verify.falsify, docs/robustness.md)
adcs-verify compare A B [--tolerances FILE.yaml] [--signals NAME,...] [--out DIR] (verify.gates.compare)

Exit codes: 0 every requirement passes; 1 any fail, untested or error, or (--baseline) any
margin regressed; 2 bad input (usage,
YAML, schema: one message per problem naming file, line and field); 3 internal error.
Everything that can be checked without flying is checked first, for every scenario: the
schemas, the requirement files, the requirements against what the scenario records (signals,
body axes, events, conditions, units: verify.preflight), the files a scenario names, the
controller design, the orbit and environment, and the output paths. Bad input writes nothing. Outputs are
written file by file through a temporary name (verify.output), so an existing file is only
ever replaced by a complete new one.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path

import adcs
from adcs._jit_cache import kernel_is_cached
from adcs.config.build import BuiltScenario, build
from adcs.config.loader import ConfigError, FieldError, load_yaml, locate, validate
from adcs.config.scenario_schema import Scenario
from adcs.run import preview_signals, run_scenario
from verify import preflight, result_cache, streamed
from verify.campaign import Draws, draws_of
from verify.evaluate import evaluate_batch
from verify.gates.gate import Gate, add_options
from verify.output import OutputDirError, check_output_dir, check_output_file, write_bytes, write_with
from verify.provenance import git_state
from verify.report.findings import findings, findings_text
from verify.report.parameters import effective_parameters
from verify.report.junit import junit_document
from verify.report.matrix import markdown_matrix, matrix_text
from verify.report.results import dumps, results_document
from verify.report.thrust_events import thrust_events_csv
from verify.requirements import RequirementFile

EXIT_PASS, EXIT_NOT_ALL_PASS, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


@dataclass(frozen=True)
class Plan:
    path: Path
    scenario: Scenario
    selected: list[preflight.Selected]  # the requirements that apply, with where they are written
    built: BuiltScenario  # the nominal run, or member ``member`` alone
    seed: int = 0  # the run seed
    members: int = 1  # a campaign of members 0..members-1 when > 1 (verify.campaign)
    member: int | None = None  # one member of the campaign, alone
    draws: Draws | None = None  # the scenario's dispersions


def prepare(path: Path, seed: int | None = None, members: int = 1, member: int | None = None) -> Plan:
    """Validate a scenario and the requirement files it names, select the requirements, check
    its dispersions and every member's draws (``members`` of them, or member ``member``), build
    the nominal run (or that member) with ``seed`` (None: the scenario's), and check the
    requirements against what it will record: everything short of flying. Raises ConfigError
    naming file, line and field."""
    data, marks = load_yaml(path)
    scenario = validate(Scenario, data, marks, path)
    run_seed = scenario.simulation.seed if seed is None else seed
    selected = []
    for i, ref in enumerate(scenario.requirements):
        req_path = (path.parent / ref.file).resolve()
        if not req_path.is_file():
            raise locate(path, marks, FieldError(("requirements", i, "file"), f"requirement file {ref.file!r} not found (looked for {req_path})"))
        req_data, req_marks = load_yaml(req_path)
        file = validate(RequirementFile, req_data, req_marks, req_path)
        entries = [preflight.Selected(r, req_path, req_marks, k) for k, r in enumerate(file.requirements)]
        by_id = {e.requirement.id: e for e in entries}
        if ref.ids is None:
            selected += [e for e in entries if scenario.spacecraft.name in e.requirement.applies_to]
            continue
        for j, rid in enumerate(ref.ids):
            key = ("requirements", i, "ids", j)
            if rid not in by_id:
                raise locate(path, marks, FieldError(key, f"no requirement {rid!r} in {ref.file} (it has {', '.join(by_id)})"))
            if scenario.spacecraft.name not in by_id[rid].requirement.applies_to:
                raise locate(path, marks, FieldError(
                    key, f"{rid} applies to {by_id[rid].requirement.applies_to}, not to spacecraft {scenario.spacecraft.name!r}"
                ))
            selected.append(by_id[rid])
    try:
        draws = draws_of(path, data, marks, scenario, run_seed)
        if member is None and members == 1 and draws is not None and all(p.spec.scale() == 0.0 for p in draws.params):
            member = 0  # every dispersion pinned (zero width): the scenario flies as its one member (verify.counterexample)
        if member is not None:
            built = build(scenario, path.parent, seed=run_seed, first_member=member,
                          members=None if draws is None else [draws.scenario(member)])
        else:
            for k in range(members if draws is not None and members > 1 else 0):
                draws.scenario(k)  # every member's draws are valid before anything flies
            built = build(scenario, path.parent, seed=run_seed)
    except FieldError as err:
        raise locate(path, marks, err) from None
    has = {name for name, present in (
        ("environment", scenario.environment is not None), ("guidance", built.guidance.thrust is not None),
        ("targets", bool(scenario.targets)), ("observations", bool(scenario.observations))) if present}
    preflight.check(selected, preview_signals(built), has, scenario.name)
    return Plan(path=path, scenario=scenario, selected=selected, built=built, seed=run_seed, members=members,
                member=member, draws=draws)


def _run_dir_names(plans: list[Plan]) -> list[str]:
    names, seen = [], {}
    for plan in plans:
        stem = plan.path.stem
        seen[stem] = seen.get(stem, 0) + 1
        names.append(stem if seen[stem] == 1 else f"{stem}-{seen[stem]}")
    return names


def execute(plans: list[Plan], out: Path | None, report: Path | None, log, engine=None, use_cache: bool = True) -> list[dict]:
    """Fly every scenario (a campaign in chunks, verify.campaign, through ``engine`` when given:
    verify.distributed), or take its cached result (verify.result_cache), evaluate its
    requirements on every member, write artefacts; returns the runs."""
    runs = []
    cache_root = result_cache.cache_root() if use_cache else None
    compile_note = not kernel_is_cached("simulation._fly_members")
    for plan, dir_name in zip(plans, _run_dir_names(plans)):
        sim = plan.scenario.simulation
        if sim.stream is not None:  # a long run, streamed to OUT/<run>/stream/ and evaluated from there
            log(f"flying {plan.path} ({sim.duration_s:g} s simulated, step {sim.step_s:g} s, streamed) ...")
            started = time.perf_counter()
            runs.append(streamed.execute_streamed(plan, dir_name, out, log))
            log(f"  done in {time.perf_counter() - started:.2f} s wall (flown and evaluated)")
            continue
        key = result_cache.run_key(plan.path, plan.scenario, seed=plan.seed, members=plan.members, member=plan.member)
        built = plan.built
        run = {
            "name": dir_name,
            "scenario": str(plan.path),
            "scenario_sha256": key["scenario_sha256"],
            "seed": plan.seed,
            "spacecraft": plan.scenario.spacecraft.name,
            "description": plan.scenario.description,
            "members": plan.members,
            "member": plan.member,
            "selected": plan.selected,
            "controller_design": None if built.design is None else built.design.summary(),
            "parameters": effective_parameters(plan.scenario, plan.path),
            "git": git_state(plan.path.resolve().parent),
        }
        run_dir = None if out is None else out / dir_name
        keeps_figures = out is not None or report is not None
        entry = None if cache_root is None else result_cache.load(cache_root, key, signals=out is not None, figures=keeps_figures)
        if entry is not None:
            log(f"{plan.path}: cached result used (stored {entry.stored_utc}); --no-cache flies it again")
            run |= {"results": entry.results, **entry.fields, "figures": entry.figures(),
                    "cache": {"hit": True, "stored_utc": entry.stored_utc}}
            if run_dir is not None:
                entry.extract_flight_files(run_dir)
        else:
            if compile_note:
                log("compiling the simulation kernel for this machine (once, about a minute; cached afterwards) ...")
                compile_note = False
            flown = _fly(plan, run_dir, keeps_figures, log, engine)
            run |= flown | {"cache": {"hit": False}}
            if cache_root is not None:
                flight_files = {} if run_dir is None else {p.name: p for p in (run_dir / "signals.npz", run_dir / "thrust_events.csv") if p.is_file()}
                fields = {k: flown[k] for k in ("findings", "signals_members", "member_parameters")}
                try:
                    result_cache.store(cache_root, key, flown["results"], fields, flown["figures"] if keeps_figures else None, flight_files)
                except OSError as exc:  # an unwritable cache costs the next run its flight, never this one
                    log(f"adcs-verify: could not cache the result of {plan.path} ({exc.strerror or exc})")
        runs.append(run)
        if run_dir is not None:
            if run["controller_design"] is not None:
                write_bytes(run_dir / "controller_design.txt", run["controller_design"].encode() + b"\n")
            write_bytes(run_dir / "findings.txt", findings_text(run["findings"]).encode() + b"\n")
            for name, png in run["figures"].items():
                write_bytes(run_dir / name, png)
            log(f"  wrote {run_dir}/ (signals.npz, findings.txt, {len(run['figures'])} plots)")
    return runs


def _fly(plan: Plan, run_dir: Path | None, keeps_figures: bool, log, engine) -> dict:
    """Fly one scenario and evaluate it: its results, findings, signals_members, member_parameters
    and figures (none unless kept); writes signals.npz and thrust_events.csv into ``run_dir``."""
    sim = plan.scenario.simulation
    n = plan.members
    log(f"flying {plan.path} ({sim.duration_s:g} s simulated, step {sim.step_s:g} s"
        + (f", {n} members" if n > 1 else "") + (f", member {plan.member}" if plan.member is not None else "") + ") ...")
    started = time.perf_counter()
    if n > 1:
        from verify.campaign_run import fly_campaign

        checkpoint = None if run_dir is None else run_dir / "campaign"
        results, signals, signal_members, values = fly_campaign(plan, log, checkpoint=checkpoint, engine=engine)
    else:
        built, signals = run_scenario(plan.scenario, plan.path, built=plan.built)
        results = [evaluate_batch(sel.requirement, signals) for sel in plan.selected]
        if plan.member is not None:
            results = [replace(r, members=[replace(v, member=plan.member) for v in r.members]) for r in results]
        signal_members = [0 if plan.member is None else plan.member]
        values = [] if plan.draws is None or plan.member is None else [plan.draws.values(plan.member)]
    log(f"  done in {time.perf_counter() - started:.2f} s wall")
    flown = {
        "results": results,
        "findings": findings(signals),
        "signals_members": signal_members,
        "member_parameters": [{"member": (plan.member if plan.member is not None else k), "values": v} for k, v in enumerate(values)],
        "figures": {},
    }
    if keeps_figures:
        # plots cost matplotlib's import (0.3 s) and the drawing: only a run that keeps them pays
        from verify.report.figures import campaign_figures, run_figures

        flown["figures"] = run_figures(flown | {"selected": plan.selected}, signals, plan.scenario, members=signal_members)
        if n > 1:
            flown["figures"] |= campaign_figures(flown, plan.scenario)
    if run_dir is not None:
        write_with(run_dir / "signals.npz", signals.save)
        if n == 1 and plan.built.guidance.firings.times_s.size:
            write_bytes(run_dir / "thrust_events.csv", thrust_events_csv(plan.built, signals).encode())
    return flown


def _internal_error(exc: Exception, out: Path | None) -> int:
    """The contract for a bug: exit 3 with one line; the traceback goes to OUT/internal-error.log."""
    detail = traceback.format_exc()
    where = ""
    if out is not None:
        try:
            write_bytes(out / "internal-error.log", detail.encode())
            where = f" (traceback in {out / 'internal-error.log'})"
        except OSError:
            pass
    print(f"adcs-verify: internal error: {type(exc).__name__}: {exc}{where}", file=sys.stderr)
    return EXIT_INTERNAL


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == "falsify":
        from verify.falsify import falsify_main

        return falsify_main(argv[1:])
    if argv and argv[0] == "compare":
        from verify.gates.compare import main as compare_main

        return compare_main(argv[1:])
    parser = argparse.ArgumentParser(
        prog="adcs-verify", description="Fly ADCS scenarios and verify their requirements."
    )
    parser.add_argument("scenarios", nargs="+", type=Path, metavar="SCENARIO.yaml")
    parser.add_argument("--out", type=Path, help="write signals, plots, results.json and junit.xml here")
    parser.add_argument("--report", type=Path, metavar="FILE.html", help="write the design-review report (one self-contained HTML file)")
    parser.add_argument("--format", choices=("text", "markdown"), default="text", help="the matrix on stdout: text (default) or markdown")
    parser.add_argument("--seed", type=int, help="override every scenario's seed")
    parser.add_argument("--monte-carlo", "--members", type=int, default=1, metavar="N", dest="members",
                        help="fly a campaign of N members (0..N-1), each with its own draws of the scenario's dispersions "
                             "and its own noise, all derived from the run seed and its number; report pass fractions "
                             "with Clopper-Pearson intervals (--members is the same)")
    parser.add_argument("--member", type=int, metavar="K", help="fly member K of the campaign alone (reproduces it bit for bit)")
    parser.add_argument("--workers", type=int, metavar="N", help="fly a campaign's chunks on a local Dask cluster of N worker processes")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="fly a campaign's chunks on the Dask cluster at ADDRESS (tcp://host:8786)")
    add_options(parser)
    parser.add_argument("--version", action="version", version=f"adcs-verify {adcs.__version__}")
    args = parser.parse_args(argv)  # usage errors exit 2
    log = lambda msg: print(msg, file=sys.stderr, flush=True)
    if args.seed is not None and not 0 <= args.seed <= 2**63 - 1:
        parser.error(f"--seed={args.seed}: expected a whole number from 0 to 2**63 - 1")
    if not 1 <= args.members <= 100_000:
        parser.error(f"--monte-carlo={args.members}: expected a whole number from 1 to 100000")
    if args.member is not None and not 0 <= args.member <= 2**31:
        parser.error(f"--member={args.member}: expected a member number from 0")
    if args.member is not None and args.members > 1:
        parser.error("--member K flies one member alone: it does not combine with --monte-carlo")
    if args.workers is not None and not 1 <= args.workers <= 512:
        parser.error(f"--workers={args.workers}: expected a whole number from 1 to 512")
    if args.workers is not None and args.scheduler is not None:
        parser.error("give --workers (a local cluster) or --scheduler (an existing one), not both")
    try:
        return _verify(args, log)
    except Exception as exc:  # noqa: BLE001 - the contract: exit 3, a message, no bare traceback
        return _internal_error(exc, args.out)


def _verify(args, log) -> int:
    plans, problems = [], []
    for path in args.scenarios:
        try:
            plans.append(prepare(path, args.seed, args.members, args.member))
        except ConfigError as err:
            problems += [problem.one_line() for problem in err.problems]
    if not problems:
        problems += [p for plan, name in zip(plans, _run_dir_names(plans)) for p in streamed.check(plan, name, args.out)]
    if not problems:
        try:
            if args.out is not None:
                check_output_dir(args.out)
            if args.report is not None:
                check_output_file(args.report, "--report")
        except OutputDirError as err:
            problems.append(str(err))
    if not problems:
        planned = [(name, p.scenario.spacecraft.name, p.members) for name, p in zip(_run_dir_names(plans), plans)]
        gate, problems = Gate.prepare(args, planned, log)
    if problems:
        for message in problems:
            print(f"adcs-verify: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for plan in plans:
        if not plan.selected:
            log(
                f"adcs-verify: {plan.path}: selects no requirement (its 'requirements' list is empty, or none "
                f"applies to spacecraft {plan.scenario.spacecraft.name!r}): nothing to verify"
            )

    engine = None
    if (args.workers is not None or args.scheduler is not None) and any(plan.members > 1 for plan in plans):
        from verify.distributed import DaskEngine

        engine = DaskEngine(scheduler=args.scheduler, workers=args.workers, log=log)
    try:
        runs = execute(plans, args.out, args.report, log, engine, use_cache=not args.no_cache)
    finally:
        if engine is not None:
            engine.close()
    gate.compare(runs)
    print(markdown_matrix(runs) if args.format == "markdown" else matrix_text(runs, colour=_colour(sys.stdout)))
    if gate.report(args.format == "markdown"):
        print("\n" + gate.report(args.format == "markdown"))
    document = results_document(adcs.__version__, runs) | gate.document()
    if args.out is not None:
        write_bytes(args.out / "results.json", dumps(document).encode())
        write_bytes(args.out / "junit.xml", junit_document(runs, gate.regressed()))
        markdown = "\n\n".join(filter(None, [markdown_matrix(runs), gate.report(markdown=True)]))
        write_bytes(args.out / "results.md", markdown.encode() + b"\n")
        log(f"wrote {args.out}/results.json, junit.xml and results.md")
    if args.report is not None:
        from verify.report.html import html_report

        write_bytes(args.report, html_report(document, {run["name"]: run["figures"] for run in runs}))
        log(f"wrote {args.report}")
    gate.finish(runs, document, adcs.__version__, log)
    all_pass = all(r.passed for run in runs for r in run["results"]) and all(run["results"] for run in runs)
    return EXIT_PASS if all_pass and not gate.regressed() else EXIT_NOT_ALL_PASS


def _colour(stream) -> bool:
    """Colour the matrix on a terminal, unless NO_COLOR is set (https://no-color.org)."""
    import os

    return stream.isatty() and not os.environ.get("NO_COLOR")


if __name__ == "__main__":
    sys.exit(main())
