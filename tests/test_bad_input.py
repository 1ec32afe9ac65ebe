"""Bad input is refused before anything flies: exit 2, one `file:line:column: field: message`
line per problem naming the field it is about, and nothing written (issue: the product
contract under hostile input). Each case edits the text of a bundled file, so the line the
error must name is known."""

import re
import shutil

import pytest

from adcs.core.loader import ConfigError
from adcs.fly.build import build
from adcs.fly.run import load_scenario
from verify.cli import main

ERROR_LINE = re.compile(r"^adcs-verify: error: (?P<file>.+):(?P<line>\d+):(?P<column>\d+): (?P<field>\S+): (?P<message>.+)$")
SLEW, ORBIT = "scenarios/canx45_slew90.yaml", "scenarios/canx45_disturbed_orbit.yaml"
REQS = "requirements/canx45.yaml"


@pytest.fixture
def tree(tmp_path, root):
    """A copy of scenarios/ and requirements/; ``edit(file, old, new)`` replaces text in it."""
    for sub in ("scenarios", "requirements"):
        shutil.copytree(root / sub, tmp_path / sub)

    def edit(name, old, new):
        path = tmp_path / name
        text = path.read_text()
        assert old in text, old
        path.write_text(text.replace(old, new, 1))
        return path

    edit.root = tmp_path
    return edit


def line_of(path, needle):
    return next(i for i, text in enumerate(path.read_text().splitlines(), start=1) if needle in text)


