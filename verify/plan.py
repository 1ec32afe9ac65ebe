"""The run plan: everything short of flying, and the exit-code contract every command shares.

:func:`prepare` validates a scenario and the requirement files it names, selects the
requirements that apply (:func:`select_requirements`), checks its dispersions and every
member's draws, builds the nominal run (or one member alone: :func:`pinned_member`) and checks
the requirements against what the flight will record (verify.preflight). Problems raise
ConfigError naming file, line and field. :func:`guarded` runs a command's body under the
contract: bad input is exit 2 with one line per problem (:func:`bad_input`), a bug exit 3 with
one line and the traceback in ``OUT/internal-error.log``.
"""

from __future__ import annotations

import sys
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from adcs.core.loader import FieldError, Marks, load_yaml, locate, validate
from adcs.fly.build import BuiltScenario, build
from adcs.fly.run import preview_signals
from adcs.scenario.calibration_files import validate_with_calibrations
from adcs.scenario.schema import Scenario
from verify import preflight
from verify.campaign import Draws, draws_of
from verify.output import write_bytes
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
    scenario, data, _ = validate_with_calibrations(Scenario, data, marks, path)
    run_seed = scenario.simulation.seed if seed is None else seed
    selected = select_requirements(path, scenario, marks)
    try:
        draws = draws_of(path, data, marks, scenario, run_seed)
        member = pinned_member(draws, members, member)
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


def select_requirements(path: Path, scenario: Scenario, marks: Marks) -> list[preflight.Selected]:
    """The requirements the scenario verifies, in its order: each listed file's requirements that
    apply to its spacecraft, or the ids it names (each must exist and apply). A requirement id
    is selected at most once (FieldError at the entry that selects it again)."""
    selected, chosen = [], {}
    for i, ref in enumerate(scenario.requirements):
        req_path = (path.parent / ref.file).resolve()
        if not req_path.is_file():
            raise locate(path, marks, FieldError(("requirements", i, "file"), f"requirement file {ref.file!r} not found (looked for {req_path})"))
        req_data, req_marks = load_yaml(req_path)
        file = validate(RequirementFile, req_data, req_marks, req_path)
        entries = [preflight.Selected(r, req_path, req_marks, k) for k, r in enumerate(file.requirements)]
        by_id = {e.requirement.id: e for e in entries}
        if ref.ids is None:
            picks = [(("requirements", i, "file"), e) for e in entries if scenario.spacecraft.name in e.requirement.applies_to]
        else:
            picks = [(("requirements", i, "ids", j), rid) for j, rid in enumerate(ref.ids)]
            try:
                picks = [(key, _named(by_id, rid, ref.file, scenario.spacecraft.name, key)) for key, rid in picks]
            except FieldError as err:
                raise locate(path, marks, err) from None
        for key, entry in picks:
            rid = entry.requirement.id
            if rid in chosen:
                raise locate(path, marks, FieldError(key, f"requirement {rid} is already selected by {chosen[rid]}: "
                                                          "a scenario verifies each requirement once"))
            chosen[rid] = f"requirements[{i}] ({ref.file})"
            selected.append(entry)
    return selected


def _named(by_id: dict, rid: str, file: str, spacecraft: str, key: tuple) -> preflight.Selected:
    """The entry of requirement ``rid``, which must exist and apply to ``spacecraft`` (FieldError at ``key``)."""
    if rid not in by_id:
        raise FieldError(key, f"no requirement {rid!r} in {file} (it has {', '.join(by_id)})")
    if spacecraft not in by_id[rid].requirement.applies_to:
        raise FieldError(key, f"{rid} applies to {by_id[rid].requirement.applies_to}, not to spacecraft {spacecraft!r}")
    return by_id[rid]


def pinned_member(draws: Draws | None, members: int, member: int | None) -> int | None:
    """The member a run flies alone: ``member`` if given; member 0 of a plain run whose every
    dispersion is pinned (zero width: a counterexample file, verify.counterexample), so that
    the scenario flies as its one member; else None (the nominal, or a campaign)."""
    if member is None and members == 1 and draws is not None and all(p.spec.scale() == 0.0 for p in draws.params):
        return 0
    return member


def run_dir_names(plans: list[Plan]) -> list[str]:
    """Each run's name and output directory: the scenario file's stem, ``-2``, ``-3``, ... for repeats."""
    names, seen = [], {}
    for plan in plans:
        stem = plan.path.stem
        seen[stem] = seen.get(stem, 0) + 1
        names.append(stem if seen[stem] == 1 else f"{stem}-{seen[stem]}")
    return names


def bad_input(problems: list[str]) -> int:
    """Exit 2: each problem one line on stderr."""
    for message in problems:
        print(f"adcs-verify: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def guarded(body: Callable[[], int], out: Path | None = None) -> int:
    """``body()``'s exit code; a bug in it is exit 3 with one line, the traceback going to
    ``out/internal-error.log`` when there is an output directory (the contract for a bug)."""
    try:
        return body()
    except Exception as exc:  # noqa: BLE001 - the contract: exit 3, a message, no bare traceback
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
