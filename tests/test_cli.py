"""The product contract, end to end through the CLI: exit codes, messages, artefacts."""

import json
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from adcs.core.loader import ConfigError
from adcs.core.signals import Signals
from tests.conftest import ac16_limit
from verify.cli import COMMANDS, main

SLEW = "canx45_slew90.yaml"


def test_bundled_slew_passes_and_writes_artefacts(root, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([str(root / "scenarios" / SLEW), "--out", str(out)]) == 0
    assert "AC.16" in capsys.readouterr().out
    results = json.loads((out / "results.json").read_text())
    assert set(results["tool"]) == {"name", "version"}
    run = results["runs"][0]
    assert {"scenario", "scenario_sha256", "seed", "requirements"} <= set(run)
    ac16 = run["requirements"][0]
    assert {"id", "verdict", "value", "limit", "unit", "margin"} <= set(ac16)
    assert ac16["verdict"] == "pass" and ac16["value"] <= 50.0 and ac16["margin"] == 50.0 - ac16["value"]
    # an honest pass: the error really is inside 2 % of the slew after the settling time
    signals = Signals.load(out / "canx45_slew90" / "signals.npz")
    event = signals.events_of("target_change")[0]
    err = signals["pointing_error_thruster"][0]
    after = signals.t_s >= event.time_s + ac16["value"]
    assert np.all(err[after] <= 0.02 * event.steps["pointing_error_thruster"])
    assert event.steps["pointing_error_thruster"] == pytest.approx(np.pi / 2, rel=1e-12)
    assert err[signals.t_s == event.time_s + ac16["value"] - 1.0] > 0.02 * np.pi / 2
    suite = ET.parse(out / "junit.xml").getroot().find("testsuite")
    assert suite.get("tests") == "1" and suite.get("failures") == "0"
    assert (out / "canx45_slew90" / "AC.16.png").stat().st_size > 10_000


def test_a_20_s_limit_fails_with_negative_margin(scenario_variant, tmp_path):
    path = scenario_variant(SLEW, edit_requirements=ac16_limit(20))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out)]) == 1
    verdict = json.loads((out / "results.json").read_text())["runs"][0]["requirements"][0]
    assert verdict["verdict"] == "fail" and verdict["margin"] < 0
    failure = ET.parse(out / "junit.xml").getroot().find("testsuite/testcase/failure")
    assert failure is not None and "margin" in failure.get("message")


def test_malformed_scenario_exits_2_naming_file_line_and_field(root, tmp_path, capsys):
    text = (root / "scenarios" / SLEW).read_text().replace("mass_kg: 6.5", "mass_kg: heavy")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    line = 1 + text.splitlines().index(next(l for l in text.splitlines() if "mass_kg: heavy" in l))
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text("previous results")
    assert main([str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:{line}:" in err and "spacecraft.mass_kg" in err and "expected a number" in err
    assert "Traceback" not in err
    assert (out / "results.json").read_text() == "previous results"  # nothing written is lost


def test_unknown_key_and_unknown_requirement_id_are_bad_input(scenario_variant, capsys):
    def typo(s):
        s["spacecraft"]["intertia"] = s["spacecraft"].pop("inertia_kg_m2")

    assert main([str(scenario_variant(SLEW, edit_scenario=typo))]) == 2
    assert "unknown field 'intertia'" in capsys.readouterr().err

    def missing_id(s):
        s["requirements"][0]["ids"] = ["AC.99"]

    assert main([str(scenario_variant(SLEW, edit_scenario=missing_id))]) == 2
    assert "AC.99" in capsys.readouterr().err


def test_no_target_change_in_the_run_is_untested_and_exits_1(scenario_variant, tmp_path):
    """The scenario can change targets (it schedules one), but not within the run."""
    path = scenario_variant(SLEW, edit_scenario=lambda s: s["targets"][0].update(time_s=500.0))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out)]) == 1
    assert json.loads((out / "results.json").read_text())["runs"][0]["requirements"][0]["verdict"] == "untested"


def test_same_scenario_and_seed_give_bit_identical_signals(root, tmp_path):
    for name in ("a", "b"):
        assert main([str(root / "scenarios" / SLEW), "--out", str(tmp_path / name), "--seed", "7"]) == 0
    a = Signals.load(tmp_path / "a" / "canx45_slew90" / "signals.npz")
    b = Signals.load(tmp_path / "b" / "canx45_slew90" / "signals.npz")
    assert a.provenance == b.provenance and a.provenance["seed"] == 7
    for name in a.channels:
        assert np.array_equal(a[name], b[name]), name


def test_console_script_usage_error_exits_2():
    done = subprocess.run([sys.executable, "-m", "verify.cli"], capture_output=True, text=True)
    assert done.returncode == 2 and "usage" in done.stderr


def test_yaml_syntax_error_exits_2_with_line(tmp_path, capsys):
    bad = tmp_path / "broken.yaml"
    bad.write_text("name: x\nspacecraft: [1, 2\n")
    assert main([str(bad)]) == 2
    assert f"{bad}:" in capsys.readouterr().err


def _open_loop(scenario, source):
    scenario["flight_software"]["controller"] = {"type": "open_loop", **source}
    scenario["requirements"] = []
    scenario["targets"] = []