def refused(capsys, args, out):
    """Run the CLI; assert exit 2, every stderr line in the contract's form, --out untouched."""
    out.mkdir(exist_ok=True)
    (out / "results.json").write_text("previous results")
    code = main([*map(str, args), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert lines and all(ERROR_LINE.match(line) for line in lines), err
    assert "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == ["results.json"] and (out / "results.json").read_text() == "previous results"
    return [ERROR_LINE.match(line).groupdict() for line in lines]


# (file, old text, new text, field reported, words of the message, text on the line reported)
CASES = {
    "inf inertia": (SLEW, "- [0.0470, 0.0012, -0.0008]", "- [.inf, 0.0012, -0.0008]", "spacecraft.inertia_kg_m2[0][0]", "finite", None),
    "nan rotor inertia": (SLEW, "max_torque_mn_m: 2.0", "rotor_inertia_kg_m2: .nan\n      max_torque_mn_m: 2.0", "spacecraft.wheels[0].rotor_inertia_kg_m2", "finite", None),
    "inf bias speed": (SLEW, "bias_speed_rad_s: 25.0", "bias_speed_rad_s: .inf", "spacecraft.wheels[0].bias_speed_rad_s", "finite", None),
    "nan damping": (SLEW, "viscous_damping_n_m_s: 1.0e-7", "viscous_damping_n_m_s: .nan", "spacecraft.wheels[0].viscous_damping_n_m_s", "finite", None),
    "inf torque limit": (SLEW, "max_torque_mn_m: 2.0", "max_torque_mn_m: .inf", "spacecraft.wheels[0].max_torque_mn_m", "finite", None),
    "inf speed limit": (SLEW, "max_speed_rpm: 6000", "max_speed_rpm: .inf", "spacecraft.wheels[0].max_speed_rpm", "finite", None),
    "nan mass": (SLEW, "mass_kg: 6.5", "mass_kg: .nan", "spacecraft.mass_kg", "finite", None),
    "inf rate": (SLEW, "rate_deg_s: [0, 0, 0]", "rate_deg_s: [0, -.inf, 0]", "initial.rate_deg_s[1]", "finite", None),
    "nan quaternion": (SLEW, "attitude: {quaternion: [0, 0, 0, 1]}", "attitude: {quaternion: [0, 0, .nan, 1]}", "initial.attitude.quaternion[2]", "finite", None),
    "inf target axis": (SLEW, "axis: [0, 0.6, 0.8]", "axis: [0, .inf, 0.8]", "targets[0].attitude.axis[1]", "finite", None),
    "nan target angle": (SLEW, "angle_deg: 90", "angle_deg: .nan", "targets[0].attitude.angle_deg", "finite", None),
    "inf body axis": (SLEW, "thruster: [1, 0, 0]", "thruster: [.inf, 0, 0]", "body_axes.thruster[0]", "finite", None),
    "inf external torque": (SLEW, "targets:\n", "external_torque:\n  - {time_s: 0, torque_mn_m: [0, .inf, 0]}\ntargets:\n", "external_torque[0].torque_mn_m[1]", "finite", "torque_mn_m: [0, .inf"),
    "nan drag coefficient": (ORBIT, "aero: {enabled: true}", "aero: {enabled: true, drag_coefficient: .nan}", "environment.disturbances.aero.drag_coefficient", "finite", None),
    "inf control period": (SLEW, "control_period_s: 1.0", "control_period_s: .inf", "flight_software.control_period_s", "finite", None),
    "huge overflowing axis": (SLEW, "axis: [0, 0.6, 0.8]", "axis: [0, 1e200, 0.8]", "targets[0].attitude", "moderate length", None),
    "duration beyond the memory budget": (SLEW, "duration_s: 150", "duration_s: 1e12", "simulation.duration_s", "TiB of memory, over the 8 GiB budget", None),
    "duration shorter than a frame": (SLEW, "duration_s: 150", "duration_s: 1e-300", "simulation.duration_s", "shorter than one control period", None),
    "tiny step": (SLEW, "step_s: 0.1 ", "step_s: 1e-300 ", "simulation.step_s", "substeps per 1 s control frame; at most", None),
    "step longer than the frame": (SLEW, "step_s: 0.1 ", "step_s: 1e10 ", "simulation.step_s", "whole number (>= 1) of RK4 substeps", None),
    "step not dividing the frame": (SLEW, "step_s: 0.1 ", "step_s: 0.3 ", "simulation.step_s", "must divide", None),
    "settling faster than deadbeat": (SLEW, "settling_time_s: 30.0", "settling_time_s: 1e-300", "flight_software.controller.settling_time_s", "two control periods", None),
    "one wheel": (SLEW, "    - {<<: *wheel, axis_b: [0, 1, 0]}\n    - {<<: *wheel, axis_b: [0, 0, 1]}\n", "", "spacecraft.wheels", "span only 1", "wheels:"),
    "parallel wheel axes": (SLEW, "axis_b: [0, 1, 0]}", "axis_b: [-1, 0, 0]}", "spacecraft.wheels", "span only 2", "wheels:"),
    "rotors heavier than the body": (SLEW, "max_torque_mn_m: 2.0", "rotor_inertia_kg_m2: 0.5\n      max_torque_mn_m: 2.0", "spacecraft.wheels", "positive definite", "wheels:"),
    "unknown wheel preset": (SLEW, "preset: sinclair_rw ", "preset: sinclair_wr ", "spacecraft.wheels[0].preset", "did you mean 'sinclair_rw'?", None),
    "unknown gyro preset": (ORBIT, "preset: adis16251", "preset: adis16521", "spacecraft.sensors.gyro.preset", "did you mean 'adis16251'?", None),
    "wheel speeds of the wrong length": (SLEW, "wheel_speed_rad_s: bias", "wheel_speed_rad_s: [1, 2]", "initial.wheel_speed_rad_s", "2 entries for 3 wheels", None),
    "repeated requirement id": (SLEW, "ids: [AC.16]", "ids: [AC.16, AC.16]", "requirements[0].ids[1]", "listed twice", None),
    "unknown TLE name": (ORBIT, "tle_name: CANX-2 (2024", "tle_name: CANX-9", "environment.orbit.tle_name", "matches none of", None),
    "start past IGRF-14": (ORBIT, "tle_name: CANX-2 (2024\n", "tle_name: CANX-2 (2024\n    start_utc: 2029-12-31T23:59:00\n    max_days_from_epoch: 10000\n", "environment.orbit.start_utc", "outside IGRF-14's validity", "start_utc"),
    "start far from the element epoch": (ORBIT, "tle_name: CANX-2 (2024\n", "tle_name: CANX-2 (2024\n    start_utc: 9999-12-31\n", "environment.orbit.start_utc", "days from the element epoch", "start_utc"),
    "run past the year 9999": (ORBIT, "tle_name: CANX-2 (2024\n", "tle_name: CANX-2 (2024\n    start_utc: 9999-12-31T23:59:00\n", "environment.orbit.start_utc", "after the year 9999", "start_utc"),
    "orbit inside the Earth's atmosphere": (
        ORBIT, "tle_name: CANX-2 (2024",
        "elements: {epoch_utc: 2026-01-01, altitude_km: 1, eccentricity: 0.001, inclination_deg: 98, raan_deg: 0, arg_perigee_deg: 0, mean_anomaly_deg: 0}",
        "environment.orbit.elements", "decayed", None),
    "orbit that decays during the run": (
        ORBIT, "tle_name: CANX-2 (2024",
        "elements: {epoch_utc: 2026-01-01, altitude_km: 150, eccentricity: 0.001, inclination_deg: 98, raan_deg: 0, arg_perigee_deg: 0, mean_anomaly_deg: 0, bstar: 0.01}",
        "environment.orbit.elements", "SGP4 error 6", None),
    "EKF without an attitude sensor": (
        ORBIT, "    magnetometer: {preset: gnb_magnetometer, believed_misalignment_deg: [0.5, -0.5, 0.5], believed_bias_ut: [1.0, -1.0, 0.5]}\n"
        "    sun_sensors: {preset: gnb_sun_sensors}\n",
        "", "flight_software.estimator", "needs an attitude sensor", "estimator:"),
    "cascade naming a sensor not fitted": (
        ORBIT, "    update: cascaded\n", "    update: cascaded\n    cascade_order: [gyro, star_tracker]\n",
        "flight_software.estimator.cascade_order[1]", "'star_tracker' is not fitted", "cascade_order"),
    "belief of the wrong shape": (
        ORBIT, "believed_bias_ut: [1.0, -1.0, 0.5]", "believed_bias_ut: [1.0, -1.0]",
        "spacecraft.sensors.magnetometer.believed_bias_ut[2]", "too few items", None),
    "belief in the wrong unit (nT for uT)": (
        ORBIT, "believed_bias_ut: [1.0, -1.0, 0.5]", "believed_bias_ut: [1000.0, -1000.0, 500.0]",
        "spacecraft.sensors.magnetometer.believed_bias_ut", "+-100 uT", None),
    "sun-sensor gap belief in metres": (
        ORBIT, "    sun_sensors: {preset: gnb_sun_sensors}\n", "    sun_sensors: {preset: gnb_sun_sensors, fine: {believed_gap_mm: 0.001}}\n",
        "spacecraft.sensors.sun_sensors.fine.believed_gap_mm", "in metres", None),
    "belief for a magnetometer not fitted": (
        ORBIT, "magnetometer: {preset: gnb_magnetometer, believed_misalignment_deg",
        "magnetometer: {enabled: false, preset: gnb_magnetometer, believed_misalignment_deg",
        "spacecraft.sensors.magnetometer.believed_misalignment_deg", "not fitted", None),
    "gyro belief for gyros not fitted": (
        ORBIT, "    gyro: {preset: adis16251}", "    gyro: {enabled: false, preset: adis16251, believed_scale_factor_error: [0.01, 0.01, 0.01]}",
        "spacecraft.sensors.gyro.believed_scale_factor_error", "not fitted", None),
    "gyro scale-factor belief in percent": (
        ORBIT, "    gyro: {preset: adis16251}", "    gyro: {preset: adis16251, believed_scale_factor_error: [1.0, 1.0, 1.0]}",
        "spacecraft.sensors.gyro.believed_scale_factor_error", "[-0.5, 0.5]", None),
    "a dispersed belief": (
        ORBIT, "\nrequirements:\n",
        "\ndispersions:\n  - {parameter: spacecraft.sensors.magnetometer.believed_bias_ut, distribution: normal, sigma: 1.0}\nrequirements:\n",
        "dispersions[0].parameter", "moves the truth only", "believed_bias_ut, distribution"),
    "nan EKF sigma": (
        ORBIT, "    update: cascaded\n", "    update: cascaded\n    measurement_sigma: {magnetometer_deg: .nan}\n",
        "flight_software.estimator.measurement_sigma.magnetometer_deg", "finite", "measurement_sigma"),
    "detumble without its gain": (
        ORBIT, "  magnetorquer_law: {type: dumping, gain_per_s: 0.002}\n",
        "  magnetorquer_law: {type: dumping, gain_per_s: 0.002}\n  modes: [{time_s: 0, mode: detumble}]\n",
        "flight_software.modes[0].mode", "detumble_gain_a_m2_s_per_t", "modes"),
    "thrust law beside quaternion targets": (
        ORBIT, "  magnetorquer_law: {type: dumping, gain_per_s: 0.002}\n",
        "  magnetorquer_law: {type: dumping, gain_per_s: 0.002}\n  target_law: {type: thrust_vector, generator: {phase: pco}}\n",
        "flight_software.target_law", "replaces the quaternion 'targets'", "target_law"),
    "unknown guidance phase": (
        ORBIT, "  magnetorquer_law: {type: dumping, gain_per_s: 0.002}\n",
        "  magnetorquer_law: {type: dumping, gain_per_s: 0.002}\n  target_law: {type: thrust_vector, generator: {phase: cruise}}\n",
        "flight_software.target_law.generator.phase", "pco", "target_law"),
    "nan requirement limit": (REQS, "limit: {value: 50, unit: s}", "limit: {value: .nan, unit: s}", "requirements[1].limit.value", "finite", None),
    "-inf requirement limit": (REQS, "limit: {value: 50, unit: s}", "limit: {value: -.inf, unit: s}", "requirements[1].limit.value", "finite", None),
    "negative settling limit": (REQS, "limit: {value: 50, unit: s}", "limit: {value: -5, unit: s}", "requirements[1].limit.value", "must be positive", None),
    "a response window with both for and until": (
        REQS, "    trigger: {upon: target_change}\n    metric: {type: settling_time, band_fraction: 0.02, window: {value: 150, unit: s}}",
        "    trigger: {upon: target_change, for: {value: 5, unit: s}, until: thruster_firing}\n    metric: max",
        "requirements[1].trigger.until", "give one, not both", "trigger"),
    "an any_of of one condition": (
        REQS, "    trigger: {upon: target_change}\n    metric: {type: settling_time, band_fraction: 0.02, window: {value: 150, unit: s}}",
        "    scope: {while: [{any_of: [sunlit]}]}\n    metric: max", "requirements[1].scope.while[0].any_of", "at least 2", "scope"),
    "window ending before it starts": (
        REQS, "    trigger: {upon: target_change}\n    metric: {type: settling_time, band_fraction: 0.02, window: {value: 150, unit: s}}",
        "    scope: {from_s: 100, to_s: 50}\n    metric: max", "requirements[1].scope.to_s", "must not be before from_s", "scope"),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_bad_input_is_refused_at_its_field(case, tree, capsys):
    file, old, new, field, words, at = CASES[case]
    edited = tree(file, old, new)
    scenario = tree.root / (file if file != REQS else SLEW)
    problems = refused(capsys, [scenario], tree.root / "out")
    first = problems[0]
    assert first["field"] == field and words in first["message"], problems
    assert first["file"] == str(edited if file != REQS else edited.resolve())
    assert int(first["line"]) == line_of(edited, at or new.strip().splitlines()[0].strip())


def test_one_bad_scenario_among_good_ones_writes_nothing(tree, capsys):
    """A malformed open-loop CSV is read in the validation pass: the good scenario before it is
    not flown and nothing of it is written."""
    tree(SLEW, "ids: [AC.16]", "ids: [AC.16]")
    bad = tree.root / "scenarios" / "replay.yaml"
    bad.write_text(
        (tree.root / SLEW).read_text().replace(
            "    type: pd              # CanX-4&5 uses PD (reference section 7)", "    type: open_loop\n    csv: cmd.csv\n    # was: pd"
        ).split("    # was: pd")[0]
        + "\ntargets: []\nsimulation: {duration_s: 20}\n"
    )
    (tree.root / "scenarios" / "cmd.csv").write_text("time_s,w1,w2,w3\n0,0.1,0,0\n5,0.1,abc,0\n")
    problems = refused(capsys, [tree.root / SLEW, bad], tree.root / "out")
    assert problems == [
        {"file": str((tree.root / "scenarios" / "cmd.csv").resolve()), "line": "3", "column": "7", "field": "w2",
         "message": "expected a number (time_s, then 3 torques in mN m (one per wheel)), got 'abc'"}
    ]


def test_missing_csv_is_reported_at_its_key(tree, capsys):
    text = (tree.root / SLEW).read_text()
    head, tail = text.split("  controller:\n", 1)
    tail = tail.split("\ntargets:", 1)[1]
    path = tree.root / "scenarios" / "replay.yaml"
    path.write_text(head + "  controller:\n    type: open_loop\n    csv: absent.csv\n\ntargets:" + tail)
    (problem,) = refused(capsys, [path], tree.root / "out")
    assert problem["field"] == "flight_software.controller.csv" and "cannot read" in problem["message"]
    assert int(problem["line"]) == line_of(path, "csv: absent.csv")


def test_csv_row_errors_name_line_column_and_header(tree):
    path = tree.root / "scenarios" / "cmd.csv"
    scenario = tree(SLEW, "    type: pd              # CanX-4&5 uses PD (reference section 7)", "    type: open_loop\n    csv: cmd.csv\n    ")
    text = scenario.read_text()
    scenario.write_text(text[: text.index("    csv: cmd.csv\n") + len("    csv: cmd.csv\n")] + text[text.index("\ntargets:"):])
    for rows, line, column, field, words in [
        ("0,1,2\n", 2, 1, "<row>", "expected 4 columns"),
        ("0,1,2,3\n0,1,2,3\n", 3, 1, "time_s", "strictly ascending"),
        ("0,1,inf,3\n", 2, 5, "w2", "finite"),
        ("-1,1,2,3\n", 2, 1, "time_s", ">= 0"),
    ]:
        path.write_text("time_s,w1,w2,w3\n" + rows)
        with pytest.raises(ConfigError) as info:
            build(load_scenario(scenario), scenario.parent)
        err = info.value
        assert (err.path, err.line, err.column, err.field) == (str(path.resolve()), line, column, field), err
        assert words in err.message, err


@pytest.mark.parametrize("make_out", [
    lambda tmp: (tmp / "a-file.txt", "exists and is not a directory"),
    lambda tmp: (tmp / "a-file.txt" / "sub", "cannot write there"),
    lambda tmp: (__import__("pathlib").Path("/proc/adcs-verify-out"), "cannot write there"),
])
def test_unusable_out_is_refused_before_flying(make_out, root, tmp_path, capsys):
    (tmp_path / "a-file.txt").write_text("keep me")
    out, words = make_out(tmp_path)
    assert main([str(root / SLEW), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(f"adcs-verify: error: --out {out}: ") and words in captured.err
    assert "flying" not in captured.err and captured.out == ""
    assert (tmp_path / "a-file.txt").read_text() == "keep me"


def test_a_scenario_selecting_no_requirement_says_so_and_exits_1(tree, capsys):
    path = tree(SLEW, "requirements:\n  - file: ../requirements/canx45.yaml\n    ids: [AC.16]\n", "requirements: []\n")
    assert main([str(path)]) == 1
    assert f"{path}: selects no requirement" in capsys.readouterr().err


def test_outputs_have_the_users_file_mode_and_stale_temporaries_are_removed(root, tmp_path):
    import os

    out = tmp_path / "out"
    run_dir = out / "canx45_slew90"
    run_dir.mkdir(parents=True)
    # leftovers of a run killed mid-write (a pid that cannot be running), and a live writer's
    dead = run_dir / ".signals.adcs-tmp-999999999-0a1b2c3d.npz"
    live = run_dir / f".signals.adcs-tmp-{os.getppid()}-0a1b2c3d.npz"
    foreign = run_dir / ".signals.something-else.npz"
    for path in (dead, live, foreign):
        path.write_bytes(b"partial")
    old = os.umask(0o022)
    try:
        assert main([str(root / SLEW), "--out", str(out)]) == 0
    finally:
        os.umask(old)
    for path in (out / "results.json", out / "junit.xml", run_dir / "signals.npz", run_dir / "AC.16.png"):
        assert path.stat().st_mode & 0o777 == 0o644, path
    assert not dead.exists() and live.exists() and foreign.exists()
    assert not [p for p in run_dir.iterdir() if "adcs-tmp" in p.name and p != live]
