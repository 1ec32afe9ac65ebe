"""The mission scenarios, shortened to a few hundred seconds, fly with every model on and give a
verdict for every requirement they name: none is an error (a per-orbit requirement in a run
shorter than an orbit is untested, with its reason)."""

from pathlib import Path

import pytest
import yaml

from verify.cli import main

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ["canx45_pco.yaml", "canx45_reconfig.yaml", "canx45_ato.yaml", "canx45_ato_canx2.yaml", "canx45_mission.yaml",
            "brite_passive.yaml", "brite_observe.yaml"]


@pytest.mark.parametrize("name", MISSIONS)
def test_a_short_mission_run_gives_every_requirement_a_verdict(name, tmp_path):
    import json

    data = yaml.safe_load((ROOT / "scenarios" / name).read_text())
    data["simulation"]["duration_s"] = 400.0 if name.startswith("canx45") else 2400.0  # BRITE: past its first observation
    for ref in data["requirements"]:
        ref["file"] = str(ROOT / "requirements" / Path(ref["file"]).name)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out)]) in (0, 1)
    reqs = json.loads((out / "results.json").read_text())["runs"][0]["requirements"]
    assert reqs and all(r["verdict"] != "error" for r in reqs), [(r["id"], r["verdict"], r["note"]) for r in reqs]
    for r in reqs:
        assert r["verdict"] in ("pass", "fail") or (r["verdict"] == "untested" and r["note"]), r
