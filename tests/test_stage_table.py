"""The stage table (adcs.stages) is the one declaration of the frame loop's stages: the record
tuple, the recorded stages, the kernel's record arguments and the EKF's measurement rows all
follow it."""

import inspect

from adcs.fly.simulation import FlightInputs, fly_member_kernel, fly_members_kernel, kernel_arguments
from adcs.fsw.ekf import SENSOR_NAMES
from adcs.stages import OPTIONAL_STAGES, STAGES, FlightRecord, recorded_stages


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
