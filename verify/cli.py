"""adcs-verify SCENARIO.yaml [MORE.yaml ...] [--out DIR] [--seed N]

Exit codes: 0 every requirement passes; 1 any fail, untested or error; 2 bad input (usage,
YAML, schema: one message per problem naming file, line and field); 3 internal error.
All input is validated before anything is flown; outputs are written file by file through a
temporary name, so an existing file is only ever replaced by a complete new one.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import adcs
from adcs._jit_cache import kernel_is_cached
from adcs.config.loader import ConfigError, load_model, load_yaml, validate
from adcs.config.scenario_schema import Scenario
from adcs.run import run_scenario
from verify.evaluate import evaluate
from verify.report.junit import junit_document
from verify.report.matrix import matrix_text
from verify.report.plots import plot_environment, plot_requirement
from verify.report.results import dumps, results_document
from verify.requirements import RequirementFile

EXIT_PASS, EXIT_NOT_ALL_PASS, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


@dataclass(frozen=True)
class Plan:
    path: Path
    scenario: Scenario
    requirements: list  # requirement models that apply


def _field_mark(marks, path_tuple):
    mark = marks.nearest(path_tuple)
    return (None, None) if mark is None else mark


def prepare(path: Path) -> Plan:
    """Validate a scenario and the requirement files it names; select the requirements."""
    data, marks = load_yaml(path)
    scenario = validate(Scenario, data, marks, path)
    selected = []
    for i, ref in enumerate(scenario.requirements):
        req_path = (path.parent / ref.file).resolve()
        if not req_path.is_file():
            line, col = _field_mark(marks, ("requirements", i, "file"))
            raise ConfigError(path, f"requirement file {ref.file!r} not found (looked for {req_path})", line=line, column=col, field=f"requirements[{i}].file")
        file = load_model(req_path, RequirementFile)
        by_id = {r.id: r for r in file.requirements}
        if ref.ids is None:
            selected += [r for r in file.requirements if scenario.spacecraft.name in r.applies_to]
            continue
        for j, rid in enumerate(ref.ids):
            line, col = _field_mark(marks, ("requirements", i, "ids", j))
            where = dict(line=line, column=col, field=f"requirements[{i}].ids[{j}]")
            if rid not in by_id:
                raise ConfigError(path, f"no requirement {rid!r} in {ref.file} (it has {', '.join(by_id)})", **where)
            if scenario.spacecraft.name not in by_id[rid].applies_to:
                raise ConfigError(
                    path,
                    f"{rid} applies to {by_id[rid].applies_to}, not to spacecraft {scenario.spacecraft.name!r}",
                    **where,
                )
            selected.append(by_id[rid])
    return Plan(path=path, scenario=scenario, requirements=selected)


def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "wb") as handle:
        handle.write(data)
    os.replace(tmp, path)


def _replace_from(tmp_writer, path: Path) -> None:
    """Let ``tmp_writer(tmp_path)`` write a file, then move it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        tmp_writer(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _run_dir_names(plans: list[Plan]) -> list[str]:
    names, seen = [], {}
    for plan in plans:
        stem = plan.path.stem
        seen[stem] = seen.get(stem, 0) + 1
        names.append(stem if seen[stem] == 1 else f"{stem}-{seen[stem]}")
    return names


def execute(plans: list[Plan], out: Path | None, seed: int | None, log) -> list[dict]:
    """Fly every scenario, evaluate its requirements, write artefacts; returns the runs."""
    runs = []
    if not kernel_is_cached("simulation._fly_batch"):
        log("compiling the simulation kernel for this machine (once, about a minute; cached afterwards) ...")
    for plan, dir_name in zip(plans, _run_dir_names(plans)):
        sim = plan.scenario.simulation
        log(f"flying {plan.path} ({sim.duration_s:g} s simulated, step {sim.step_s:g} s) ...")
        started = time.perf_counter()
        built, signals = run_scenario(plan.scenario, plan.path, seed=seed)
        log(f"  done in {time.perf_counter() - started:.2f} s wall")
        verdicts = [evaluate(req, signals) for req in plan.requirements]
        run = {
            "name": dir_name,
            "scenario": str(plan.path),
            "scenario_sha256": signals.provenance["scenario_sha256"],
            "seed": signals.provenance["seed"],
            "spacecraft": plan.scenario.spacecraft.name,
            "verdicts": verdicts,
        }
        runs.append(run)
        if out is not None:
            run_dir = out / dir_name
            _replace_from(lambda p: signals.save(p), run_dir / "signals.npz")
            if built.design is not None:
                _write_atomic(run_dir / "controller_design.txt", built.design.summary().encode() + b"\n")
            for v in verdicts:
                safe_id = "".join(c if c.isalnum() or c in "._-" else "_" for c in v.id)
                _replace_from(
                    lambda p: plot_requirement(v, signals, p, scenario_name=plan.scenario.name),
                    run_dir / f"{safe_id}.png",
                )
            if "sunlit_fraction" in signals:
                _replace_from(
                    lambda p: plot_environment(signals, p, scenario_name=plan.scenario.name),
                    run_dir / "environment.png",
                )
            log(f"  wrote {run_dir}/ (signals.npz, {len(verdicts)} requirement plot(s))")
    return runs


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
    if args.seed is not None and args.seed < 0:
        parser.error(f"--seed={args.seed}: expected a whole number >= 0")

    plans, problems = [], []
    for path in args.scenarios:
        try:
            plans.append(prepare(path))
        except ConfigError as err:
            problems += [problem.one_line() for problem in err.problems]
    if problems:
        for message in problems:
            print(f"adcs-verify: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT

    try:
        runs = execute(plans, args.out, args.seed, log)
        print(matrix_text(runs))
        if args.out is not None:
            _write_atomic(args.out / "results.json", dumps(results_document(adcs.__version__, runs)).encode())
            _write_atomic(args.out / "junit.xml", junit_document(runs))
            log(f"wrote {args.out}/results.json and {args.out}/junit.xml")
    except ConfigError as err:  # late input problems (e.g. an open-loop CSV)
        for problem in err.problems:
            print(f"adcs-verify: error: {problem.one_line()}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - the contract: exit 3, a message, no bare traceback
        detail = traceback.format_exc()
        where = ""
        if args.out is not None:
            try:
                _write_atomic(args.out / "internal-error.log", detail.encode())
                where = f" (traceback in {args.out / 'internal-error.log'})"
            except OSError:
                pass
        print(f"adcs-verify: internal error: {type(exc).__name__}: {exc}{where}", file=sys.stderr)
        return EXIT_INTERNAL
    all_pass = all(v.passed for run in runs for v in run["verdicts"]) and any(run["verdicts"] for run in runs)
    return EXIT_PASS if all_pass else EXIT_NOT_ALL_PASS


if __name__ == "__main__":
    sys.exit(main())
