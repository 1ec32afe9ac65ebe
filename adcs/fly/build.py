"""Scenario (validated config) -> the models' parameter tuples with a leading batch axis.

Each model turns its own validated section into SI arrays (its ``from_config``): the plant
(adcs.dynamics), the wheel drive (adcs.actuators.reaction_wheel), the estimator, target
schedule and controller (adcs.fsw), the external torque and the environment
(adcs.environment). Here boundary units become SI (through adcs.core.units), the controller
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
from threadpoolctl import threadpool_limits

from adcs.actuators.magnetorquer import magnetorquers_from_config
from adcs.actuators.reaction_wheel import drive_from_config
from adcs.core import derived_cache
from adcs.core.batching import batched, per_member_leaves, stack_members, take_members
from adcs.core.loader import FieldError
from adcs.core.noise import member_keys
from adcs.core.units import DEG
from adcs.dynamics import RigidBodyWheels, plant_from_config
from adcs.environment.config import EnvironmentConfig, disturbance_params_from_config
from adcs.environment.disturbances import no_disturbances
from adcs.environment.magfield import IGRF_VALID_FROM, IGRF_VALID_TO
from adcs.environment.orbit import satrec_epoch
from adcs.environment.precompute import (
    EnvironmentTimeline,
    check_altitude,
    precompute_environment,
    run_start,
    satrec_from_config,
)
from adcs.environment.stage import ExternalTorque, environment_arrays, external_torque_from_config
from adcs.fly.segments import first_segment_rows, onboard_ephemeris_rows
from adcs.fly.simulation import FlightInputs, Timing
from adcs.fsw.control import controller_from_config
from adcs.fsw.design import ControllerDesign
from adcs.fsw.ephemeris import OnboardEphemeris
from adcs.fsw.estimator import estimator_from_config
from adcs.fsw.guidance import GuidanceBuild, target_law_from_config
from adcs.fsw.measurement import (
    gyro_calibration_from_config,
    magnetometer_calibration_from_config,
    sun_calibration_from_config,
)
from adcs.fsw.modes import modes_from_config
from adcs.fsw.momentum import momentum_law_from_config
from adcs.fsw.thrust_guidance import add_firings
from adcs.scenario.schema import Scenario
from adcs.sensors.sun_sensors import FACE_SENSOR_AXES_B, albedo_from_config
from adcs.stages import sensor_stages


@dataclass(frozen=True)
class BuiltScenario:
    """A scenario ready to fly: kernel inputs plus what the report needs to know."""

    inputs: FlightInputs
    design: ControllerDesign | None
    body_axes_b: dict[str, np.ndarray]
    wheel_bias_momentum_b: np.ndarray
    environment: EnvironmentTimeline | None
    seed: int  # the run seed the members' noise keys derive from (adcs.core.noise)
    guidance: GuidanceBuild  # the target law's parameters, the generator's schedule and firings
    observations: tuple[tuple[float, float], ...] = ()  # scheduled (start_s, duration_s)

    @property
    def n_members(self) -> int:
        return self.inputs.n_members

    @property
    def t_s(self) -> np.ndarray:
        timing = self.inputs.timing
        return np.arange(timing.n_frames + 1) * timing.frame_s


def _environment(config: EnvironmentConfig, t_s: np.ndarray, rows: int) -> EnvironmentTimeline:
    """The precomputed environment of the first ``rows`` samples of the run's grid t_s (all of
    them unless streamed, adcs.fly.segments), with every problem of the orbit over the whole run
    reported at its key: the element set's validity window (max_days_from_epoch), IGRF-14's
    years, sgp4's errors and the lowest altitude the models hold at (adcs.environment.precompute)."""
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
        if rows < t_s.size:
            check_altitude(orbit_cfg, float(t_s[-1]))
        return precompute_environment(config, t_s[:rows], field_t_s=0.5 * float(t_s[-1]))
    except ValueError as exc:
        raise FieldError(source, str(exc)) from None


_ENVIRONMENTS: dict = {}  # the last precomputed environment of this process (campaign chunks share it)


def _shared_environment(scenario: Scenario, t_s: np.ndarray, rows: int):
    """(timeline, arrays, albedo cells, on-board ephemeris) of the scenario's orbit on the first
    ``rows`` samples of ``t_s`` (all but for a streamed run: its first segment's); computed once
    per process for the same environment, albedo and ephemeris settings and time grid (the
    chunks and members of a campaign fly one environment)."""
    sun = scenario.spacecraft.sensors.sun_sensors
    key = (None if scenario.environment is None else scenario.environment.model_dump_json(),
           None if sun is None else sun.albedo.model_dump_json(), scenario.flight_software.ephemeris.model_dump_json(),
           t_s.size, float(t_s[-1]), rows)
    if key not in _ENVIRONMENTS:
        timeline = None if scenario.environment is None else _environment(scenario.environment, t_s, rows)
        env = environment_arrays(timeline, rows)
        albedo = albedo_from_config(sun, env.r_i_m, env.sun_i, env.sun_distance_m)
        ephemeris = onboard_ephemeris_rows(scenario, t_s[:rows], float(t_s[-1]))
        _ENVIRONMENTS.clear()  # one kept: memory stays that of one run's environment
        _ENVIRONMENTS[key] = (timeline, env, albedo, ephemeris)
    return _ENVIRONMENTS[key]


