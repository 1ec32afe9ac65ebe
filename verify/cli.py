"""adcs-verify SCENARIO.yaml [MORE.yaml ...] [--out DIR] [--seed N]

Exit codes: 0 every requirement passes; 1 any fail, untested or error; 2 bad input (usage,
YAML, schema: one message per problem naming file, line and field); 3 internal error.
Everything that can be checked without flying is checked first, for every scenario: the
schemas, the requirement files, the files a scenario names, the controller design, the
orbit and environment, and the output directory. Bad input writes nothing. Outputs are
written file by file through a temporary name (verify.output), so an existing file is only
ever replaced by a complete new one.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import adcs
from adcs._jit_cache import kernel_is_cached
from adcs.config.build import BuiltScenario, build
from adcs.config.loader import ConfigError, FieldError, load_model, load_yaml, locate, validate
from adcs.config.scenario_schema import Scenario
from adcs.run import run_scenario
from verify.evaluate import evaluate
from verify.output import OutputDirError, check_output_dir, write_bytes, write_with
from verify.report.findings import findings, findings_text
from verify.report.junit import junit_document
from verify.report.matrix import matrix_text
from verify.report.results import dumps, results_document
from verify.report.thrust_events import thrust_events_csv
from verify.requirements import RequirementFile

EXIT_PASS, EXIT_NOT_ALL_PASS, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


@dataclass(frozen=True)
class Plan:
    path: Path
    scenario: Scenario
    requirements: list  # requirement models that apply
    built: BuiltScenario


def prepare(path: Path, seed: int | None = None) -> Plan:
    """Validate a scenario and the requirement files it names, select the requirements and
    build the scenario (files it names, controller design, environment) with ``seed`` (None:
    the scenario's): everything short of flying. Raises ConfigError naming file, line and field."""
    data, marks = load_yaml(path)
    scenario = validate(Scenario, data, marks, path)
    selected = []
    for i, ref in enumerate(scenario.requirements):
        req_path = (path.parent / ref.file).resolve()
        if not req_path.is_file():
            raise locate(path, marks, FieldError(("requirements", i, "file"), f"requirement file {ref.file!r} not found (looked for {req_path})"))
        file = load_model(req_path, RequirementFile)
        by_id = {r.id: r for r in file.requirements}
        if ref.ids is None:
            selected += [r for r in file.requirements if scenario.spacecraft.name in r.applies_to]
            continue
        for j, rid in enumerate(ref.ids):
            key = ("requirements", i, "ids", j)
            if rid not in by_id:
                raise locate(path, marks, FieldError(key, f"no requirement {rid!r} in {ref.file} (it has {', '.join(by_id)})"))
            if scenario.spacecraft.name not in by_id[rid].applies_to:
                raise locate(path, marks, FieldError(
                    key, f"{rid} applies to {by_id[rid].applies_to}, not to spacecraft {scenario.spacecraft.name!r}"
                ))
            selected.append(by_id[rid])
    try:
        built = build(scenario, path.parent, seed=seed)
    except FieldError as err:
        raise locate(path, marks, err) from None
    return Plan(path=path, scenario=scenario, requirements=selected, built=built)


def _run_dir_names(plans: list[Plan]) -> list[str]:
    names, seen = [], {}
    for plan in plans:
        stem = plan.path.stem
        seen[stem] = seen.get(stem, 0) + 1
        names.append(stem if seen[stem] == 1 else f"{stem}-{seen[stem]}")
    return names


def execute(plans: list[Plan], out: Path | None, log) -> list[dict]:
    """Fly every scenario, evaluate its requirements, write artefacts; returns the runs."""
    runs = []
    if not kernel_is_cached("simulation._fly_members"):
        log("compiling the simulation kernel for this machine (once, about a minute; cached afterwards) ...")
    for plan, dir_name in zip(plans, _run_dir_names(plans)):
        sim = plan.scenario.simulation
        log(f"flying {plan.path} ({sim.duration_s:g} s simulated, step {sim.step_s:g} s) ...")
        started = time.perf_counter()
        built, signals = run_scenario(plan.scenario, plan.path, built=plan.built)
        log(f"  done in {time.perf_counter() - started:.2f} s wall")
        verdicts = [evaluate(req, signals) for req in plan.requirements]
        run = {
            "name": dir_name,
            "scenario": str(plan.path),
            "scenario_sha256": signals.provenance["scenario_sha256"],
            "seed": signals.provenance["seed"],
            "spacecraft": plan.scenario.spacecraft.name,
            "verdicts": verdicts,
            "findings": findings(signals),
        }
        runs.append(run)
        if out is not None:
            # matplotlib costs 0.3 s to import: only a run that writes plots pays it
            from verify.report.plots import plot_environment, plot_estimation, plot_requirement, plot_sensors

            run_dir = out / dir_name
            write_with(run_dir / "signals.npz", signals.save)
            if built.design is not None:
                write_bytes(run_dir / "controller_design.txt", built.design.summary().encode() + b"\n")
            write_bytes(run_dir / "findings.txt", findings_text(run["findings"]).encode() + b"\n")
            if built.guidance.firings.times_s.size:
                write_bytes(run_dir / "thrust_events.csv", thrust_events_csv(built, signals).encode())
            for v in verdicts:
                safe_id = "".join(c if c.isalnum() or c in "._-" else "_" for c in v.id)
                write_with(
                    run_dir / f"{safe_id}.png", lambda p: plot_requirement(v, signals, p, scenario_name=plan.scenario.name)
                )
            if "sunlit_fraction" in signals:
                write_with(
                    run_dir / "environment.png", lambda p: plot_environment(signals, p, scenario_name=plan.scenario.name)
                )
            write_with(run_dir / "sensors.png", lambda p: plot_sensors(signals, p, scenario_name=plan.scenario.name))
            if plan.scenario.flight_software.estimator != "truth":
                write_with(run_dir / "estimation.png", lambda p: plot_estimation(signals, p, scenario_name=plan.scenario.name))
            log(f"  wrote {run_dir}/ (signals.npz, findings.txt, {len(verdicts)} requirement plot(s), sensors.png)")
    return runs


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
    parser = argparse.ArgumentParser(
        prog="adcs-verify", description="Fly ADCS scenarios and verify their requirements."
    )
    parser.add_argument("scenarios", nargs="+", type=Path, metavar="SCENARIO.yaml")
    parser.add_argument("--out", type=Path, help="write signals, plots, results.json and junit.xml here")
    parser.add_argument("--seed", type=int, help="override every scenario's seed")
    parser.add_argument("--version", action="version", version=f"adcs-verify {adcs.__version__}")
    args = parser.parse_args(argv)  # usage errors exit 2
    log = lambda msg: print(msg, file=sys.stderr, flush=True)
    if args.seed is not None and not 0 <= args.seed <= 2**63 - 1:
        parser.error(f"--seed={args.seed}: expected a whole number from 0 to 2**63 - 1")
    try:
        return _verify(args, log)
    except Exception as exc:  # noqa: BLE001 - the contract: exit 3, a message, no bare traceback
        return _internal_error(exc, args.out)


def _verify(args, log) -> int:
    plans, problems = [], []
    for path in args.scenarios:
        try:
            plans.append(prepare(path, args.seed))
        except ConfigError as err:
            problems += [problem.one_line() for problem in err.problems]
    if not problems and args.out is not None:
        try:
            check_output_dir(args.out)
        except OutputDirError as err:
            problems.append(str(err))
    if problems:
        for message in problems:
            print(f"adcs-verify: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for plan in plans:
        if not plan.requirements:
            log(
                f"adcs-verify: {plan.path}: selects no requirement (its 'requirements' list is empty, or none "
                f"applies to spacecraft {plan.scenario.spacecraft.name!r}): nothing to verify"
            )

    runs = execute(plans, args.out, log)
    print(matrix_text(runs))
    if args.out is not None:
        write_bytes(args.out / "results.json", dumps(results_document(adcs.__version__, runs)).encode())
        write_bytes(args.out / "junit.xml", junit_document(runs))
        log(f"wrote {args.out}/results.json and {args.out}/junit.xml")
    all_pass = all(v.passed for run in runs for v in run["verdicts"]) and all(run["verdicts"] for run in runs)
    return EXIT_PASS if all_pass else EXIT_NOT_ALL_PASS


if __name__ == "__main__":
    sys.exit(main())
