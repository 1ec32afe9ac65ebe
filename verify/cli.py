"""The command line, and nothing below it: argument parsing and the subcommands.

adcs-verify [run] SCENARIO.yaml [MORE.yaml ...] [--out DIR] [--report FILE.html] [--seed N] [--monte-carlo N | --member K]
[--workers N | --scheduler ADDRESS] [--format text|markdown]
[--baseline FILE.json [--update-baseline] [--tolerances FILE.yaml]] [--tap FILE] [--no-cache]
adcs-verify falsify SCENARIO.yaml --requirement ID [--budget N] [--seed N] [--out DIR] (verify.falsify, docs/robustness.md)
adcs-verify sensitivity SCENARIO.yaml --requirement ID [--method sobol|morris] --budget N --out DIR [--seed N]
[--workers N | --scheduler ADDRESS] [--report FILE.html] (verify.sensitivity, docs/robustness.md)
adcs-verify compare A B [--tolerances FILE.yaml] [--signals NAME,...] [--out DIR] (verify.gates.compare)
adcs-verify calibrate KIND [DATA.csv] [--out FRAGMENT.yaml] [--report DIR] (verify.calibrate, docs/calibration.md)

Exit codes: 0 every requirement passes; 1 any fail, untested or error, or (--baseline) any
margin regressed; 2 bad input (usage,
YAML, schema: one message per problem naming file, line and field); 3 internal error.
Everything that can be checked without flying is checked first, for every scenario: the
schemas, the requirement files, the requirements against what the scenario records (signals,
body axes, events, conditions, units: verify.preflight), the files a scenario names, the
controller design, the orbit and environment, and the output paths (verify.plan). Bad input
writes nothing. Flying and writing the artefacts is verify.execute; outputs are written file by
file through a temporary name (verify.output), so an existing file is only ever replaced by a
complete new one.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

import adcs
from adcs.core.loader import ConfigError
from verify import streamed
from verify.execute import execute
from verify.gates.gate import Gate, add_options
from verify.output import OutputDirError, check_output_dir, check_output_file, write_bytes
from verify.plan import EXIT_NOT_ALL_PASS, EXIT_PASS, bad_input, guarded, prepare, run_dir_names
from verify.report.junit import junit_document
from verify.report.matrix import markdown_matrix, matrix_text
from verify.report.results import dumps, results_document

#: the subcommands besides ``run`` (the default): name -> (module, its main, one line of help)
COMMANDS = {
    "falsify": ("verify.falsify", "falsify_main", "search a scenario's dispersions for the smallest margin of one "
                "requirement and write the minimal counterexample (docs/robustness.md)"),
    "sensitivity": ("verify.sensitivity", "sensitivity_main", "which dispersed parameters drive one requirement, and how "
                    "much of it is noise: Sobol or Morris indices (SALib; docs/robustness.md)"),
    "calibrate": ("verify.calibrate", "calibrate_main", "fit a sensor's or a wheel's parameters from bench data into a "
                  "scenario fragment with 1-sigma and covariance (docs/calibration.md)"),
    "compare": ("verify.gates.compare", "main", "back-to-back equivalence of two recordings: signals.npz, run "
                "directories or telemetry CSV (docs/ci)"),
}


def main(argv: list[str] | None = None) -> int:
    """``adcs-verify [run] SCENARIO.yaml ...``, ``adcs-verify falsify ...``, ``adcs-verify sensitivity ...``,
    ``adcs-verify compare ...``."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in COMMANDS:
        module, function, _ = COMMANDS[argv[0]]
        return getattr(importlib.import_module(module), function)(argv[1:])
    return run_main(argv[1:] if argv and argv[0] == "run" else argv)