@dataclass(frozen=True)
class _Shared:
    """What every member of a batch shares: the time grid, the environment, the mode schedule,
    and the nominal spacecraft the flight software is designed on."""

    timing: Timing
    t_s: np.ndarray
    rows: int  # environment rows precomputed (a streamed run: its first segment's; adcs.fly.segments)
    one: RigidBodyWheels  # the nominal plant, for the designs
    wheels: list  # the nominal wheels (WheelSpec): the flight software's model of their torque loops
    q_initial: np.ndarray  # the nominal initial attitude: where the filter's first estimate starts from
    sensors: object  # the nominal sensors (SensorsSpec): their beliefs and design geometry, the flight software's conversions
    bias_momentum_b: np.ndarray
    timeline: EnvironmentTimeline | None
    env: object
    albedo: object
    ephemeris: OnboardEphemeris  # the flight software's own orbit, field and sun (adcs.fsw.ephemeris)
    disturbances: object


def _shared(scenario: Scenario) -> _Shared:
    craft, fsw = scenario.spacecraft, scenario.flight_software
    plant = plant_from_config(craft, 1)
    one = RigidBodyWheels(*(a[0] for a in plant))
    bias_speed = np.array([w.bias_speed_rad_s for w in craft.wheels])
    period = fsw.control_period_s
    timing = Timing(
        frame_s=float(period),
        n_frames=int(np.ceil(scenario.simulation.duration_s / period - 1e-9)),
        n_sub=int(round(period / scenario.simulation.step_s)),
    )
    t_s = np.arange(timing.n_frames + 1) * period
    rows = t_s.size if scenario.simulation.stream is None else first_segment_rows(timing, scenario.simulation.stream)
    timeline, env, albedo, ephemeris = _shared_environment(scenario, t_s, rows)
    disturbances = (no_disturbances(one.inertia_b) if scenario.environment is None
                    else disturbance_params_from_config(scenario.environment.disturbances, one.inertia_b))
    return _Shared(timing, t_s, rows, one, craft.wheels, scenario.initial.attitude.as_quaternion(), craft.sensors,
                   (one.rotor_inertia * bias_speed) @ one.wheel_axes_b, timeline, env, albedo, ephemeris, disturbances)


def _guidance_inputs(scenario: Scenario):
    return scenario.flight_software.target_law, scenario.targets, scenario.initial.attitude


def _member_inputs(scenario: Scenario, ctx: _Shared, scenario_dir: Path, keys: np.ndarray,
                   guidance: GuidanceBuild | None = None) -> tuple[FlightInputs, GuidanceBuild, ControllerDesign | None]:
    """The kernel inputs of ``scenario`` for the members with noise ``keys``, on the shared
    context ``ctx`` (``guidance``: these members' rows of the target law, when already built)."""
    craft, fsw, n = scenario.spacecraft, scenario.flight_software, keys.size
    init = scenario.initial
    bias_speed = np.array([w.bias_speed_rad_s for w in craft.wheels])
    speeds = bias_speed if init.wheel_speed_rad_s == "bias" else np.array(init.wheel_speed_rad_s, dtype=float)
    x0 = np.concatenate([np.array(init.rate_deg_s) * DEG, init.attitude.as_quaternion(), speeds])
    one, env, timing = ctx.one, ctx.env, ctx.timing
    controller, design = controller_from_config(fsw.controller, one, ctx.bias_momentum_b, timing.frame_s, scenario_dir, n,
                                                fsw.error_quaternion)
    sensors = craft.sensors
    if guidance is None:
        guidance = target_law_from_config(fsw.target_law, scenario.targets, ctx.q_initial, n, member_keys=keys,
                                          duration_s=float(ctx.t_s[-1]), t_s=ctx.t_s[:ctx.rows], r_i_m=env.r_i_m, v_i_m_s=env.v_i_m_s)
    external = external_torque_from_config(scenario.external_torque, n)
    if guidance.firings.times_s.size:  # the thruster firings' jolts join the scheduled torque
        external = ExternalTorque(*add_firings(external.times, external.torque_b, guidance.firings))
    inputs = FlightInputs(
        timing=timing,
        member_keys=keys,
        x0=batched(x0, n),
        plant=plant_from_config(craft, n),
        drive=drive_from_config(craft.wheels, n, timing.frame_s / timing.n_sub),
        estimator=estimator_from_config(fsw, sensors, ctx.wheels, one, ctx.q_initial, n),  # beliefs from the nominal, never a member's truth
        targets=guidance.params,
        controller=controller,
        external=external,
        environment=env,
        disturbances=ctx.disturbances,
        albedo=ctx.albedo,
        magnetorquers=magnetorquers_from_config(craft.magnetorquers, n),
        momentum_law=momentum_law_from_config(fsw.magnetorquer_law, one, ctx.bias_momentum_b, n, fsw.detumble_gain_a_m2_s_per_t),
        modes=modes_from_config(fsw.modes),
        gyro_calibration=gyro_calibration_from_config(ctx.sensors.gyro, n),  # beliefs and design, from the nominal
        magnetometer_calibration=magnetometer_calibration_from_config(ctx.sensors.magnetometer, n),
        sun_calibration=sun_calibration_from_config(ctx.sensors.sun_sensors, FACE_SENSOR_AXES_B, n),
        ephemeris=ctx.ephemeris,
        **{name: stage.sensor.from_config(getattr(sensors, name), n) for name, stage in sensor_stages().items()},
    )
    return inputs, guidance, design


