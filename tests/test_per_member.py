"""Per-member evaluation: every member of a batch gets its own events, windows and verdicts, and
they equal the verdicts of the member flown alone; the batch aggregate is the worst member."""

import numpy as np
import pytest
import yaml

from adcs.fly.build import build
from adcs.fly.run import load_scenario, record_to_signals
from adcs.fly.simulation import fly
from verify.cli import main
from verify.evaluate import evaluate, evaluate_batch
from verify.requirements import RequirementFile

REQS = RequirementFile.model_validate(yaml.safe_load(open("requirements/canx45.yaml"))).requirements


def _short(root, tmp_path, name, duration_s, ids=("AC.07", "AC.16", "AC.17"), **changes):
    data = yaml.safe_load((root / "scenarios" / name).read_text())
    data["simulation"]["duration_s"] = duration_s
    data.update(changes)
    data["requirements"] = [{"file": str(root / "requirements" / "canx45.yaml"), "ids": list(ids)}]
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _flown(path, n, first=0):
    built = build(load_scenario(path), path.parent, batch_size=n, first_member=first)
    return record_to_signals(built, fly(built.inputs), {})


def _same(a, b):
    keys = ("verdict", "value", "margin", "note", "limit")
    return {k: getattr(a, k) for k in keys} == {k: getattr(b, k) for k in keys}


@pytest.mark.parametrize("name, duration_s", [("canx45_disturbed_orbit.yaml", 400), ("studies/singularity_modified.yaml", 300)])
def test_per_member_verdicts_equal_the_members_flown_alone(root, tmp_path, name, duration_s):
    path = _short(root, tmp_path, name, duration_s)
    batch = _flown(path, 3)
    for req in REQS:
        result = evaluate_batch(req, batch)
        assert len(result.members) == 3
        for k in range(3):
            alone = evaluate(req, _flown(path, 1, first=k))
            assert _same(result.members[k], alone), (req.id, k, result.members[k], alone)
        worst = result.worst
        if worst.margin is not None:
            assert worst.margin == min(v.margin for v in result.members if v.margin is not None)


def test_guidance_gives_each_member_its_own_target_events(root, tmp_path):
    path = _short(root, tmp_path, "studies/singularity_modified.yaml", 300)
    batch = _flown(path, 2)
    own = [[(e.time_s, e.steps["attitude_error"]) for e in batch.events if e.kind == "target_change" and e.member == k]
           for k in range(2)]
    assert own[0] and own[1] and own[0] != own[1]  # each member draws its own thrust vectors
    assert all(e.member is None for e in batch.events if e.kind == "thruster_firing")  # a shared schedule
    # a member's events are its own plus the shared ones, never another member's
    assert all(e.member in (None, 1) for e in batch.events_for(1))


def test_the_cli_aggregates_members_in_the_matrix_and_results(root, tmp_path, capsys):
    import json

    path = _short(root, tmp_path, "canx45_disturbed_orbit.yaml", 400, ids=("AC.07", "AC.16"))
    out = tmp_path / "out"
    code = main([str(path), "--members", "3", "--out", str(out)])
    matrix = capsys.readouterr().out
    doc = json.loads((out / "results.json").read_text())
    run = doc["runs"][0]
    assert run["members"] == 3
    for r in run["requirements"]:
        assert r["batch"]["members"] == 3 and len(r["members"]) == 3
        assert r["batch"]["passed"] == sum(m["verdict"] == "pass" for m in r["members"])
        assert r["batch"]["all_pass"] == (r["verdict"] == "pass")
        if r["batch"]["worst_margin"] is not None:
            assert r["margin"] == r["batch"]["worst_margin"] == min(m["margin"] for m in r["members"] if m["margin"] is not None)
        assert f"{r['batch']['passed']}/3" in matrix
    assert code == (0 if all(r["verdict"] == "pass" for r in run["requirements"]) else 1)
    assert np.load(out / "scenario" / "signals.npz")["q_bi"].shape[0] == 3
