"""The stage table: every stage of the frame loop, declared once (adcs.fly.simulation runs them).

A stage is one model's or flight-software function's step per control frame; it writes a record
tuple of (N, T, ...) arrays whose channels (adcs.core.channels.ChannelSpec) are declared beside
the model. From this table come :class:`FlightRecord` (a field per stage, in table order), the
stages a scenario records (:func:`recorded_stages`), the record arrays (:func:`allocate_record`)
and the recorded floats per sample the memory budget sizes a run by (adcs.scenario.budget).
An optional stage records only when its model is fitted (an orbit, a sensor, magnetorquers);
the others always record. The table sits above the models and the flight software it names and
below the scenario schema and the kernel, which read it.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, NamedTuple

from adcs.actuators.magnetorquer import MAGNETORQUER_CHANNELS, MagnetorquerRecord
from adcs.actuators.reaction_wheel import WHEEL_CHANNELS, WheelRecord
from adcs.core.channels import ChannelSpec, allocate, floats_per_sample
from adcs.dynamics import LOADS_CHANNELS, TRUTH_CHANNELS, LoadsRecord, TruthRecord
from adcs.environment.stage import ENVIRONMENT_CHANNELS, EnvironmentRecord
from adcs.fsw.control import CONTROL_CHANNELS, ControlRecord
from adcs.fsw.ekf import SENSOR_GYRO, SENSOR_MAGNETOMETER, SENSOR_STAR_TRACKER, SENSOR_SUN
from adcs.fsw.estimator import ESTIMATE_CHANNELS, EstimateRecord
from adcs.fsw.guidance import TARGET_CHANNELS, TargetRecord
from adcs.fsw.measurement import (
    GYRO_RATE_CHANNELS,
    MAGNETIC_FIELD_CHANNELS,
    SUN_VECTOR_CHANNELS,
    GyroRateRecord,
    MagneticFieldRecord,
    SunVectorRecord,
)
from adcs.fsw.modes import MODE_CHANNELS, ModeRecord
from adcs.sensors.gyro import GYRO_CHANNELS, GyroParams, GyroRecord, gyro_from_config, gyro_measure_into
from adcs.sensors.magnetometer import (
    MAGNETOMETER_CHANNELS,
    MagnetometerParams,
    MagnetometerRecord,
    magnetometer_from_config,
    magnetometer_measure_into,
)
from adcs.sensors.star_tracker import (
    STAR_TRACKER_CHANNELS,
    StarTrackerParams,
    StarTrackerRecord,
    star_tracker_from_config,
    star_tracker_measure_into,
)
from adcs.sensors.sun_sensors import (
    SUN_SENSOR_CHANNELS,
    SunSensorParams,
    SunSensorRecord,
    sun_sensors_from_config,
    sun_sensors_measure_into,
)


class SensorModel(NamedTuple):
    """What the frame loop needs of a sensor besides its record: its parameter tuple (the
    FlightInputs field named as its stage), built by ``from_config(section, n_members)`` from
    the scenario's ``spacecraft.sensors.<stage>`` (None when not fitted: ``enabled`` all zero),
    and ``measure(params, b, k, j, *senses, record)``, a numba kernel the frame loop calls at
    frame k (record row j) for each member b whose ``params.enabled[b]`` is non-zero, with the
    true quantities ``senses`` names (adcs.fly.kernel_source.SENSES: what a sensor may sense)."""

    params: type
    from_config: Callable[[Any, int], Any]
    measure: Callable
    senses: tuple[str, ...]


class Stage(NamedTuple):
    """One row of the table. An optional stage says when a scenario configures its model
    (``configured(scenario)``, adcs.scenario.schema.Scenario) and when built inputs fit it
    (``fitted(inputs)``, adcs.fly.simulation.FlightInputs); a sensor (:func:`sensor_stage`)
    carries its model and, if the filter reads it, its row of the estimator's view of the
    sensors (an adcs.fsw.ekf sensor code)."""

    record: type
    channels: tuple[ChannelSpec, ...]
    configured: Callable[[Any], bool] | None = None  # None: always recorded
    fitted: Callable[[Any], bool] | None = None
    ekf_row: int | None = None
    sensor: SensorModel | None = None

    @property
    def optional(self) -> bool:
        return self.configured is not None


def sensor_stage(name: str, record: type, channels: tuple[ChannelSpec, ...], model: SensorModel,
                 ekf_row: int | None = None) -> Stage:
    """The row of sensor ``name``: configured by ``spacecraft.sensors.<name>``, fitted when any
    member's ``inputs.<name>.enabled`` is non-zero."""
    return processing_stage(name, record, channels)._replace(ekf_row=ekf_row, sensor=model)


def processing_stage(sensor: str, record: type, channels: tuple[ChannelSpec, ...]) -> Stage:
    """A row recorded when, and only when, sensor ``sensor`` is: the sensor's own
    (:func:`sensor_stage`), or the flight software's processing of its raw outputs
    (adcs.fsw.measurement)."""
    return Stage(record, channels, configured=lambda s: getattr(s.spacecraft.sensors, sensor) is not None,
                 fitted=lambda inputs: bool(getattr(inputs, sensor).enabled.any()))


