"""Front door of the simulator: fly a scenario and return its recorded signals."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

import adcs
from adcs.core.attitude import error_quaternion, principal_angle, quat_to_matrix, rotation_vector
from adcs.core.loader import load_yaml
from adcs.core.signals import Channel, Event, Signals, pointing_error, target_change_events
from adcs.fly.build import BuiltScenario, build
from adcs.fly.simulation import fly
from adcs.fsw.guidance import LAW_THRUST_MODIFIED, LAW_THRUST_ORIGINAL
from adcs.fsw.modes import MODE_ACTIVE, MODE_NAMES
from adcs.fsw.thrust_guidance import thrust_in_force
from adcs.scenario.calibration_files import validate_with_calibrations
from adcs.scenario.schema import Scenario
from adcs.stages import STAGES, FlightRecord, Table, allocate_record

#: rows of EnvironmentRecord.disturbance_torque_b (adcs.environment.disturbances)
DISTURBANCE_NAMES = ("gravity_gradient", "aero", "srp", "magnetic")


def load_scenario(path: Path) -> Scenario:
    """Validate a scenario YAML with the calibration fragments it takes in (raises
    adcs.core.loader.ConfigError naming file:line; adcs.scenario.calibration_files)."""
    data, marks = load_yaml(path)
    return validate_with_calibrations(Scenario, data, marks, Path(path))[0]


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def stage_channels(record: FlightRecord, stages: Table = STAGES) -> dict[str, Channel]:
    """Every active stage's recorded arrays as named channels, with the metadata of their specs
    (adcs.core.channels); inactive stages (no orbit, sensors not fitted) recorded no samples. The
    environment's disturbance rows become one channel per torque. ``stages``: the record's table."""
    channels = {}
    for name, stage in stages.items():
        arrays = getattr(record, name)
        if arrays[0].shape[1] == 0:
            continue
        for spec, values in zip(stage.channels, arrays):
            if spec.name == "disturbance_torque_b":
                for row, torque in enumerate(DISTURBANCE_NAMES):
                    channels[f"torque_{torque}_b"] = Channel(values[:, :, row], spec.unit, spec.frame, f"{torque.replace('_', ' ')} torque")
            else:
                channels[spec.name] = Channel(values, spec.unit, spec.frame, spec.description)
    return channels


def onboard_channels(ephemeris, n: int) -> dict[str, Channel]:
    """The flight software's on-board orbit, field and sun (adcs.fsw.ephemeris), first ``n``
    samples, shared by every member (N = 1)."""
    return {
        "r_i_onboard": Channel(ephemeris.r_i_m[None, :n], "m", "inertial (TEME)", "on-board orbit position (aged SGP4 element set)"),
        "b_i_onboard": Channel(ephemeris.b_i_t[None, :n], "T", "inertial (TEME)", "on-board geomagnetic field model"),
        "sun_i_onboard": Channel(ephemeris.sun_i[None, :n], "1", "inertial (TEME)", "on-board sun unit vector (almanac)"),
    }


def mode_events(t_end: float, modes) -> list[Event]:
    """A ``mode_<name>`` event at each switch of the mode schedule inside the run (adcs.fsw.modes)
    ending at ``t_end``; the first row counts as a switch unless it sets the mode in force
    before it (active) at t = 0."""
    events, previous = [], MODE_ACTIVE
    for time_s, code in zip(modes.times, modes.modes):
        if 0.0 <= time_s <= t_end and int(code) != previous:
            events.append(Event(f"mode_{MODE_NAMES[int(code)]}", float(time_s)))
        previous = int(code)
    return events


def record_channels(built: BuiltScenario, record: FlightRecord, timeline, t_s: np.ndarray, ephemeris=None) -> dict[str, Channel]:
    """Every channel of a record whose samples are at ``t_s`` (the run's grid, or the rows of
    one segment of it, adcs.fly.stream): the stages' arrays named, the derived error signals, and
    the environment's channels from ``timeline`` (the same samples; None without an orbit) with
    the flight software's on-board ephemeris of those samples (``ephemeris``, adcs.fsw.ephemeris;
    default the built inputs').
    Each sample's values depend on that sample alone, so a segment's channels are the rows of
    the whole run's."""
    inp, truth = built.inputs, record.truth
    # h_b = I_b omega_b + sum_i J_i Omega_i a_i (adcs.dynamics)
    h_b = np.einsum("nij,ntj->nti", inp.plant.inertia_b, truth.omega_b) + np.einsum(
        "nw,ntw,nwi->nti", inp.plant.rotor_inertia, truth.wheel_speed, inp.plant.wheel_axes_b
    )
    h_i = np.einsum("ntji,ntj->nti", quat_to_matrix(truth.q_bi), h_b)
    env = timeline
    ch = stage_channels(record)
    # the true error: the true attitude against the target (the controller's own view, from its
    # estimate, is the recorded q_bt; they differ by the determination error)
    q_bt = error_quaternion(truth.q_bi, record.target.q_ti)
    ch |= {
        "attitude_error": Channel(principal_angle(q_bt), "rad", "-", "principal angle of the true attitude against the target, q_bi (x) q_ti^-1"),
        "attitude_error_b": Channel(rotation_vector(q_bt), "rad", "body", "rotation vector of the true attitude against the target (axis x angle)"),
        "h_i": Channel(h_i, "N m s", "inertial", "total angular momentum (body + wheels)"),
    }
    if env is not None:
        shared = lambda a: a[None]  # environment channels are shared by every member: N = 1
        ch |= {
            "r_i": Channel(shared(env.r_i_m), "m", "inertial (TEME)", "orbit position"),
            "v_i": Channel(shared(env.v_i_m_s), "m/s", "inertial (TEME)", "orbit velocity"),
            "b_i": Channel(shared(env.b_i_t), "T", "inertial (TEME)", "geomagnetic field (IGRF-14)"),
            "sun_i": Channel(shared(env.sun_i), "1", "inertial (TEME)", "unit vector Earth -> sun"),
            "sunlit_fraction": Channel(shared(env.sunlit_fraction), "1", "-", "1 full sun, 0 umbra"),
            "density": Channel(shared(env.rho_kg_m3), "kg/m^3", "-", "atmospheric density"),
            "latitude": Channel(shared(np.deg2rad(env.lat_deg)), "rad", "WGS-84", "geodetic latitude"),
            "longitude": Channel(shared(np.deg2rad(env.lon_deg)), "rad", "WGS-84", "east longitude"),
            "altitude": Channel(shared(env.alt_m), "m", "WGS-84", "height above the ellipsoid"),
        }
        ch |= onboard_channels(built.inputs.ephemeris if ephemeris is None else ephemeris, env.t_s.size)
    for name, axis in built.body_axes_b.items():
        ch[f"pointing_error_{name}"] = Channel(
            pointing_error(q_bt, axis), "rad", "-", f"angle between body axis {name} {axis.tolist()} and its target (true attitude)"
        )
    if inp.targets.law in (LAW_THRUST_ORIGINAL, LAW_THRUST_MODIFIED):
        ch["thrust_cmd_i"] = Channel(thrust_in_force(t_s, inp.targets.times, inp.targets.thrust_i), "1", "inertial (TEME)",
                                     "commanded thrust direction in force (NaN before the first); the thruster axis is body +X")
    return ch


