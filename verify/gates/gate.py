"""The CI gate of one adcs-verify invocation: --baseline, --update-baseline, --tolerances and
--tap. Their inputs are checked before anything flies (bad input: exit 2); after the flights
the margins are compared with the baseline, and the TAP file and a new baseline written.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

from adcs.core.loader import ConfigError
from verify.gates.baseline import (
    REGRESSED,
    BaselineError,
    Change,
    baseline_document,
    changes_document,
    changes_markdown,
    changes_text,
    check_runs,
    compare as compare_baseline,
    load_baseline,
)
from verify.gates.tolerances import Tolerances
from verify.output import OutputDirError, check_output_file, write_bytes
from verify.report.results import dumps
from verify.report.tap import tap_document


def add_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("CI gate")
    group.add_argument("--baseline", type=Path, metavar="FILE.json",
                       help="fail if a margin shrank against this stored run (a results.json or an --update-baseline file)")
    group.add_argument("--update-baseline", action="store_true", help="write this run to --baseline FILE instead of comparing")
    group.add_argument("--tolerances", type=Path, metavar="FILE.yaml",
                       help="how far each margin may shrink (default: 5 %% of the baseline margin)")
    group.add_argument("--tap", type=Path, metavar="FILE", help="write the results as TAP version 13")
    group.add_argument("--no-cache", action="store_true", help="fly every scenario; neither read nor write cached results")


@dataclass
class Gate:
    args: argparse.Namespace
    tolerances: Tolerances
    baseline: dict | None  # run name -> baseline run; None unless comparing
    changes: list[Change] = field(default_factory=list)

    @classmethod
    def prepare(cls, args: argparse.Namespace, planned: list[tuple[str, str, int]], log) -> tuple[Gate | None, list[str]]:
        """The gate for runs ``(name, spacecraft, members)``, or None and every problem (one line each)."""
        problems = []
        if args.update_baseline and args.baseline is None:
            problems.append("--update-baseline: needs --baseline FILE.json, the file to write")
        if args.tolerances is not None and (args.baseline is None or args.update_baseline):
            problems.append(f"--tolerances {args.tolerances}: only used when comparing with --baseline")
        try:
            tolerances = Tolerances.load(args.tolerances)
        except ConfigError as err:
            problems += [p.one_line() for p in err.problems]
            tolerances = None
        baseline = None
        if args.baseline is not None and not args.update_baseline:
            try:
                loaded = load_baseline(args.baseline)
                check_runs(loaded, planned)
                baseline = loaded.runs
            except BaselineError as err:
                problems += err.problems
        outputs = [(args.tap, "--tap")] + ([(args.baseline, "--baseline")] if args.update_baseline else [])
        for path, option in outputs:
            try:
                if path is not None:
                    check_output_file(path, option)
            except OutputDirError as err:
                problems.append(str(err))
        if problems:
            return None, problems
        flown = {name for name, _, _ in planned}
        for rid in tolerances.named_requirements():
            if baseline is not None and not any(rid == r.id for name in flown for r in baseline[name].requirements):
                log(f"adcs-verify: {args.tolerances}: no baseline requirement of these scenarios is {rid!r}")
        return cls(args, tolerances, baseline), []

    def compare(self, runs: list) -> None:
        if self.baseline is not None:
            self.changes = compare_baseline(self.baseline, runs, self.tolerances)

    def regressed(self) -> dict[tuple[str, str], str]:
        """{(run name, requirement id): why} of every regressed requirement."""
        return {(c.run, c.id): _why(c) for c in self.changes if c.status == REGRESSED}

    def report(self, markdown: bool) -> str | None:
        """The comparison for stdout and results.md (None without --baseline)."""
        if self.baseline is None:
            return None
        return (changes_markdown if markdown else changes_text)(self.args.baseline, self.changes)

    def document(self) -> dict:
        """What the gate adds to results.json."""
        if self.baseline is None:
            return {}
        return {"baseline": changes_document(self.args.baseline, self.args.tolerances, self.changes)}

    def finish(self, runs: list, document: dict, version: str, log) -> None:
        """Write the TAP file and the new baseline; say on stderr what regressed."""
        regressed = self.regressed()
        if self.args.tap is not None:
            write_bytes(self.args.tap, tap_document(runs, regressed))
            log(f"wrote {self.args.tap}")
        if self.args.update_baseline:
            write_bytes(self.args.baseline, dumps(baseline_document(version, document)).encode())
            log(f"wrote the baseline {self.args.baseline}")
        for (run, rid), why in regressed.items():
            print(f"adcs-verify: gate: {run} {rid} {why} against {self.args.baseline}", file=sys.stderr)


def _why(c: Change) -> str:
    if c.margin is None:
        return f"regressed: margin {c.baseline_margin:+.4g} {c.unit} lost (verdict now without one)"
    return (f"regressed: margin {c.baseline_margin:+.4g} -> {c.margin:+.4g} {c.unit} "
            f"(shrank {c.baseline_margin - c.margin:.4g}, allowed {c.allowed_shrink:.4g})")