#: the frame loop's stages in kernel order (adcs.fly.simulation)
STAGES = {
    "truth": Stage(TruthRecord, TRUTH_CHANNELS),
    "estimate": Stage(EstimateRecord, ESTIMATE_CHANNELS),
    "target": Stage(TargetRecord, TARGET_CHANNELS),
    "control": Stage(ControlRecord, CONTROL_CHANNELS),
    "wheels": Stage(WheelRecord, WHEEL_CHANNELS),
    "loads": Stage(LoadsRecord, LOADS_CHANNELS),
    "environment": Stage(EnvironmentRecord, ENVIRONMENT_CHANNELS, configured=lambda s: s.environment is not None,
                         fitted=lambda inputs: bool(inputs.environment.on)),
    "gyro": sensor_stage("gyro", GyroRecord, GYRO_CHANNELS, SensorModel(
        GyroParams, gyro_from_config, gyro_measure_into, ("t_k", "key", "omega_b", "omega_dot_b")), ekf_row=SENSOR_GYRO),
    "magnetometer": sensor_stage("magnetometer", MagnetometerRecord, MAGNETOMETER_CHANNELS, SensorModel(
        MagnetometerParams, magnetometer_from_config, magnetometer_measure_into, ("t_k", "key", "q_bi", "b_i")),
        ekf_row=SENSOR_MAGNETOMETER),
    "star_tracker": sensor_stage("star_tracker", StarTrackerRecord, STAR_TRACKER_CHANNELS, SensorModel(
        StarTrackerParams, star_tracker_from_config, star_tracker_measure_into, ("key", "q_bi", "r_i", "sun_i")),
        ekf_row=SENSOR_STAR_TRACKER),
    "sun_sensors": sensor_stage("sun_sensors", SunSensorRecord, SUN_SENSOR_CHANNELS, SensorModel(
        SunSensorParams, sun_sensors_from_config, sun_sensors_measure_into,
        ("key", "q_bi", "sun_i", "sun_distance", "sunlit_fraction", "albedo_u_i", "albedo_e")), ekf_row=SENSOR_SUN),
    # the flight software's processing of the raw outputs (adcs.fsw.measurement), recorded with its sensor
    "gyro_rate": processing_stage("gyro", GyroRateRecord, GYRO_RATE_CHANNELS),
    "magnetic_field": processing_stage("magnetometer", MagneticFieldRecord, MAGNETIC_FIELD_CHANNELS),
    "sun_vector": processing_stage("sun_sensors", SunVectorRecord, SUN_VECTOR_CHANNELS),
    "magnetorquers": Stage(MagnetorquerRecord, MAGNETORQUER_CHANNELS, configured=lambda s: s.spacecraft.magnetorquers is not None,
                           fitted=lambda inputs: bool(inputs.magnetorquers.enabled)),
    "modes": Stage(ModeRecord, MODE_CHANNELS),
}

#: stages that record only when their model is there (an orbit, a sensor or actuator fitted)
OPTIONAL_STAGES = tuple(name for name, stage in STAGES.items() if stage.optional)

Table = dict[str, Stage]  # a stage table: STAGES, or STAGES with rows added (a sensor under test)


def record_type(stages: Table) -> type:
    """The record tuple of a table: (N, T, ...) arrays per stage, a field per row in its order.
    One class per table (numba compiles a kernel per tuple class)."""
    return _record_type(tuple(stages.items()))


@functools.lru_cache(maxsize=None)
def _record_type(rows: tuple[tuple[str, Stage], ...]) -> type:
    return NamedTuple("FlightRecord", [(name, stage.record) for name, stage in rows])


#: the records of :data:`STAGES`
FlightRecord = record_type(STAGES)


def sensor_stages(stages: Table = STAGES) -> dict[str, Stage]:
    """The table's sensor rows (:func:`sensor_stage`), in kernel order."""
    return {name: stage for name, stage in stages.items() if stage.sensor is not None}


def configured_stages(scenario) -> set[str]:
    """The optional stages a scenario configures (adcs.scenario.schema.Scenario)."""
    return {name for name, stage in STAGES.items() if stage.optional and stage.configured(scenario)}


def fitted_stages(inputs, stages: Table = STAGES) -> set[str]:
    """The optional stages built inputs fit (adcs.fly.simulation.FlightInputs)."""
    return {name for name, stage in stages.items() if stage.optional and stage.fitted(inputs)}


def recorded_stages(optional_present: set[str], stages: Table = STAGES) -> set[str]:
    """Every stage but the optional ones not present; the others are allocated with no samples."""
    return {name for name, stage in stages.items() if not stage.optional or name in optional_present}


def allocate_record(n_members: int, n_samples: int, n_wheels: int, active: set[str], stages: Table = STAGES):
    """Zeroed record arrays (:func:`record_type`) of ``n_samples`` frame samples for a batch;
    stages not in ``active`` get arrays with no samples."""
    return record_type(stages)(**{
        name: allocate(stage.record, stage.channels, n_members, n_samples if name in active else 0, n_wheels)
        for name, stage in stages.items()
    })


def record_floats_per_sample(n_wheels: int, stages: set[str]) -> int:
    """Float64 values one member records per frame sample in ``stages`` (adcs.scenario.budget
    sizes runs from it)."""
    return sum(floats_per_sample(stage.channels, n_wheels) for name, stage in STAGES.items() if name in stages)
