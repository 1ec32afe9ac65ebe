"""A counterexample as a standalone scenario file, confirmed by flying that file.

The file is the scenario file (``yaml.safe_load``: plain data, no code) in one of two forms:

* ``values``: the counterexample's values written in at their parameter paths
  (adcs.scenario.dispersions.with_values) and no ``dispersions``. Flown alone, the flight
  software is then designed on these values -- which is not what the members of a campaign
  fly (their controller, estimator and momentum law are designed on the nominal spacecraft,
  adcs.fly.build). For a parameter the flight software is not designed on (a sensor bias,
  the initial rate, wheel friction) the two are the same flight.
* ``pinned``: the nominal values kept and each off-nominal deviation written as a zero-width
  dispersion (``uniform`` with low = high); a scenario whose every dispersion is pinned flies
  as its one member (verify.plan.prepare), so the flight software stays designed on the
  nominal, exactly as in the search. Used when the ``values`` file does not reproduce the
  failure (the inertia, the wheels' rotor inertia, axes or bias speed off nominal).

:func:`write_confirmed` writes the ``values`` form, flies it as ``adcs-verify FILE`` does and,
if the requirement does not fail, writes the ``pinned`` form and flies that. Both forms write
the run seed as ``simulation.seed`` (the file flies with member 0's noise of that seed) and
rewrite every path the scenario names so it resolves from the new file's directory
(``requirements[*].file``, an open-loop controller's ``csv``, every ``calibration_file``
fragment: relative to the new file where possible, else absolute). A header comment says what the file reproduces, the command that
generated it and the margin. Written with ``yaml.safe_dump``; the original's comments and
anchors are not kept (merged values are written out).
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml

from adcs.scenario.calibration_files import KEY as CALIBRATION_KEY, calibration_mappings
from adcs.scenario.dispersions import path_text, with_values
from verify.output import safe_name, write_bytes
from verify.search_space import element_names, values_of


def counterexample_path(out_dir: Path, scenario: Path, requirement: str) -> Path:
    return out_dir / f"{scenario.stem}_counterexample_{safe_name(requirement)}.yaml"


def _relocated(name: str, source_dir: Path, target_dir: Path) -> str:
    """``name`` (relative to ``source_dir``, or absolute) as seen from ``target_dir``."""
    resolved = (source_dir / name).resolve()
    try:
        return os.path.relpath(resolved, target_dir.resolve())
    except ValueError:  # another drive
        return str(resolved)


def _relocate_paths(data: dict, source_dir: Path, target_dir: Path) -> dict:
    for ref in data.get("requirements") or []:
        if isinstance(ref, dict) and isinstance(ref.get("file"), str):
            ref["file"] = _relocated(ref["file"], source_dir, target_dir)
    controller = (data.get("flight_software") or {}).get("controller")
    if isinstance(controller, dict) and isinstance(controller.get("csv"), str):
        controller["csv"] = _relocated(controller["csv"], source_dir, target_dir)
    for _, mapping in calibration_mappings(data):
        names = mapping[CALIBRATION_KEY]
        if isinstance(names, str):
            mapping[CALIBRATION_KEY] = _relocated(names, source_dir, target_dir)
        elif isinstance(names, list):
            mapping[CALIBRATION_KEY] = [_relocated(n, source_dir, target_dir) if isinstance(n, str) else n for n in names]
    return data


def _raw(scenario_path: Path) -> dict:
    return yaml.safe_load(Path(scenario_path).read_text(encoding="utf-8-sig"))


def values_data(scenario_path: Path, values: dict, target: Path, seed: int) -> dict:
    """The scenario's data with ``values`` written in, no dispersions, paths relocated to ``target``'s directory."""
    data = with_values(_raw(scenario_path), values)
    data.pop("dispersions", None)
    data.setdefault("simulation", {})["seed"] = int(seed)
    return _relocate_paths(data, Path(scenario_path).parent, target.parent)


def pinned_dispersions(outcome) -> list[dict]:
    """One zero-width dispersion per coordinate off nominal (d != 0), at the element's own path."""
    entries = []
    for c, d in zip(outcome.coords, outcome.counterexample.d):
        if float(d) == 0.0:
            continue
        p = c.param
        texts = [path_text(path) for path in p.paths]
        if c.element is not None:
            texts = [element_names(p.nominal, t)[c.element] for t in texts]
        entry = {"parameter": texts[0] if len(texts) == 1 else texts, "distribution": "uniform", "low": float(d), "high": float(d)}
        if p.spec.unit is not None:
            entry["unit"] = p.spec.unit
        if c.element is None and p.n > 1:
            entry["per_element"] = False
        entries.append(entry)
    return entries


