"""adcs-verify compare A B [--tolerances FILE.yaml] [--signals NAME,...] [--out DIR]

Back-to-back equivalence of two recordings (verify.gates.equivalence): each side a signals.npz,
a run directory holding one, or a CSV of telemetry (verify.gates.recording). Compared: the
signals both record (or those --signals names), each with its tolerance from the file's
``signals:`` section (verify.gates.tolerances; default: equal). Prints one line per signal
with its first and worst violation; with --out, writes ``equivalence.json`` and
``<signal>.png`` per violated signal.

Exit codes: 0 every compared signal equivalent; 1 any violated, or not comparable (members,
components, no common time); 2 bad input (nothing written); 3 internal error.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict
from pathlib import Path

from adcs.core.loader import ConfigError
from verify.gates.equivalence import EQUIVALENT, VIOLATED, SignalResult, Violation, compare_signal
from verify.gates.recording import Recording, load_recording
from verify.gates.tolerances import Tolerances
from verify.output import OutputDirError, check_output_dir, safe_name, write_bytes, write_with
from verify.plan import EXIT_BAD_INPUT, EXIT_NOT_ALL_PASS, EXIT_PASS, guarded
from verify.report.results import dumps, finite_tree  # JSON has no inf: null


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="adcs-verify compare", description="Are two runs' recorded signals equivalent?")
    for side in ("a", "b"):
        parser.add_argument(side, type=Path, metavar=side.upper(), help="signals.npz, a run directory, or a CSV (t_s, then signals in SI)")
    parser.add_argument("--tolerances", type=Path, metavar="FILE.yaml", help="abs, rel and time_shift_s per signal (its 'signals:' section)")
    parser.add_argument("--signals", metavar="NAME,...", help="compare only these (default: every signal both record)")
    parser.add_argument("--out", type=Path, help="write equivalence.json and a plot per violated signal here")
    args = parser.parse_args(argv)  # usage errors exit 2
    return guarded(lambda: _compare(args, lambda msg: print(msg, file=sys.stderr, flush=True)), args.out)


def _compare(args, log) -> int:
    problems, sides = [], []
    for path in (args.a, args.b):
        try:
            sides.append(load_recording(path))
        except ConfigError as err:
            problems += [p.one_line() for p in err.problems]
    try:
        tolerances = Tolerances.load(args.tolerances)
    except ConfigError as err:
        problems += [p.one_line() for p in err.problems]
    if not problems:
        a, b = sides
        common = [n for n in a.channels if n in b.channels]
        wanted = common if args.signals is None else [n.strip() for n in args.signals.split(",") if n.strip()]
        for name in dict.fromkeys(wanted + tolerances.named_signals()):
            missing = [side.source for side in (a, b) if name not in side.channels]
            if missing:
                where = "--signals" if name in wanted else str(args.tolerances)
                problems.append(f"{where}: signal {name!r} is not in {', '.join(map(str, missing))}")
        if args.signals is not None and not wanted:
            problems.append(f"--signals {args.signals!r}: names no signal; expected signal names separated by commas (e.g. omega_b,q_bi)")
        elif not wanted:
            problems.append(f"{args.a}, {args.b}: no signal in common (A has {', '.join(a.channels)}; B has {', '.join(b.channels)})")
    if not problems and args.out is not None:
        try:
            check_output_dir(args.out)
        except OutputDirError as err:
            problems.append(str(err))
    if problems:
        for message in problems:
            print(f"adcs-verify: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT

    results = [compare_signal(n, a.t_s, a.channels[n], b.t_s, b.channels[n], tolerances.signal(n)) for n in wanted]
    print(_table(a, b, results))
    only = {"only_in_a": [n for n in a.channels if n not in b.channels], "only_in_b": [n for n in b.channels if n not in a.channels]}
    for side, names in zip("AB", only.values()):
        if names:
            print(f"only in {side} (not compared): {', '.join(names)}")
    if args.out is not None:
        plots = {}
        if any(r.status == VIOLATED for r in results):
            from verify.gates.equivalence_plot import plot_violation

            for r in (r for r in results if r.status == VIOLATED):
                plots[r.name] = f"{safe_name(r.name)}.png"
                write_with(args.out / plots[r.name], lambda tmp, r=r: plot_violation(
                    r, a.t_s, a.channels[r.name], b.t_s, b.channels[r.name], tmp, (str(a.source), str(b.source))))
        document = {"a": str(a.source), "b": str(b.source), "tolerances": None if args.tolerances is None else str(args.tolerances),
                    "signals": [asdict(r) | {"plot": plots.get(r.name)} for r in results], **only}
        write_bytes(args.out / "equivalence.json", dumps(finite_tree(document)).encode())
        log(f"wrote {args.out}/equivalence.json" + (f" and {len(plots)} plots" if plots else ""))
    return EXIT_PASS if all(r.status == EQUIVALENT for r in results) else EXIT_NOT_ALL_PASS


def _describe(v: Violation | None) -> str:
    if v is None:
        return "-"
    return f"t={v.time_s:g} s {v.component} ({v.side}'s sample) off by {v.deviation:.4g} > {v.allowed:.4g}"


def _table(a: Recording, b: Recording, results: list[SignalResult]) -> str:
    head = [f"A: {a.source} ({a.t_s.size} samples, {a.t_s[0]:g}-{a.t_s[-1]:g} s)",
            f"B: {b.source} ({b.t_s.size} samples, {b.t_s[0]:g}-{b.t_s[-1]:g} s)"]
    rows = [["signal", "result", "max deviation", "first violation", "worst violation"]]
    rows += [[r.name, r.status if r.status == EQUIVALENT else r.status.upper(),
              "-" if r.max_deviation is None else f"{r.max_deviation:.4g}",
              r.note or _describe(r.first), "" if r.note else _describe(r.worst)] for r in results]
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    table = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]
    return "\n".join(head + table)
