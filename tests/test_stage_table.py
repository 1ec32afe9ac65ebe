"""The stage table (adcs.stages) is the one declaration of the frame loop's stages: the record
tuple, the recorded stages, the kernel's record arguments and the EKF's measurement rows all
follow it."""

import hashlib
import inspect
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from adcs.fly.build import build
from adcs.fly.kernel_source import kernel_text
from adcs.fly.run import stage_channels
from adcs.fly.simulation import (
    FlightInputs,
    FrameLoop,
    fly,
    fly_member_kernel,
    fly_members_kernel,
    inputs_type,
    kernel_arguments,
)
from adcs.fsw.ekf import SENSOR_NAMES
from adcs.scenario.schema import Scenario
from adcs.stages import OPTIONAL_STAGES, STAGES, FlightRecord, SensorModel, recorded_stages, sensor_stage
from tests.toy_sensor import (
    HORIZON_SENSOR_CHANNELS,
    HorizonSensorConfig,
    HorizonSensorParams,
    HorizonSensorRecord,
    horizon_sensor_from_config,
    horizon_sensor_measure_into,
)

ROOT = Path(__file__).resolve().parents[1]


def test_the_record_tuple_and_the_recorded_stages_follow_the_table():
    assert FlightRecord._fields == tuple(STAGES)
    assert [FlightRecord.__annotations__[name] for name in STAGES] == [s.record for s in STAGES.values()]
    assert set(OPTIONAL_STAGES) == {"environment", "gyro", "magnetometer", "star_tracker", "sun_sensors", "gyro_rate",
                                    "magnetic_field", "sun_vector", "magnetorquers"}
    assert recorded_stages(set()) == set(STAGES) - set(OPTIONAL_STAGES)
    assert recorded_stages({"gyro"}) == set(STAGES) - set(OPTIONAL_STAGES) | {"gyro"}


def test_the_kernel_takes_every_input_and_every_stage_record_by_name():
    names = list(inspect.signature(fly_members_kernel.py_func).parameters)[4:]  # after first, stop, k0, k1
    assert names == list(FlightInputs._fields) + ["state"] + [f"{name}_rec" for name in STAGES]
    assert list(inspect.signature(fly_member_kernel.py_func).parameters)[3:] == names  # after b, k0, k1


def test_kernel_arguments_bind_each_tuple_to_its_own_name():
    inputs = FlightInputs(*(f"in:{name}" for name in FlightInputs._fields))
    record = FlightRecord(*(f"rec:{name}" for name in STAGES))
    named = kernel_arguments(inputs, "the state", record)
    assert named["gyro"] == "in:gyro" and named["gyro_rec"] == "rec:gyro" and named["state"] == "the state"
    assert len(named) == len(FlightInputs._fields) + 1 + len(STAGES)


def test_each_sensor_stage_names_its_ekf_measurement_row():
    rows = {name: stage.ekf_row for name, stage in STAGES.items() if stage.ekf_row is not None}
    assert rows == {name: SENSOR_NAMES.index(name) for name in SENSOR_NAMES}


# --- a sensor added by its module and one table row (docs/design.md, "what adding a sensor takes")

TOY_ROW = sensor_stage("horizon_sensor", HorizonSensorRecord, HORIZON_SENSOR_CHANNELS, SensorModel(
    HorizonSensorParams, horizon_sensor_from_config, horizon_sensor_measure_into, ("key", "q_bi", "r_i")))
TOY_TABLE = {**STAGES, "horizon_sensor": TOY_ROW}


@pytest.fixture(scope="module")
def toy_flight():
    """The ATO scenario's first 300 s flown by the toy table's loop (the horizon sensor fitted,
    with noise) and by the bundled table's, from the same built inputs. The toy's first: on a
    cold cache the suite's first worker compiles the bundled kernel meanwhile (conftest.FIRST),
    and this one then loads it."""
    data = yaml.safe_load((ROOT / "scenarios" / "canx45_ato.yaml").read_text())
    data["simulation"]["duration_s"] = 300.0
    data["requirements"] = []
    built = build(Scenario.model_validate(data), ROOT / "scenarios")
    loop = FrameLoop(TOY_TABLE)
    n = built.inputs.n_members
    toy_inputs = loop.inputs(**built.inputs._asdict(),
                             horizon_sensor=horizon_sensor_from_config(HorizonSensorConfig(noise_std=1e-3), n))
    toy = fly(toy_inputs)
    return built, fly(built.inputs), toy_inputs, toy


