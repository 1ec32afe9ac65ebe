"""Scenario file schema (pydantic v2): what a spacecraft scenario YAML may say.

Every model forbids unknown keys. Units are in field names (``_deg``, ``_s``, ``_mn_m``,
``_rpm``); adcs.fly.build converts them to SI through adcs.core.units, nowhere else.
Quaternions are [e1, e2, e3, eta] (scalar last) and represent C_bi (inertial -> body) for
attitudes, C_ti for targets. Every number must be finite (``.inf`` and ``.nan`` are refused).
Checks that span several fields raise FieldError naming the field they are about.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from adcs.actuators.reaction_wheel import WHEEL_PRESETS
from adcs.core.attitude import quat_from_axis_angle
from adcs.core.loader import ConfigModel as Strict, FieldError
from adcs.core.presets import merged
from adcs.core.schedule import strictly_ascending
from adcs.core.units import DEG
from adcs.dynamics import physical_inertia
from adcs.environment.config import EnvironmentConfig
from adcs.fsw.ephemeris import EphemerisConfig
from adcs.fsw.estimator import EkfConfig
from adcs.fsw.guidance import TargetLawConfig, target_law_problems
from adcs.fsw.modes import ModeRow
from adcs.scenario.budget import MAX_SUBSTEPS_PER_FRAME, estimate_run_bytes, human_bytes, memory_budget_bytes
from adcs.scenario.dispersions import DispersionSpec, parameters
from adcs.sensors.gyro import GyroConfig, uncalibrated as gyro_uncalibrated
from adcs.sensors.magnetometer import MagnetometerConfig, uncalibrated as magnetometer_uncalibrated
from adcs.sensors.star_tracker import StarTrackerConfig
from adcs.sensors.sun_sensors import SunSensorsConfig, uncalibrated as sun_sensors_uncalibrated
from adcs.stages import configured_stages

Vec3 = tuple[float, float, float]


def _unit_vector_check(v: Vec3, name: str) -> Vec3:
    """A direction: its length must be neither zero nor overflow when it is normalised."""
    if not 1e-12 <= math.sqrt(sum(c * c for c in v)) <= 1e150:
        raise ValueError(f"{name} must be a non-zero vector of moderate length (1e-12 to 1e150), got {list(v)}")
    return v


class AttitudeSpec(Strict):
    """An attitude, either as a quaternion [e1 e2 e3 eta] or as a rotation about an axis.

    ``axis`` + ``angle_deg`` is the rotation from the inertial frame to the frame described
    (C = cos a 1 + (1 - cos a) n n^T - sin a n^x).
    """

    quaternion: tuple[float, float, float, float] | None = None
    axis: Vec3 | None = None
    angle_deg: float | None = None

    @model_validator(mode="after")
    def _one_form(self):
        if self.quaternion is not None:
            if self.axis is not None or self.angle_deg is not None:
                raise ValueError("give either 'quaternion' or 'axis' with 'angle_deg', not both")
            norm = math.sqrt(sum(c * c for c in self.quaternion))
            if abs(norm - 1.0) > 1e-6:
                raise ValueError(f"quaternion must have unit norm (|q| = {norm:.9g}); expected [e1, e2, e3, eta] with |q| = 1")
        elif self.axis is None or self.angle_deg is None:
            raise ValueError("expected 'quaternion: [e1, e2, e3, eta]' or both 'axis' and 'angle_deg'")
        else:
            _unit_vector_check(self.axis, "axis")
        return self


    def as_quaternion(self) -> np.ndarray:
        """[e1 e2 e3 eta] of this attitude (normalised)."""
        if self.quaternion is not None:
            q = np.array(self.quaternion, dtype=float)
            return q / np.linalg.norm(q)
        return quat_from_axis_angle(self.axis, self.angle_deg * DEG)


IDENTITY = AttitudeSpec(quaternion=(0.0, 0.0, 0.0, 1.0))


class WheelSpec(Strict):
    """One reaction wheel (reference section 5). Without a preset the wheel is ideal: the command
    is delivered at once, no drop-out near zero speed, friction compensated. ``preset:
    sinclair_rw`` (adcs.actuators.reaction_wheel.WHEEL_PRESETS) brings the Sinclair wheel's
    rotor inertia, torque-loop lag and low-speed drop-out; every key stated beside it overrides
    the preset's value. The source gives no maximum torque or speed: a scenario states them as
    assumptions."""

    preset: str | None = Field(None, description="a named wheel (adcs.actuators.reaction_wheel.WHEEL_PRESETS); "
                                                 "absent: the ideal wheel")
    axis_b: Vec3 = Field(description="spin axis in body axes (normalised on build)")
    rotor_inertia_kg_m2: float = Field(gt=0)
    max_torque_mn_m: float = Field(gt=0)
    max_speed_rpm: float = Field(gt=0)
    bias_speed_rad_s: float = Field(0.0, description="nominal speed held between manoeuvres")
    viscous_damping_n_m_s: float = Field(ge=0, description="B in J dOmega/dt + B Omega = tau, N m s/rad")
    friction_compensation: bool = Field(
        True, description="the wheel's torque loop supplies B Omega so the command is the net torque"
    )
    torque_loop_settling_s: float | None = Field(
        None, gt=0,
        description="2 % settling time of the wheel's torque loop (a second-order lag of the commanded "
                    "torque): 7 s for the re-tuned Sinclair wheel, about 40 s for its first tuning "
                    "(reference section 5); null (the ideal wheel's): the command is delivered at once",
    )
    torque_loop_damping_ratio: float = Field(
        0.7, gt=0, lt=2,
        description="ASSUMPTION: 0.7; the reference gives the settling time of the loop, not its damping",
    )
    coulomb_friction_mn_m: float = Field(
        0.0, ge=0,
        description="ASSUMPTION: 0; the reference measures viscous B only (coast-down); the torque loop "
                    "compensates it like B Omega when friction_compensation is on",
    )
    stiction_speed_rad_s: float = Field(
        0.0, ge=0,
        description="below this speed the delivered torque and the speed reading are zeroed on and off "
                    "by a square wave (reference section 5: on-off telemetry at low speed, 10 rad/s for the "
                    "Sinclair wheel); 0 (the ideal wheel's): no drop-out",
    )
    stiction_period_s: float = Field(
        2.0, gt=0, description="ASSUMPTION: 2 s period (half on, half off) of that square wave; not in the reference"
    )
    speed_noise_rad_s: float = Field(
        0.0, ge=0, description="ASSUMPTION: 0; white noise of the measured wheel speed (reference gives none)"
    )
    speed_lsb_rad_s: float = Field(
        0.0, ge=0, description="ASSUMPTION: 0 (no quantisation); step of the measured wheel speed"
    )

    _preset = model_validator(mode="before")(lambda data: merged(data, WHEEL_PRESETS, "wheel"))
    _axis = field_validator("axis_b")(lambda v: _unit_vector_check(v, "axis_b"))


class SensorsSpec(Strict):
    """The sensors fitted (reference section 4); an absent entry is a sensor not fitted."""

    gyro: GyroConfig | None = None
    magnetometer: MagnetometerConfig | None = None
    star_tracker: StarTrackerConfig | None = None
    sun_sensors: SunSensorsConfig | None = None

    def fitted(self) -> list[str]:
        """Sensors present and enabled, in adcs.fsw.ekf.SENSOR_NAMES order."""
        return [name for name in ("gyro", "magnetometer", "sun_sensors", "star_tracker")
                if getattr(self, name) is not None and getattr(getattr(self, name), "enabled", True)]

    def uncalibrated(self) -> dict[str, str]:
        """{dotted path: why} of every true sensor error the flight software is not told of
        (no belief stated: it assumes the ideal; the report lists each as an assumption)."""
        found = {"gyro": gyro_uncalibrated(self.gyro), "magnetometer": magnetometer_uncalibrated(self.magnetometer),
                 "sun_sensors": sun_sensors_uncalibrated(self.sun_sensors)}
        return {f"spacecraft.sensors.{sensor}.{key}": why for sensor, keys in found.items() for key, why in keys.items()}

    def needing_environment(self) -> list[str]:
        """Fitted sensors that read the orbit, the field or the sun."""
        return [name for name in ("magnetometer", "star_tracker", "sun_sensors") if getattr(self, name) is not None]


class MagnetorquerSpec(Strict):
    """Three orthogonal coils along the body axes (adcs.actuators.magnetorquer)."""

    max_dipole_a_m2: float = Field(gt=0, description="per-axis dipole limit; the source gives none: state it as an ASSUMPTION")


class SpacecraftSpec(Strict):
    """Rigid spacecraft. ``inertia_kg_m2`` is about the centre of mass in body axes and
    INCLUDES the wheel rotors (adcs.dynamics)."""

    name: str = Field(description="the name requirement files match in 'applies_to'")
    mass_kg: float = Field(gt=0)
    inertia_kg_m2: tuple[Vec3, Vec3, Vec3]
    wheels: list[WheelSpec] = Field(min_length=1)
    sensors: SensorsSpec = SensorsSpec()
    magnetorquers: MagnetorquerSpec | None = None

    @field_validator("inertia_kg_m2")
    @classmethod
    def _physical_inertia(cls, v):
        problem = physical_inertia(v)
        if problem:
            raise ValueError(problem)
        return v

    def unit_wheel_axes(self) -> np.ndarray:
        """(W, 3) wheel spin axes, normalised."""
        axes = np.array([w.axis_b for w in self.wheels], dtype=float)
        return axes / np.linalg.norm(axes, axis=1, keepdims=True)


class InitialState(Strict):
    attitude: AttitudeSpec = IDENTITY
    rate_deg_s: Vec3 = (0.0, 0.0, 0.0)
    wheel_speed_rad_s: list[float] | Literal["bias"] = Field(
        "bias", description="speeds relative to the body, or 'bias' for each wheel's bias speed"
    )


class _TimeDomainSpecs(Strict):
    """The second-order time-domain specifications a design places its dominant poles from."""

    settling_time_s: float = Field(gt=0, description="2 % settling time spec of the design, Ts ~ 4 / (zeta wn)")
    overshoot_pct: float = Field(
        gt=0, lt=100, description="percent overshoot spec of the design, 100 exp(-zeta pi / sqrt(1 - zeta^2))"
    )


class PDControllerSpec(_TimeDomainSpecs):
    """Per-axis discrete pole placement from time-domain specs (reference section 7)."""

    type: Literal["pd"]
    axis_spread: float = Field(0.05, ge=0, lt=0.5, description="axis j designed for Ts (1 - spread j)")


class PIDControllerSpec(_TimeDomainSpecs):
    """BRITE's controller: the per-axis PD poles plus an integral state p = int e per axis, with
    its pole near the real part of the PD poles (reference section 7)."""

    type: Literal["pid"]
    axis_spread: float = Field(0.05, ge=0, lt=0.5, description="axis j designed for Ts (1 - spread j)")
    integral_pole_factor: float = Field(
        1.0,
        gt=0,
        description="integral pole z = exp(f Re(s) T), s an axis's PD pole. ASSUMPTION: the source says only "
        "'near the real part of the PD poles'; the default 1 puts it exactly there (|z| of the PD pair)",
    )
    integral_limit_s: float | None = Field(
        None,
        gt=0,
        description="anti-windup: each integral component is clamped to |p_j| <= this (p = int e dt, in s); "
        "absent: unlimited (the source describes no anti-windup)",
    )


class LQRControllerSpec(Strict):
    """Discrete LQR on the full linearised plant x = [w; e], R = 1, Q diagonal (reference section 7)."""

    type: Literal["lqr"]
    rate_weight: float = Field(
        1e-6,
        gt=0,
        description="Q weight on each body rate (SI: w in rad/s, u in N m, R = 1). ASSUMPTION: the source gives "
        "only the ratios; 1e-6 gives CanX-4&5 poles near those of a 30 s PD design, while 1 gives the source's "
        "'aggressive poles' (|z| < 0.11)",
    )
    attitude_to_rate_ratio: float = Field(
        10.0, gt=0, description="Q weight on each attitude error component e over that on a rate (source: 10)"
    )
    weight_nudge: float = Field(
        0.01, ge=0, lt=1, description="diagonal term j = 0..5 of Q multiplied by (1 + nudge j) (source: 1 % apart)"
    )
    design_for_bias: bool = Field(
        False,
        description="design on the plant with the wheel bias momentum; false (default): on the zero-bias plant, "
        "which the source found better when flown on biased wheels",
    )


class ButterworthControllerSpec(_TimeDomainSpecs):
    """The spec pole pair plus four 4th-order Butterworth poles scaled by the spec's wn, placed
    on the full linearised plant (reference section 7)."""

    type: Literal["butterworth"]
    design_for_bias: bool = Field(
        False,
        description="design on the plant with the wheel bias momentum; false (default): on the zero-bias plant, "
        "which the source found better when flown on biased wheels",
    )


class TorqueCommandRow(Strict):
    time_s: float = Field(ge=0)
    wheel_torque_mn_m: list[float]


class OpenLoopSpec(Strict):
    """Piecewise-constant wheel torque commands instead of a controller (for dynamics checks
    and replays): rows here, or a CSV file with columns time_s, then one torque per wheel in
    mN m (path relative to the scenario file)."""

    type: Literal["open_loop"]
    wheel_torque_commands: list[TorqueCommandRow] | None = None
    csv: str | None = None

    @model_validator(mode="after")
    def _one_source(self):
        if (self.wheel_torque_commands is None) == (self.csv is None):
            raise ValueError("open_loop needs exactly one of 'wheel_torque_commands' or 'csv'")
        return self


ControllerSpec = Annotated[
    Union[PDControllerSpec, PIDControllerSpec, LQRControllerSpec, ButterworthControllerSpec, OpenLoopSpec],
    Field(discriminator="type"),
]


class DumpingLawSpec(Strict):
    """Cross-product momentum dumping (adcs.fsw.momentum): holds the wheel momentum at its bias."""

    type: Literal["dumping"]
    gain_per_s: float = Field(gt=0, description="k in m = k (dh x b) / |b|^2: the rate the momentum error decays at")
    bias_frame: Literal["body", "inertial"] = Field(
        "body", description="DESIGN OPTION: 'inertial' holds the wheels' bias momentum as an inertial vector (the momentum "
                            "they carry at q_bi = [0, 0, 0, 1]), seen through the estimated attitude (adcs.fsw.momentum); "
                            "'body' (default): the bias in the body frame")


class BdotLawSpec(Strict):
    """B-dot detumbling (adcs.fsw.momentum): m = -k db/dt from successive magnetometer readings."""

    type: Literal["bdot"]
    gain_a_m2_s_per_t: float = Field(gt=0, description="k_bdot in m = -k_bdot db_b/dt")


MomentumLawSpec = Annotated[Union[DumpingLawSpec, BdotLawSpec], Field(discriminator="type")]


def _estimator_kind(value) -> str:
    """A name (``truth``) or a mapping (the EKF's section): errors then name the right one."""
    return "truth" if isinstance(value, str) else "ekf"


EstimatorSpec = Annotated[
    Union[Annotated[Literal["truth"], Tag("truth")], Annotated[EkfConfig, Tag("ekf")]], Discriminator(_estimator_kind)
]


class FlightSoftwareSpec(Strict):
    control_period_s: float = Field(1.0, gt=0)
    estimator: EstimatorSpec = Field(
        "truth", description="truth: the flight software sees the true state; {type: ekf, ...}: the GNB EKF on the sensors")
    controller: ControllerSpec
    magnetorquer_law: MomentumLawSpec | None = Field(None, description="what the magnetorquers do in active mode; absent: nothing")
    error_quaternion: Literal["shortest", "as_computed"] = Field(
        "shortest", description="shortest: q_bt with eta >= 0 (the shorter way to the target); as_computed: q_bi (x) "
                                "q_ti^-1 as the product gives it, like the source's eq. 3.9 (a target sign flip kicks "
                                "the controller; for the control-law singularity study)")
    target_law: TargetLawConfig | None = Field(
        None, description="thrust_vector (CanX-4&5, reference section 6) or lvlh pointing; absent: the quaternion 'targets'")
    modes: list[ModeRow] = Field(
        default_factory=list, description="mode schedule (adcs.fsw.modes): detumble, passive, active; absent: active throughout")
    detumble_gain_a_m2_s_per_t: float | None = Field(
        None, gt=0, description="k_bdot of the detumble mode's B-dot law (m = -k db_b/dt); needed by a detumble row")
    ephemeris: EphemerisConfig = Field(
        default_factory=EphemerisConfig,
        description="the on-board orbit (aged SGP4 element set), field (IGRF degree and epoch), sun (almanac) and clock "
                    "the filter's references come from (adcs.fsw.ephemeris); each figure an ASSUMPTION (the source is silent)")

    _modes_ascending = field_validator("modes")(lambda rows: strictly_ascending(rows))

    @model_validator(mode="after")
    def _detumble_gain(self):
        for j, row in enumerate(self.modes):
            if row.mode == "detumble" and self.detumble_gain_a_m2_s_per_t is None:
                raise FieldError(("modes", j, "mode"), "detumble needs flight_software.detumble_gain_a_m2_s_per_t (the B-dot gain)")
        return self


class TargetSpec(Strict):
    """Target attitude q_ti from ``time_s`` on (before the first target the controller holds
    the initial attitude)."""

    time_s: float = Field(ge=0)
    attitude: AttitudeSpec


class ObservationSpec(Strict):
    """A scheduled observation (BRITE: an image of the target field): the run records
    ``observation_start`` and ``observation_end`` events, and requirements may be judged
    ``while: [observing]``."""

    start_s: float = Field(ge=0)
    duration_s: float = Field(gt=0)


class ExternalTorqueRow(Strict):
    """Piecewise-constant external torque on the body from ``time_s`` on."""

    time_s: float = Field(ge=0)
    torque_mn_m: Vec3


class StreamSpec(Strict):
    """A long run streamed to disk segment by segment (adcs.fly.stream): memory bounded by one
    segment, a checkpoint at each segment's end, requirements evaluated from the files."""

    segment_s: float = Field(86400.0, gt=0, description="simulated time per segment (file and checkpoint); "
                             "a whole number of control periods")


class SimulationSpec(Strict):
    duration_s: float = Field(gt=0)
    step_s: float = Field(0.1, gt=0, description="RK4 substep; must divide the control period")
    seed: int = Field(0, ge=0, le=2**63 - 1)
    stream: StreamSpec | None = Field(None, description="stream the run to disk in segments (needs --out)")


class RequirementRef(Strict):
    file: str = Field(description="requirement file, relative to the scenario file")
    ids: list[str] | None = Field(None, description="ids to verify; all that apply when absent")

    @model_validator(mode="after")
    def _unique_ids(self):
        for j, rid in enumerate(self.ids or []):
            if rid in self.ids[:j]:
                raise FieldError(("ids", j), f"{rid!r} is listed twice (first as ids[{self.ids.index(rid)}])")
        return self


class Scenario(Strict):
    name: str
    description: str = ""
    spacecraft: SpacecraftSpec
    body_axes: dict[str, Vec3] = Field(
        default_factory=dict,
        description="named body axes; each gives a recorded signal pointing_error_<name>",
    )
    initial: InitialState = InitialState()
    flight_software: FlightSoftwareSpec
    targets: list[TargetSpec] = Field(default_factory=list)
    external_torque: list[ExternalTorqueRow] = Field(default_factory=list)
    observations: list[ObservationSpec] = Field(default_factory=list)
    environment: EnvironmentConfig | None = Field(
        None, description="orbit, field, sun, shadow and disturbance torques; absent: free space"
    )
    simulation: SimulationSpec
    requirements: list[RequirementRef] = Field(default_factory=list)
    dispersions: list[DispersionSpec] = Field(
        default_factory=list, description="distributions of parameters for Monte Carlo members (adcs.scenario.dispersions)"
    )

    @field_validator("body_axes")
    @classmethod
    def _axes_nonzero(cls, v):
        for name, axis in v.items():
            _unit_vector_check(axis, f"body_axes.{name}")
        return v

    _ascending = field_validator("targets", "external_torque")(lambda rows: strictly_ascending(rows))

    @field_validator("observations")
    @classmethod
    def _one_at_a_time(cls, rows):
        for i in range(1, len(rows)):
            if rows[i].start_s < rows[i - 1].start_s + rows[i - 1].duration_s:
                raise FieldError((i, "start_s"), f"observation {i} starts at {rows[i].start_s:g} s, before observation {i - 1} ends "
                                 f"({rows[i - 1].start_s + rows[i - 1].duration_s:g} s): one observation at a time")
        return rows

    @model_validator(mode="after")
    def _dispersed_parameters_exist(self):
        if self.dispersions:
            parameters(self.dispersions, self.model_dump(exclude={"dispersions"}))
        return self

    def optional_stages(self) -> set[str]:
        """The optional stages of the frame loop this scenario has (adcs.stages.OPTIONAL_STAGES)."""
        return configured_stages(self)

    @model_validator(mode="after")
    def _sizes(self):
        """Substeps per frame and the run's memory (adcs.scenario.budget), before anything is allocated."""
        period, step = self.flight_software.control_period_s, self.simulation.step_s
        n_sub = period / step
        if step > period * (1 + 1e-12) or abs(n_sub - round(n_sub)) > 1e-9 * n_sub:
            raise FieldError(
                ("simulation", "step_s"),
                f"step_s={step:g} must divide flight_software.control_period_s={period:g} into a whole "
                "number (>= 1) of RK4 substeps",
            )
        if n_sub > MAX_SUBSTEPS_PER_FRAME:
            raise FieldError(
                ("simulation", "step_s"),
                f"step_s={step:g} gives {n_sub:.3g} substeps per {period:g} s control frame; at most "
                f"{MAX_SUBSTEPS_PER_FRAME} are allowed",
            )
        duration = self.simulation.duration_s
        if duration < period:
            raise FieldError(
                ("simulation", "duration_s"), f"duration_s={duration:g} is shorter than one control period ({period:g} s)"
            )
        n_samples = duration / period + 1.0  # a float: an absurd duration must not overflow an int
        stream = self.simulation.stream
        if stream is not None:
            segments = stream.segment_s / period
            if segments < 1.0 - 1e-9 or abs(segments - round(segments)) > 1e-9 * segments:
                raise FieldError(("simulation", "stream", "segment_s"), f"segment_s={stream.segment_s:g} must be a whole "
                                 f"number (>= 1) of flight_software.control_period_s={period:g}")
            if self.flight_software.target_law is not None:
                raise FieldError(("simulation", "stream"), f"a streamed run needs the targets as a quaternion schedule "
                                 f"('targets'): the {self.flight_software.target_law.type} law's target-change events "
                                 "are computed from the whole run's orbit")
            n_samples = min(n_samples, round(segments) + 1.0)  # memory holds one segment at a time
        n_wheels = len(self.spacecraft.wheels)
        sun = self.spacecraft.sensors.sun_sensors
        albedo_bytes = 32.0 * sun.albedo.max_cells if sun is not None and sun.albedo.enabled else 0.0
        need = estimate_run_bytes(1, n_samples, n_wheels, self.optional_stages(), albedo_bytes)
        budget = memory_budget_bytes()
        if need > budget:
            over = (f"an estimated {human_bytes(need)} of memory, over the {human_bytes(budget)} budget (environment "
                    "variable ADCS_VERIFY_MEMORY_GIB)")
            if stream is not None:
                raise FieldError(("simulation", "stream", "segment_s"), f"segment_s={stream.segment_s:g} at a {period:g} s "
                                 f"control period records {n_samples:.3g} samples a segment, {over}; shorten the segments")
            raise FieldError(
                ("simulation", "duration_s"),
                f"duration_s={duration:g} at a {period:g} s control period records {n_samples:.3g} samples, {over}; "
                "shorten the run, lengthen the control period, or stream it to disk in segments "
                "(simulation.stream: {segment_s: 86400})",
            )
        return self

    @model_validator(mode="after")
    def _physical_wheels(self):
        """The inertia includes the rotors (adcs.dynamics): I_s = I - sum J a a^T must stay positive definite."""
        craft = self.spacecraft
        axes = craft.unit_wheel_axes()
        rotors = np.array([w.rotor_inertia_kg_m2 for w in craft.wheels])
        inertia_s = np.array(craft.inertia_kg_m2) - np.einsum("w,wi,wj->ij", rotors, axes, axes)
        smallest = float(np.linalg.eigvalsh(inertia_s)[0])
        if not smallest > 0.0:
            raise FieldError(
                ("spacecraft", "wheels"),
                f"the rotor inertias exceed the spacecraft inertia: inertia_kg_m2 includes the rotors, "
                f"so I - sum J a a^T must be positive definite (its smallest eigenvalue is {smallest:.3g} kg m^2)",
            )
        return self

    @model_validator(mode="after")
    def _per_wheel_lists(self):
        """Lists with one entry per wheel have as many entries as there are wheels."""
        n_wheels = len(self.spacecraft.wheels)
        speeds = self.initial.wheel_speed_rad_s
        if speeds != "bias" and len(speeds) != n_wheels:
            raise FieldError(
                ("initial", "wheel_speed_rad_s"), f"has {len(speeds)} entries for {n_wheels} wheels"
            )
        controller = self.flight_software.controller
        if isinstance(controller, OpenLoopSpec) and controller.wheel_torque_commands:
            for i, row in enumerate(controller.wheel_torque_commands):
                if len(row.wheel_torque_mn_m) != n_wheels:
                    raise FieldError(
                        ("flight_software", "controller", "wheel_torque_commands", i, "wheel_torque_mn_m"),
                        f"has {len(row.wheel_torque_mn_m)} torques for {n_wheels} wheels",
                    )
        return self

    @model_validator(mode="after")
    def _equipment(self):
        """What the sensors and laws need is there: an orbit for the sensors that read it,
        magnetorquers and a magnetometer for a magnetorquer law."""
        needing = self.spacecraft.sensors.needing_environment()
        if needing and self.environment is None:
            raise FieldError(
                ("spacecraft", "sensors", needing[0]), f"{needing[0]} reads the orbit, field or sun: the scenario needs an 'environment'"
            )
        for problem in target_law_problems(self.flight_software.target_law, n_targets=len(self.targets),
                                           has_environment=self.environment is not None):
            raise FieldError(("flight_software", "target_law"), problem)
        estimator = self.flight_software.estimator
        if estimator != "truth":
            fitted = self.spacecraft.sensors.fitted()
            for where, name in estimator.sensors_named():
                if name not in fitted:
                    raise FieldError(("flight_software", "estimator") + where,
                                     f"{name!r} is not fitted (spacecraft.sensors lists {fitted or 'none'})")
            missing = [name for name in fitted if estimator.cascade_order is not None and name not in estimator.cascade_order]
            if missing:
                raise FieldError(("flight_software", "estimator", "cascade_order"),
                                 f"lacks {', '.join(map(repr, missing))}, fitted: the order lists every fitted sensor's update "
                                 "(a sensor the filter should not use is one not in spacecraft.sensors)")
            cycle, period = estimator.gyro_power_cycle_s, self.flight_software.control_period_s
            if cycle is not None and cycle < period:
                raise FieldError(("flight_software", "estimator", "gyro_power_cycle_s"),
                                 f"{cycle:g} s is shorter than the control period ({period:g} s), at which the flight software commands")
            if not set(fitted) & {"magnetometer", "sun_sensors", "star_tracker"}:
                raise FieldError(("flight_software", "estimator"),
                                 "the EKF needs an attitude sensor: a magnetometer, sun sensors or a star tracker in spacecraft.sensors")
        detumble = [j for j, row in enumerate(self.flight_software.modes) if row.mode == "detumble"]
        if detumble:
            if self.spacecraft.magnetorquers is None:
                raise FieldError(("flight_software", "modes", detumble[0], "mode"), "detumble needs spacecraft.magnetorquers")
            if self.spacecraft.sensors.magnetometer is None:
                raise FieldError(("flight_software", "modes", detumble[0], "mode"), "detumble needs a magnetometer (spacecraft.sensors.magnetometer)")
        if self.flight_software.magnetorquer_law is not None:
            if self.spacecraft.magnetorquers is None:
                raise FieldError(("flight_software", "magnetorquer_law"), "needs spacecraft.magnetorquers")
            if self.spacecraft.sensors.magnetometer is None:
                raise FieldError(("flight_software", "magnetorquer_law"), "needs a magnetometer (spacecraft.sensors.magnetometer) to know the field")
        return self

    @model_validator(mode="after")
    def _controllable(self):
        """A 3-axis closed-loop design exists: wheel axes span 3-D and the settling spec (if the
        controller has one) is reachable."""
        controller, period = self.flight_software.controller, self.flight_software.control_period_s
        if isinstance(controller, OpenLoopSpec):
            return self
        if isinstance(controller, _TimeDomainSpecs) and controller.settling_time_s < 2 * period:
            raise FieldError(
                ("flight_software", "controller", "settling_time_s"),
                f"settling_time_s={controller.settling_time_s:g} is shorter than two control periods "
                f"({2 * period:g} s): a sampled second-order loop cannot settle faster than deadbeat, in two samples",
            )
        axes = self.spacecraft.unit_wheel_axes()
        rank = np.linalg.matrix_rank(axes, tol=1e-6)
        if rank < 3:
            raise FieldError(
                ("spacecraft", "wheels"),
                "a 3-axis controller needs wheel axes spanning all three body axes; the axes of these "
                f"{len(axes)} wheel(s) span only {rank}",
            )
        return self