def run_parser() -> argparse.ArgumentParser:
    """The options of ``adcs-verify [run]``; its help lists the other commands."""
    commands = "\n".join(f"  {name:<11} {text}" for name, (_, _, text) in COMMANDS.items())
    parser = argparse.ArgumentParser(
        prog="adcs-verify", usage="adcs-verify [run] SCENARIO.yaml [MORE.yaml ...] [options]\n       adcs-verify COMMAND ...",
        description="Fly ADCS scenarios and verify their requirements (the command 'run', the default).",
        epilog=f"commands:\n  run         this one (the default)\n{commands}\n'adcs-verify COMMAND --help' gives each one's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
    return parser


def run_main(argv: list[str]) -> int:
    parser = run_parser()
    args = parser.parse_args(argv)  # usage errors exit 2
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    if args.seed is not None and not 0 <= args.seed <= 2**63 - 1:
        parser.error(f"--seed={args.seed}: expected a whole number from 0 to 2**63 - 1")
    if not 1 <= args.members <= 100_000:
        parser.error(f"--monte-carlo={args.members}: expected a whole number from 1 to 100000")
    if args.member is not None and not 0 <= args.member <= 2**31:
        parser.error(f"--member={args.member}: expected a member number from 0 to 2**31")
    if args.member is not None and args.members > 1:
        parser.error("--member K flies one member alone: it does not combine with --monte-carlo")
    if args.workers is not None and not 1 <= args.workers <= 512:
        parser.error(f"--workers={args.workers}: expected a whole number from 1 to 512")
    if args.scheduler is not None and not args.scheduler.strip():
        parser.error("--scheduler: expected the address of a running Dask scheduler (tcp://host:port)")
    if args.workers is not None and args.scheduler is not None:
        parser.error("give --workers (a local cluster) or --scheduler (an existing one), not both")
    return guarded(lambda: _verify(args, log), args.out)


def _verify(args, log) -> int:
    plans, problems = [], []
    for path in args.scenarios:
        try:
            plans.append(prepare(path, args.seed, args.members, args.member))
        except ConfigError as err:
            problems += [problem.one_line() for problem in err.problems]
    if not problems:
        problems += [p for plan, name in zip(plans, run_dir_names(plans)) for p in streamed.check(plan, name, args.out)]
    if not problems:
        try:
            if args.out is not None:
                check_output_dir(args.out)
            if args.report is not None:
                check_output_file(args.report, "--report")
        except OutputDirError as err:
            problems.append(str(err))
    if not problems:
        planned = [(name, p.scenario.spacecraft.name, p.members) for name, p in zip(run_dir_names(plans), plans)]
        gate, problems = Gate.prepare(args, planned, log)
    if not problems:
        engine, problems = _engine(args, plans, log)
    if problems:
        return bad_input(problems)
    for plan in plans:
        if not plan.selected:
            log(
                f"adcs-verify: {plan.path}: selects no requirement (its 'requirements' list is empty, or none "
                f"applies to spacecraft {plan.scenario.spacecraft.name!r}): nothing to verify"
            )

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

        write_bytes(args.report, html_report(document, {run.name: run.figures for run in runs}))
        log(f"wrote {args.report}")
    gate.finish(runs, document, adcs.__version__, log)
    all_pass = all(run.all_pass for run in runs)
    return EXIT_PASS if all_pass and not gate.regressed() else EXIT_NOT_ALL_PASS


def _engine(args, plans, log):
    """(the Dask engine a campaign's chunks fly on, or None; problems): connected before anything
    flies, so an unreachable scheduler is bad input within a stated timeout."""
    if args.workers is None and args.scheduler is None:
        return None, []
    if not any(plan.members > 1 for plan in plans):
        log("adcs-verify: --workers/--scheduler distribute a campaign's chunks; no scenario flies one (--monte-carlo N > 1): "
            "flying in this process")
        return None, []
    from verify.distributed import DaskEngine, SchedulerUnreachable

    try:
        return DaskEngine(scheduler=args.scheduler, workers=args.workers, log=log), []
    except SchedulerUnreachable as err:
        return None, [str(err)]


def _colour(stream) -> bool:
    """Colour the matrix on a terminal, unless NO_COLOR is set (https://no-color.org)."""
    return stream.isatty() and not os.environ.get("NO_COLOR")


if __name__ == "__main__":
    sys.exit(main())