def test_a_toy_sensor_added_by_one_table_row_flies_and_is_recorded(toy_flight):
    built, bundled, toy_inputs, toy = toy_flight
    assert "horizon_sensor" in toy_inputs.active_stages() and toy.horizon_sensor.hs_valid.all()
    q_bi = toy.truth.q_bi[0]
    r_i = built.inputs.environment.r_i_m[: q_bi.shape[0]]
    nadir_b = -Rotation.from_quat(q_bi).inv().apply(r_i / np.linalg.norm(r_i, axis=1, keepdims=True))  # C_bi = R^T
    noise = toy.horizon_sensor.nadir_b_meas[0] - nadir_b
    assert abs(noise.std() / 1e-3 - 1.0) < 0.1 and abs(noise.mean()) < 2e-4  # 903 draws of sigma 1e-3
    assert "nadir_b_meas" in stage_channels(toy, TOY_TABLE)
    for name in STAGES:  # a sensor the flight software does not read changes nothing else, bit for bit
        for ours, theirs in zip(getattr(toy, name), getattr(bundled, name)):
            np.testing.assert_array_equal(ours, theirs, err_msg=name)


def test_the_kernel_text_writes_one_measure_call_per_sensor_row_and_refuses_an_unknown_sense():
    text = kernel_text(TOY_TABLE, inputs_type(TOY_TABLE)._fields)
    assert text.count("horizon_sensor_measure_into(horizon_sensor, b, k, j, key, x[3:7], env.r_i_m[j], horizon_sensor_rec)") == 1
    assert "from tests.toy_sensor import horizon_sensor_measure_into" in text
    assert not [line for line in text.splitlines() if line.strip().startswith("#@")]  # every marker filled
    blind = TOY_ROW._replace(sensor=TOY_ROW.sensor._replace(senses=("key", "q_bi_est")))
    with pytest.raises(ValueError, match="q_bi_est"):
        kernel_text({**STAGES, "horizon_sensor": blind}, ())


def test_an_edit_of_a_sensor_module_outside_the_package_changes_the_kernel_text(tmp_path, monkeypatch):
    """The cache is keyed by adcs/ alone: a sensor module outside it puts the hash of its bytes in
    the kernel's text (so an edit compiles anew); the bundled table's text has none."""
    import tests.toy_sensor as toy_module

    fields = inputs_type(TOY_TABLE)._fields
    text = kernel_text(TOY_TABLE, fields)
    digest = hashlib.sha256(Path(toy_module.__file__).read_bytes()).hexdigest()[:16]
    assert f"# tests.toy_sensor: sha256 {digest}" in text.splitlines()[:3]
    assert "sha256" not in kernel_text(STAGES, inputs_type(STAGES)._fields)
    edited = tmp_path / "toy_sensor.py"
    edited.write_text(Path(toy_module.__file__).read_text() + "# an edit\n")
    monkeypatch.setattr(toy_module, "__file__", str(edited))
    assert kernel_text(TOY_TABLE, fields) != text


def test_the_kernel_file_is_written_once_and_elsewhere_when_the_cache_cannot_hold_it(tmp_path, monkeypatch):
    from adcs.fly import kernel_source

    monkeypatch.setattr(kernel_source, "derived_cache_dir", lambda name: tmp_path / name)
    first = kernel_source.written_once("text\n", "k")
    stamp = first.stat().st_mtime_ns
    assert first == tmp_path / "frame_loop" / "k.py" and kernel_source.written_once("text\n", "k") == first
    assert first.stat().st_mtime_ns == stamp and list(first.parent.iterdir()) == [first]  # never rewritten, no partials
    first.write_text("something else\n")  # not this text (a damaged file): written elsewhere, the damage left alone
    other = kernel_source.written_once("text\n", "k")
    assert other != first and other.read_text() == "text\n" and first.read_text() == "something else\n"
    (tmp_path / "blocked").write_text("a file where the cache directory would be")
    monkeypatch.setattr(kernel_source, "derived_cache_dir", lambda name: tmp_path / "blocked" / name)
    assert kernel_source.written_once("text\n", "k").read_text() == "text\n"  # a temporary directory: a run never dies of its cache
