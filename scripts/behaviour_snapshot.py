"""Fly every bundled scenario and study and compare two such snapshots bit for bit.

    python scripts/behaviour_snapshot.py fly DIR [--root CHECKOUT] [--scenarios CHECKOUT]
    python scripts/behaviour_snapshot.py compare BEFORE AFTER

`fly` runs ``adcs-verify SCENARIO --out DIR/<scenario> --no-cache`` for every
``scenarios/*.yaml``, ``scenarios/studies/*.yaml`` and ``scenarios/reference/*.yaml`` of CHECKOUT (default: this one) with
CHECKOUT first on the path, plus a 4-member campaign of the Monte Carlo scenario. The 100-day
streamed run (``scenarios/long``) is left out: it flies for many minutes; the streamed path is
compared with the in-memory one by the test suite. `compare` checks every array of every
``signals.npz`` for equal bits (NaNs included) and every ``results.json`` for equality after
dropping the fields that name the version and provenance (tool, platform, git, cache, paths).
Exit 0 when everything is identical, 1 otherwise (each difference printed).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

PROVENANCE = {"tool", "platform", "git", "cache", "scenario", "requirement_file"}
CAMPAIGN = ("canx45_ato_monte_carlo", ["--monte-carlo", "4"])


def scenarios(root: Path) -> list[tuple[str, Path, list[str]]]:
    paths = [p for folder in ("", "studies/", "reference/") for p in sorted(root.glob(f"scenarios/{folder}*.yaml"))
             if p.name != "results.yaml"]  # reference/results.yaml: the source's figures, not a scenario
    cases = [(p.parent.name + "_" + p.stem if p.parent.name == "reference" else p.stem, p, []) for p in paths]
    name, options = CAMPAIGN
    cases.append((f"{name}_campaign", root / "scenarios" / f"{name}.yaml", options))
    return cases


def fly(out: Path, root: Path, files: Path) -> int:
    env = dict(os.environ, PYTHONPATH=str(root), ADCS_VERIFY_RESULT_CACHE="off")
    worst = 0
    for name, path, options in scenarios(files):
        cmd = [sys.executable, "-c", "import sys; from verify.cli import main; sys.exit(main())",
               str(path), "--out", str(out / name), "--no-cache", *options]
        done = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
        print(f"{name}: exit {done.returncode}", flush=True)
        if done.returncode > 1:
            print(done.stderr, file=sys.stderr)
            worst = max(worst, done.returncode)
    return worst


def _strip(node):
    if isinstance(node, dict):
        return {k: _strip(v) for k, v in node.items() if k not in PROVENANCE}
    if isinstance(node, list):
        return [_strip(v) for v in node]
    return node


def _differences(a: Path, b: Path) -> list[str]:
    found = []
    ja, jb = (_strip(json.loads((d / "results.json").read_text())) for d in (a, b))
    if ja != jb:
        found.append(f"{a.name}: results.json differs")
    for npz_a in sorted(a.rglob("signals.npz")):
        npz_b = b / npz_a.relative_to(a)
        if not npz_b.is_file():
            found.append(f"{npz_b}: missing")
            continue
        with np.load(npz_a) as sa, np.load(npz_b) as sb:
            if set(sa.files) != set(sb.files):
                found.append(f"{npz_a.relative_to(a)}: arrays {sorted(set(sa.files) ^ set(sb.files))} on one side only")
            for key in sorted(set(sa.files) & set(sb.files)):
                x, y = sa[key], sb[key]
                same = x.shape == y.shape and x.dtype == y.dtype and (
                    x.tobytes() == y.tobytes() if x.dtype != object else list(x) == list(y))
                if not same:
                    found.append(f"{npz_a.relative_to(a)}[{key}] differs")
    return found


def compare(before: Path, after: Path) -> int:
    names = sorted(p.name for p in before.iterdir() if p.is_dir())
    found = [f"{name}: missing after" for name in names if not (after / name / "results.json").is_file()]
    checked = 0
    for name in names:
        if (after / name / "results.json").is_file():
            found += _differences(before / name, after / name)
            checked += 1
    for line in found:
        print(line)
    print(f"{checked} runs compared: " + ("bit-identical" if not found else f"{len(found)} differences"))
    return 1 if found else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    f = sub.add_parser("fly")
    f.add_argument("out", type=Path)
    f.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1], help="the checkout whose code flies")
    f.add_argument("--scenarios", type=Path, help="the checkout whose scenario files fly (default: --root); the same "
                   "bytes on both sides keep scenario_sha256 comparable")
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    args = parser.parse_args()
    if args.command == "fly":
        return fly(args.out.resolve(), args.root.resolve(), (args.scenarios or args.root).resolve())
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
