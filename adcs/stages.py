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
from adcs.sensors.gyro import GYRO_CHANNELS, GyroRecord
from adcs.sensors.magnetometer import MAGNETOMETER_CHANNELS, MagnetometerRecord
from adcs.sensors.star_tracker import STAR_TRACKER_CHANNELS, StarTrackerRecord
from adcs.sensors.sun_sensors import SUN_SENSOR_CHANNELS, SunSensorRecord


class Stage(NamedTuple):
    """One row of the table. An optional stage says when a scenario configures its model
    (``configured(scenario)``, adcs.scenario.schema.Scenario) and when built inputs fit it
    (``fitted(inputs)``, adcs.fly.simulation.FlightInputs); a sensor names its row of the
    estimator's view of the sensors (an adcs.fsw.ekf sensor code)."""

    record: type
    channels: tuple[ChannelSpec, ...]
    configured: Callable[[Any], bool] | None = None  # None: always recorded
    fitted: Callable[[Any], bool] | None = None
    ekf_row: int | None = None

    @property
    def optional(self) -> bool:
        return self.configured is not None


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
    "gyro": Stage(GyroRecord, GYRO_CHANNELS, configured=lambda s: s.spacecraft.sensors.gyro is not None,
                  fitted=lambda inputs: bool(inputs.gyro.enabled.any()), ekf_row=SENSOR_GYRO),
    "magnetometer": Stage(MagnetometerRecord, MAGNETOMETER_CHANNELS,
                          configured=lambda s: s.spacecraft.sensors.magnetometer is not None,
                          fitted=lambda inputs: bool(inputs.magnetometer.enabled.any()), ekf_row=SENSOR_MAGNETOMETER),
    "star_tracker": Stage(StarTrackerRecord, STAR_TRACKER_CHANNELS,
                          configured=lambda s: s.spacecraft.sensors.star_tracker is not None,
                          fitted=lambda inputs: bool(inputs.star_tracker.enabled.any()), ekf_row=SENSOR_STAR_TRACKER),
    "sun_sensors": Stage(SunSensorRecord, SUN_SENSOR_CHANNELS, configured=lambda s: s.spacecraft.sensors.sun_sensors is not None,
                         fitted=lambda inputs: bool(inputs.sun_sensors.enabled), ekf_row=SENSOR_SUN),
    # the flight software's processing of the raw outputs (adcs.fsw.measurement), recorded with its sensor
    "gyro_rate": Stage(GyroRateRecord, GYRO_RATE_CHANNELS, configured=lambda s: s.spacecraft.sensors.gyro is not None,
                       fitted=lambda inputs: bool(inputs.gyro.enabled.any())),
    "magnetic_field": Stage(MagneticFieldRecord, MAGNETIC_FIELD_CHANNELS,
                            configured=lambda s: s.spacecraft.sensors.magnetometer is not None,
                            fitted=lambda inputs: bool(inputs.magnetometer.enabled.any())),
    "sun_vector": Stage(SunVectorRecord, SUN_VECTOR_CHANNELS, configured=lambda s: s.spacecraft.sensors.sun_sensors is not None,
                        fitted=lambda inputs: bool(inputs.sun_sensors.enabled)),
    "magnetorquers": Stage(MagnetorquerRecord, MAGNETORQUER_CHANNELS, configured=lambda s: s.spacecraft.magnetorquers is not None,
                           fitted=lambda inputs: bool(inputs.magnetorquers.enabled)),
    "modes": Stage(ModeRecord, MODE_CHANNELS),
}

#: stages that record only when their model is there (an orbit, a sensor or actuator fitted)
OPTIONAL_STAGES = tuple(name for name, stage in STAGES.items() if stage.optional)

#: the stages' records, (N, T, ...) arrays each, a field per row of :data:`STAGES` in its order
FlightRecord = NamedTuple("FlightRecord", [(name, stage.record) for name, stage in STAGES.items()])


def configured_stages(scenario) -> set[str]:
    """The optional stages a scenario configures (adcs.scenario.schema.Scenario)."""
    return {name for name, stage in STAGES.items() if stage.optional and stage.configured(scenario)}


def fitted_stages(inputs) -> set[str]:
    """The optional stages built inputs fit (adcs.fly.simulation.FlightInputs)."""
    return {name for name, stage in STAGES.items() if stage.optional and stage.fitted(inputs)}


def recorded_stages(optional_present: set[str]) -> set[str]:
    """Every stage but the optional ones not present; the others are allocated with no samples."""
    return {name for name, stage in STAGES.items() if not stage.optional or name in optional_present}


def allocate_record(n_members: int, n_samples: int, n_wheels: int, active: set[str]) -> FlightRecord:
    """Zeroed record arrays of ``n_samples`` frame samples for a batch; stages not in ``active``
    get arrays with no samples."""
    return FlightRecord(**{
        name: allocate(stage.record, stage.channels, n_members, n_samples if name in active else 0, n_wheels)
        for name, stage in STAGES.items()
    })


def record_floats_per_sample(n_wheels: int, stages: set[str]) -> int:
    """Float64 values one member records per frame sample in ``stages`` (adcs.scenario.budget
    sizes runs from it)."""
    return sum(floats_per_sample(stage.channels, n_wheels) for name, stage in STAGES.items() if name in stages)