def build(
    scenario: Scenario, scenario_dir: Path, *, batch_size: int = 1, seed: int | None = None, first_member: int = 0,
    members: list[Scenario] | None = None, member_ids: list[int] | None = None,
) -> BuiltScenario:
    """Turn a validated scenario into kernel inputs for ``batch_size`` members, numbered from
    ``first_member``, each with its own noise key derived from the run seed (``seed``, else the
    scenario's) and its member number, so member m draws the same noise in any batch.

    ``members``: each member's own (dispersed, adcs.scenario.dispersions) scenario. ``scenario``
    is then the nominal one: the batch shares its time grid, environment and mode schedule,
    and the flight software is designed on its spacecraft (a controller is designed once, on
    the nominal inertia, and flies every member's); every member's own parameters take its
    rows. Member m's rows equal its build alone (``members=[its scenario]``, batch of one).
    A streamed scenario (``simulation.stream``) gets the environment and albedo of its first
    segment only; adcs.fly.segments precomputes each segment's own.
    ``member_ids``: the members' numbers, for their noise keys, when not first_member, first_member + 1, ...
    (falsification flies every candidate with one member's noise).
    """
    ids = list(range(first_member, first_member + batch_size)) if member_ids is None else list(member_ids)
    if len(ids) != batch_size:
        raise ValueError(f"{len(ids)} member numbers for a batch of {batch_size}")
    with threadpool_limits(1, user_api="blas"):
        return _build(scenario, scenario_dir, batch_size, scenario.simulation.seed if seed is None else seed, ids, members)


def _build(scenario, scenario_dir, n, seed, ids, members) -> BuiltScenario:
    # (with BLAS on one thread: OpenBLAS threads on the set-up's 4x4 and 9x9 matrices cost
    # milliseconds a call on a busy machine, measured 12 ms per expm against 14 us)
    ctx = _shared(scenario)
    keys = member_keys(seed, ids)
    if members is not None and len(members) != n:
        raise ValueError(f"{len(members)} member scenarios for a batch of {n}")
    if members is not None and n == 1:
        with derived_cache.lookup_only():
            inputs, guidance, design = _member_inputs(members[0], ctx, scenario_dir, keys)
    else:
        inputs, guidance, design = _member_inputs(scenario, ctx, scenario_dir, keys)
    if members is not None and n > 1:
        inputs, guidance = _with_member_rows(scenario, members, ctx, scenario_dir, keys, inputs, guidance)
    axes = {name: np.array(a) / np.linalg.norm(a) for name, a in scenario.body_axes.items()}
    return BuiltScenario(
        inputs=inputs, design=design, body_axes_b=axes, wheel_bias_momentum_b=ctx.bias_momentum_b,
        environment=ctx.timeline, seed=seed, guidance=guidance,
        observations=tuple((o.start_s, o.duration_s) for o in scenario.observations),
    )