def test_open_loop_csv_replays_the_same_commands_as_inline_rows(scenario_variant, tmp_path):
    from adcs.fly.build import build
    from adcs.fly.run import load_scenario, run_scenario

    rows = [(0.0, [0.5, -0.2, 0.1]), (20.0, [-0.5, 0.2, 0.0]), (40.0, [0.0, 0.0, 0.0])]
    inline = scenario_variant(
        SLEW, edit_scenario=lambda s: _open_loop(s, {"wheel_torque_commands": [{"time_s": t, "wheel_torque_mn_m": v} for t, v in rows]})
    )
    inline_signals = run_scenario(load_scenario(inline), inline)[1]
    csv_path = inline.parent / "commands.csv"
    csv_path.write_text("time_s,w1_mn_m,w2_mn_m,w3_mn_m\n" + "".join(f"{t},{','.join(map(str, v))}\n" for t, v in rows))
    replay = scenario_variant(SLEW, edit_scenario=lambda s: _open_loop(s, {"csv": "commands.csv"}))
    replay_signals = run_scenario(load_scenario(replay), replay)[1]
    assert np.array_equal(inline_signals["q_bi"], replay_signals["q_bi"])
    cmd = replay_signals["wheel_torque_cmd"][0]
    assert np.allclose(cmd[5], [0.5e-3, -0.2e-3, 0.1e-3]) and np.allclose(cmd[25], [-0.5e-3, 0.2e-3, 0.0])
    # the body feels minus the wheel torques: total momentum stays put in inertial space, to
    # the RK4 error: 0.5 mN m for 20 s spins the body to ~0.2 rad/s, (w h)^5 / 120 ~ 3.5e-11
    # per 0.1 s substep over 1500 substeps bounds the drift near 5e-8 (measured 5.8e-9).
    h_i = replay_signals["h_i"][0]
    assert np.abs(h_i - h_i[0]).max() < 1e-7 * np.abs(h_i).max()

    csv_path.write_text("time_s,w1,w2,w3\n0,1,2,3\n10,1,two,3\n")
    with pytest.raises(ConfigError) as info:
        build(load_scenario(replay), replay.parent)
    assert str(info.value).endswith("commands.csv:3:6: w2: expected a number (time_s, then 3 torques in mN m (one per wheel)), got 'two'")


def test_corrupted_tle_checksum_exits_2_naming_the_tle_line(root, tmp_path, capsys):
    text = (root / "scenarios" / "canx45_disturbed_orbit.yaml").read_text()
    line1 = "1 32790U 08021H   24244.87606713  .00010443  00000+0  92429-3 0  9996"
    line2 = "2 32790  97.7736 208.3416 0014074  84.6385 275.6441 14.96391346886609"
    bad_line1 = line1[:-1] + "1"  # wrong checksum digit
    text = text.replace("    tle_name: CANX-2 (2024\n", f'    tle:\n      - "{bad_line1}"\n      - "{line2}"\n')
    bad = tmp_path / "bad_tle.yaml"
    bad.write_text(text)
    (tmp_path / "requirements").mkdir()
    (tmp_path / "requirements" / "canx45.yaml").write_text((root / "requirements" / "canx45.yaml").read_text())
    bad.write_text(text.replace("../requirements/canx45.yaml", "requirements/canx45.yaml"))
    assert main([str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:" in err and "environment.orbit.tle" in err and "line 1" in err and "checksum" in err


def test_report_and_markdown_without_out(root, tmp_path, capsys):
    """--report alone writes the one HTML file (plots embedded) and --format markdown prints a table."""
    report = tmp_path / "review" / "report.html"
    assert main([str(root / "scenarios" / SLEW), "--report", str(report), "--format", "markdown"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("| requirement | canx45_slew90 |\n|---|---|\n| AC.16 | **PASS** 31 s <= 50 (+19) |")
    assert "`upon each target_change, the settling time (band 2 % of the step, held for up to 150 s) of |pointing_error_thruster| <= 50 s`" in out
    html = report.read_text()
    assert 'id="requirement-matrix"' in html and "upon each target_change" in html
    assert html.count("data:image/png;base64,") >= 3 and "http://" not in html and "https://" not in html
    assert sorted(p.name for p in report.parent.iterdir()) == ["report.html"]


def test_the_matrix_is_coloured_only_on_request():
    from verify.report.matrix import matrix_text
    from verify.run_record import RunRecord
    from verify.verdicts import BatchVerdict, Verdict

    v = Verdict(id="R", text="", verdict="fail", value=2.0, limit=1.0, unit="deg", margin=-1.0, comparison="<=", signal="x")
    runs = [RunRecord(name="run", scenario="run.yaml", scenario_sha256="", seed=0, spacecraft="X", description="",
                      members=1, member=None, selected=[], controller_design=None, parameters=[], git=None,
                      results=[BatchVerdict([v])])]
    assert "\033[31m" in matrix_text(runs, colour=True) and "\033[" not in matrix_text(runs)


def test_help_lists_every_command_and_run_is_the_default(root, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for command in ("run", *COMMANDS):
        assert f"\n  {command} " in text, command
    slew = str(root / "scenarios" / "canx45_slew90.yaml")
    assert main(["run", slew]) == main([slew]) == 0
    for command in COMMANDS:
        with pytest.raises(SystemExit) as exc:
            main([command, "--help"])
        assert exc.value.code == 0 and f"adcs-verify {command}" in capsys.readouterr().out


def test_a_bug_in_any_command_is_exit_3_with_one_line_and_the_traceback_in_out(tmp_path, capsys):
    from verify.plan import EXIT_INTERNAL, guarded

    def broken():
        raise KeyError("boom")

    assert guarded(broken, tmp_path) == EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("adcs-verify: internal error: KeyError: 'boom'")
    assert "Traceback" in (tmp_path / "internal-error.log").read_text()