def run_events(built: BuiltScenario, t_end: float, eclipse_windows) -> list[Event]:
    """The events of a run ending at ``t_end``, in time order: they come from the schedules
    (targets, firings, modes, observations), not from the flight, and from the eclipse windows
    [(start_s, end_s), ...] of its environment (adcs.environment.shadow.eclipse_windows)."""
    inp = built.inputs
    thrust = built.guidance.thrust
    kinds = None if thrust is None else ["target_change" if kind == 0 else "target_adjustment" for kind in thrust.row_kind]
    # one set of target events when every member has the same targets, else each member's own
    q_ti, q0 = inp.targets.q_ti, inp.x0[:, 3:7]
    shared_targets = bool(np.all(q_ti == q_ti[:1]) and np.all(q0 == q0[:1]))
    end = np.array([t_end])  # target_change_events reads only the run's last sample time
    events = []
    for b in range(1 if shared_targets else q_ti.shape[0]):
        events += target_change_events(end, inp.targets.times, q_ti[b], q0[b], built.body_axes_b, kinds,
                                       None if shared_targets else b)
    firings = built.guidance.firings
    events += [Event("thruster_firing", float(t)) for t in firings.times_s if 0.0 <= t <= t_end]
    events += mode_events(t_end, inp.modes)
    for start, duration in built.observations:
        events += [Event(kind, float(t)) for kind, t in (("observation_start", start), ("observation_end", start + duration))
                   if t <= t_end]
    for start, stop in eclipse_windows:
        events += [Event("eclipse_entry", float(start)), Event("eclipse_exit", float(stop))]
    events.sort(key=lambda e: e.time_s)
    return events


def record_to_signals(built: BuiltScenario, record: FlightRecord, provenance: dict) -> Signals:
    """Name the stages' arrays, add the derived error signals and the events."""
    t_s, env = built.t_s, built.environment
    windows = [] if env is None else env.eclipse_windows()
    return Signals(t_s=t_s, channels=record_channels(built, record, env, t_s), events=run_events(built, float(t_s[-1]), windows),
                   provenance=provenance)


def preview_signals(built: BuiltScenario) -> Signals:
    """The signals a flight of ``built`` will record, without flying: every channel (one sample
    each, zero) with its unit, and every event (they come from the schedules, not the flight).
    What requirements are checked against before anything flies."""
    inp = built.inputs
    record = allocate_record(inp.n_members, 1, inp.n_wheels, inp.active_stages())
    record.truth.q_bi[..., 3] = record.target.q_ti[..., 3] = record.control.q_bt[..., 3] = 1.0  # unit quaternions
    return record_to_signals(built, record, {})


def run_scenario(
    scenario: Scenario, scenario_path: Path, *, seed: int | None = None, built: BuiltScenario | None = None
) -> tuple[BuiltScenario, Signals]:
    """Fly one scenario (a batch of one), building it first unless ``built`` (its build, done
    in a validation pass with the same seed) is given; ``seed`` overrides the scenario's."""
    scenario_path = Path(scenario_path)
    built = build(scenario, scenario_path.parent, seed=seed) if built is None else built
    provenance = {
        "scenario": str(scenario_path),
        "scenario_sha256": file_sha256(scenario_path),
        "seed": built.seed,
        "version": adcs.__version__,
    }
    return built, record_to_signals(built, fly(built.inputs), provenance)