def _with_member_rows(nominal, members, ctx, scenario_dir, keys, inputs, guidance):
    """The nominal batch's inputs with every member's rows from its own scenario
    (adcs.core.batching.stack_members); the target law is rebuilt only for members whose target
    law, targets or initial attitude differ from the nominal."""
    with derived_cache.lookup_only():  # the chunk's first member's draws: not a nominal set-up to keep
        one_inputs, one_guidance, _ = _member_inputs(nominal, ctx, scenario_dir, keys[:1])
    mask = per_member_leaves(inputs, one_inputs, keys.size)
    guidance_mask = per_member_leaves(guidance, one_guidance, keys.size)
    differ = [k for k, member in enumerate(members) if _guidance_inputs(member) != _guidance_inputs(nominal)]
    together = _generated_together(nominal, [members[k] for k in differ], ctx, keys[differ]) if differ else None
    position = {k: j for j, k in enumerate(differ)}  # member -> its row of ``together``
    singles, guidances = [], []
    with derived_cache.lookup_only():  # a member's own set-up (a dispersed wheel, design) is not kept
        for k, member in enumerate(members):
            if k not in position:
                own = take_members(guidance, guidance_mask, k, k + 1)
            else:
                own = None if together is None else take_members(together, guidance_mask, position[k], position[k] + 1)
            single, single_guidance, _ = _member_inputs(member, ctx, scenario_dir, keys[k:k + 1], own)
            singles.append(single)
            guidances.append(single_guidance)

    def shared_changed(k, where):
        raise FieldError(("dispersions",), f"member {k}'s draws change {where}, which the members of a batch share "
                                           "(the time grid, the environment, schedules' times): it cannot be dispersed")

    return (stack_members(inputs, singles, mask, shared_changed),
            stack_members(guidance, guidances, guidance_mask, shared_changed))


def _generated_together(nominal: Scenario, members: list[Scenario], ctx: _Shared, keys: np.ndarray) -> GuidanceBuild | None:
    """The target law of members whose own differs from the nominal only in its thrust
    generator's per-member settings (shift sizes, firing torque), generated in one vectorised
    call (adcs.fsw.guidance member_laws); None when they differ otherwise (each is then built alone)."""
    law = nominal.flight_software.target_law
    if len(members) < 2 or getattr(law, "type", None) != "thrust_vector" or not hasattr(law.generator, "settings"):
        return None
    laws = [m.flight_software.target_law for m in members]
    same_rest = all(m.targets == nominal.targets and m.initial.attitude == nominal.initial.attitude and
                    hasattr(own.generator, "settings") and own.model_dump(exclude={"generator"}) == law.model_dump(exclude={"generator"})
                    for m, own in zip(members, laws))
    if not same_rest:
        return None
    try:
        return target_law_from_config(law, nominal.targets, nominal.initial.attitude.as_quaternion(), keys.size, member_keys=keys,
                                      duration_s=float(ctx.t_s[-1]), t_s=ctx.t_s[:ctx.rows], r_i_m=ctx.env.r_i_m, v_i_m_s=ctx.env.v_i_m_s,
                                      member_laws=laws)
    except ValueError:  # generators that differ in more than those settings
        return None


def dispersion_reach(nominal: Scenario, probe: Scenario, scenario_dir: Path) -> tuple[list[str], list[str]]:
    """What a dispersed parameter reaches: the (per-member, shared) kernel input fields that
    differ between a build of ``probe`` (the nominal with that parameter moved) and of the
    nominal, for one member. Per-member fields are what a dispersion may change; a shared one
    (the time grid, the environment, schedules' times) cannot vary within a batch; none at all
    means the simulator never reads the parameter (its model is not fitted or not enabled)."""
    with derived_cache.lookup_only():
        ctx_probe = _shared(probe)
    ctx = _shared(nominal)
    shared = [name for name in ("timing", "t_s", "env", "albedo") if not _same_tree(getattr(ctx, name), getattr(ctx_probe, name))]
    # the disturbance model is the batch's, but for the inertia: each member's own (simulation._member_models)
    if not _same_tree(ctx.disturbances._replace(inertia_b_kg_m2=None), ctx_probe.disturbances._replace(inertia_b_kg_m2=None)):
        shared.append("disturbances")
    keys = member_keys(0, [0])
    one, one_guidance, _ = _member_inputs(nominal, ctx, scenario_dir, keys)
    with derived_cache.lookup_only():
        moved, moved_guidance, _ = _member_inputs(probe, ctx, scenario_dir, keys)
    two, two_guidance, _ = _member_inputs(nominal, ctx, scenario_dir, member_keys(0, [0, 1]))
    per_member = []
    for a, b, mask, prefix in ((one, moved, per_member_leaves(two, one, 2), ""),
                               (one_guidance, moved_guidance, per_member_leaves(two_guidance, one_guidance, 2), "guidance.")):
        for where, flag, x, y in _leaf_pairs(a, b, mask):
            if not _same_tree(x, y):
                (per_member if flag else shared).append(prefix + where)
    return per_member, shared


def _leaf_pairs(a, b, mask, where=""):
    if isinstance(a, tuple) and hasattr(a, "_fields"):
        for name, x, y, m in zip(a._fields, a, b, mask):
            yield from _leaf_pairs(x, y, m, f"{where}.{name}" if where else name)
    else:
        yield where, mask, a, b


def _same_tree(a, b) -> bool:
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same_tree(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and bool(np.array_equal(a, b, equal_nan=True))
    return a == b