def pinned_data(scenario_path: Path, outcome, target: Path, seed: int) -> dict:
    """The nominal scenario with its dispersions pinned to the counterexample's deviations."""
    data = _raw(scenario_path)
    data.pop("dispersions", None)
    data.setdefault("simulation", {})["seed"] = int(seed)
    data["dispersions"] = pinned_dispersions(outcome)
    return _relocate_paths(data, Path(scenario_path).parent, target.parent)


def header(plan, outcome, command: str, target: Path, form: str, verdict, reproduced: bool, used: int) -> str:
    v = verdict
    off = outcome.off_nominal()
    lines = [
        f"Counterexample to {outcome.requirement} ({v.text})",
        f"found by adcs-verify falsify in {plan.path} (run seed {plan.seed}) after {used} simulations "
        f"(budget {outcome.budget}).",
        ("Reproduces" if reproduced else "NOT REPRODUCED (the search saw a failure; flown alone it gives)")
        + f": `adcs-verify {target}` -> {outcome.requirement} {v.verdict}: {v.value:.6g} {v.unit} {v.comparison} {v.limit:g}, "
        f"margin {v.margin:+.6g} {v.unit}" + ("" if v.margin_normalised is None else f" ({100 * v.margin_normalised:+.3g} % of the limit)") + ".",
        f"Generated by: {command}",
        f"{len(off)} of {len(outcome.coords)} dispersed parameters off nominal:",
    ]
    lines += [f"  {c.name}: {c.value(d):.10g} (nominal {c.nominal:.10g}, deviation {d:+.6g}{(' ' + c.unit) if c.unit else ''})"
              for c, d in off]
    if form == "values":
        lines.append("The values are written in and the scenario's dispersions removed.")
    else:
        lines += ["The scenario is kept at its nominal values with its dispersions pinned to these deviations (zero width):",
                  "it flies as its one member, its flight software designed on the nominal spacecraft as in a campaign",
                  "(with the values written in, the flight software is designed on them and the failure does not reproduce)."]
    lines += [f"Note: {n}" for n in outcome.notes]
    return "".join(f"# {line}\n" for line in lines)


def reproduce(path: Path, requirement: str):
    """Fly ``path`` as ``adcs-verify PATH`` does; the verdict of ``requirement``."""
    from adcs.fly.run import run_scenario
    from verify.evaluate import evaluate
    from verify.plan import prepare

    plan = prepare(path)
    sel = next(s for s in plan.selected if s.requirement.id == requirement)
    _, signals = run_scenario(plan.scenario, plan.path, built=plan.built)
    return evaluate(sel.requirement, signals)


def write_confirmed(target: Path, plan, outcome, command: str, ev) -> tuple[str, object, bool]:
    """Write the counterexample of ``outcome`` to ``target`` (the ``values`` form, else the
    ``pinned`` one) and fly it; (form, verdict, reproduced). ``ev`` counts the flights."""
    values = values_of(plan.draws.params, outcome.coords, outcome.counterexample.d)
    forms = [("values", lambda: values_data(plan.path, values, target, plan.seed)),
             ("pinned", lambda: pinned_data(plan.path, outcome, target, plan.seed))]
    for k, (form, make) in enumerate(forms):
        data = make()
        body = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
        write_bytes(target, body.encode())
        verdict = reproduce(target, outcome.requirement)
        ev.used += 1
        reproduced = verdict.verdict == "fail"
        if reproduced or k == len(forms) - 1:
            write_bytes(target, (header(plan, outcome, command, target, form, verdict, reproduced, ev.used) + body).encode())
            return form, verdict, reproduced
