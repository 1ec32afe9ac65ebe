"""Scenario (validated config) -> the models' parameter tuples with a leading batch axis.

Each model turns its own validated section into SI arrays (its ``from_config``): the plant
(adcs.dynamics), the wheel drive (adcs.actuators.reaction_wheel), the estimator, target
schedule and controller (adcs.fsw), the external torque and the environment
(adcs.environment). Here boundary units become SI (through adcs.config.units), the controller
is designed from its specs, input files are read and the environment is precomputed. Nothing
here integrates the attitude. Every problem found here is an input problem: a FieldError
naming the scenario key it is about (or a ConfigError at a line of a file the scenario
names), never an internal error.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

import numpy as np

from adcs.actuators.magnetorquer import magnetorquers_from_config
from adcs.actuators.reaction_wheel import drive_from_config
from adcs.batching import batched
from adcs.config.environment_schema import EnvironmentConfig, disturbance_params_from_config
from adcs.config.loader import FieldError
from adcs.config.scenario_schema import Scenario
from adcs.config.units import DEG
from adcs.dynamics import RigidBodyWheels, plant_from_config
from adcs.environment.disturbances import no_disturbances
from adcs.environment.magfield import IGRF_VALID_FROM, IGRF_VALID_TO
from adcs.environment.orbit import satrec_epoch
from adcs.environment.precompute import EnvironmentTimeline, precompute_environment, run_start, satrec_from_config
from adcs.environment.stage import ExternalTorque, environment_arrays, external_torque_from_config
from adcs.fsw.control import controller_from_config
from adcs.fsw.design import ControllerDesign
from adcs.fsw.estimator import estimator_from_config
from adcs.fsw.guidance import GuidanceBuild, target_law_from_config
from adcs.fsw.thrust_guidance import add_firings
from adcs.fsw.modes import modes_from_config
from adcs.fsw.momentum import momentum_law_from_config
from adcs.sensors.gyro import gyro_from_config
from adcs.sensors.magnetometer import magnetometer_from_config
from adcs.sensors.star_tracker import star_tracker_from_config
from adcs.sensors.sun_sensors import albedo_from_config, sun_sensors_from_config
from adcs.noise import member_keys
from adcs.simulation import FlightInputs, Timing


@dataclass(frozen=True)
class BuiltScenario:
    """A scenario ready to fly: kernel inputs plus what the report needs to know."""

    inputs: FlightInputs
    design: ControllerDesign | None
    body_axes_b: dict[str, np.ndarray]
    wheel_bias_momentum_b: np.ndarray
    environment: EnvironmentTimeline | None
    seed: int  # the run seed the members' noise keys derive from (adcs.noise)
    guidance: GuidanceBuild  # the target law's parameters, the generator's schedule and firings
    observations: tuple[tuple[float, float], ...] = ()  # scheduled (start_s, duration_s)

    @property
    def n_members(self) -> int:
        return self.inputs.n_members

    @property
    def t_s(self) -> np.ndarray:
        timing = self.inputs.timing
        return np.arange(timing.n_frames + 1) * timing.frame_s


def _environment(config: EnvironmentConfig, t_s: np.ndarray) -> EnvironmentTimeline:
    """The precomputed environment, with every problem of the orbit reported at its key: the
    element set's validity window (max_days_from_epoch), IGRF-14's years, sgp4's errors and the
    lowest altitude the models hold at (adcs.environment.precompute)."""
    orbit_cfg = config.orbit
    source = ("environment", "orbit", next(k for k in ("tle", "tle_name", "elements") if getattr(orbit_cfg, k) is not None))
    when = ("environment", "orbit", "start_utc") if orbit_cfg.start_utc is not None else source
    try:
        sat = satrec_from_config(orbit_cfg)
    except ValueError as exc:
        raise FieldError(source, str(exc)) from None
    epoch, start = satrec_epoch(sat), run_start(orbit_cfg, sat)
    try:
        end = start + timedelta(seconds=float(t_s[-1]))
    except OverflowError:
        raise FieldError(when, f"the run starting {start.isoformat()} ends after the year 9999") from None
    days = max(abs((start - epoch).total_seconds()), abs((end - epoch).total_seconds())) / 86400.0
    if days > orbit_cfg.max_days_from_epoch:
        raise FieldError(
            when,
            f"the run ({start.isoformat()} to {end.isoformat()}) reaches {days:.1f} days from the element epoch "
            f"{epoch.isoformat()}; orbit.max_days_from_epoch is {orbit_cfg.max_days_from_epoch:g} (use an element "
            "set closer to the run, or raise the limit deliberately)",
        )
    if not (IGRF_VALID_FROM <= start and end <= IGRF_VALID_TO):
        raise FieldError(
            when,
            f"the run ({start.isoformat()} to {end.isoformat()}) is outside IGRF-14's validity "
            f"({IGRF_VALID_FROM.date()} to {IGRF_VALID_TO.date()})",
        )
    try:
        return precompute_environment(config, t_s)
    except ValueError as exc:
        raise FieldError(source, str(exc)) from None


def build(
    scenario: Scenario, scenario_dir: Path, *, batch_size: int = 1, seed: int | None = None, first_member: int = 0
) -> BuiltScenario:
    """Turn a validated scenario into kernel inputs for ``batch_size`` members, numbered from
    ``first_member``: identical parameters, each with its own noise key derived from the run
    seed (``seed``, else the scenario's) and its member number, so member m draws the same
    noise in any batch. Monte Carlo callers replace per-member rows (e.g. ``inputs.x0[:, 3:7]``).
    """
    seed = scenario.simulation.seed if seed is None else seed
    craft, fsw, n = scenario.spacecraft, scenario.flight_software, batch_size
    plant = plant_from_config(craft, n)
    one = RigidBodyWheels(*(a[0] for a in plant))  # the nominal member, for the designs
    bias_speed = np.array([w.bias_speed_rad_s for w in craft.wheels])
    bias_momentum_b = (one.rotor_inertia * bias_speed) @ one.wheel_axes_b

    init = scenario.initial
    speeds = bias_speed if init.wheel_speed_rad_s == "bias" else np.array(init.wheel_speed_rad_s, dtype=float)
    x0 = np.concatenate([np.array(init.rate_deg_s) * DEG, init.attitude.as_quaternion(), speeds])

    period = fsw.control_period_s
    timing = Timing(
        frame_s=float(period),
        n_frames=int(np.ceil(scenario.simulation.duration_s / period - 1e-9)),
        n_sub=int(round(period / scenario.simulation.step_s)),
    )
    t_s = np.arange(timing.n_frames + 1) * period
    controller, design = controller_from_config(fsw.controller, one, bias_momentum_b, period, scenario_dir, n,
                                                fsw.error_quaternion)
    if scenario.environment is not None:
        timeline = _environment(scenario.environment, t_s)
        disturbances = disturbance_params_from_config(scenario.environment.disturbances, one.inertia_b)
    else:
        timeline, disturbances = None, no_disturbances(one.inertia_b)
    env = environment_arrays(timeline, t_s.size)
    sensors = craft.sensors
    keys = member_keys(seed, range(first_member, first_member + n))
    guidance = target_law_from_config(fsw.target_law, scenario.targets, x0[3:7], n, member_keys=keys,
                                      duration_s=float(t_s[-1]), t_s=t_s, r_i_m=env.r_i_m, v_i_m_s=env.v_i_m_s)
    external = external_torque_from_config(scenario.external_torque, n)
    if guidance.firings.times_s.size:  # the thruster firings' jolts join the scheduled torque
        external = ExternalTorque(*add_firings(external.times, external.torque_b, guidance.firings))

    inputs = FlightInputs(
        timing=timing,
        member_keys=keys,
        x0=batched(x0, n),
        plant=plant,
        drive=drive_from_config(craft.wheels, n, timing.frame_s / timing.n_sub),
        estimator=estimator_from_config(fsw, sensors, craft.wheels, one, x0[3:7], n),
        targets=guidance.params,
        controller=controller,
        external=external,
        environment=env,
        disturbances=disturbances,
        gyro=gyro_from_config(sensors.gyro, n),
        magnetometer=magnetometer_from_config(sensors.magnetometer, n),
        star_tracker=star_tracker_from_config(sensors.star_tracker, n),
        sun_sensors=sun_sensors_from_config(sensors.sun_sensors, n),
        albedo=albedo_from_config(sensors.sun_sensors, env.r_i_m, env.sun_i, env.sun_distance_m),
        magnetorquers=magnetorquers_from_config(craft.magnetorquers, n),
        momentum_law=momentum_law_from_config(fsw.magnetorquer_law, one, bias_momentum_b, n, fsw.detumble_gain_a_m2_s_per_t),
        modes=modes_from_config(fsw.modes),
    )
    axes = {name: np.array(a) / np.linalg.norm(a) for name, a in scenario.body_axes.items()}
    return BuiltScenario(
        inputs=inputs, design=design, body_axes_b=axes, wheel_bias_momentum_b=bias_momentum_b, environment=timeline,
        seed=seed, guidance=guidance, observations=tuple((o.start_s, o.duration_s) for o in scenario.observations),
    )
