"""Scenario (validated config) -> SI parameter arrays with a leading batch axis.

This is where boundary units become SI (through adcs.config.units) and where the controller
is designed from its specs (adcs.fsw.design). Nothing here integrates anything.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adcs.attitude import quat_from_axis_angle
from adcs.config.environment_schema import disturbance_params_from_config
from adcs.config.loader import ConfigError
from adcs.config.scenario_schema import AttitudeSpec, OpenLoopSpec, PDControllerSpec, Scenario
from adcs.config.units import DEG, MILLI, RPM
from adcs.dynamics import make_rigid_body_wheels
from adcs.environment.disturbances import DisturbanceParams, no_disturbances
from adcs.environment.precompute import EnvironmentTimeline, precompute_environment
from adcs.fsw.design import PDDesign, design_pd
from adcs.simulation import CONTROLLER_OPEN_LOOP, CONTROLLER_PD, BatchInputs


@dataclass(frozen=True)
class BuiltScenario:
    """A scenario ready to fly: kernel inputs plus what the report needs to know."""

    inputs: BatchInputs
    design: PDDesign | None
    body_axes_b: dict[str, np.ndarray]
    wheel_bias_momentum_b: np.ndarray
    environment: EnvironmentTimeline | None
    disturbances: DisturbanceParams

    @property
    def n_members(self) -> int:
        return self.inputs.x0.shape[0]

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.inputs.n_frames + 1) * self.inputs.frame_s


def attitude_quaternion(spec: AttitudeSpec) -> np.ndarray:
    """[e1 e2 e3 eta] of an attitude spec (normalised)."""
    if spec.quaternion is not None:
        q = np.array(spec.quaternion, dtype=float)
        return q / np.linalg.norm(q)
    return quat_from_axis_angle(spec.axis, spec.angle_deg * DEG)


def _open_loop_table(spec: OpenLoopSpec, scenario_dir: Path, n_wheels: int):
    """(times_s (M,), torque_n_m (M, W)) from the inline rows or the CSV file."""
    if spec.wheel_torque_commands is not None:
        rows = [(r.time_s, *r.wheel_torque_mn_m) for r in spec.wheel_torque_commands]
        table = np.array(rows, dtype=float)
        return table[:, 0], table[:, 1:] * MILLI
    path = (scenario_dir / spec.csv).resolve()
    try:
        with open(path, newline="") as handle:
            lines = list(csv.reader(handle))
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read the open-loop command file: {exc.strerror}") from None
    values = []
    for number, row in enumerate(lines[1:], start=2):
        if not row:
            continue
        try:
            parsed = [float(cell) for cell in row]
        except ValueError:
            raise ConfigError(str(path), line=number, message=f"expected numbers (time_s, then {n_wheels} torques in mN m), got {row}") from None
        if len(parsed) != 1 + n_wheels:
            raise ConfigError(str(path), line=number, message=f"expected {1 + n_wheels} columns (time_s, then one torque per wheel in mN m), got {len(parsed)}")
        if values and parsed[0] <= values[-1][0]:
            raise ConfigError(str(path), line=number, message="time_s must be strictly ascending")
        values.append(parsed)
    if not values:
        raise ConfigError(str(path), "no command rows; expected a header then rows 'time_s, torque_1_mn_m, ...'")
    table = np.array(values)
    return table[:, 0], table[:, 1:] * MILLI


def build(scenario: Scenario, scenario_dir: Path, *, batch_size: int = 1) -> BuiltScenario:
    """Turn a validated scenario into kernel inputs for ``batch_size`` identical members.

    Monte Carlo callers replace per-member rows (e.g. ``inputs.x0[:, 3:7]``) afterwards.
    """
    craft = scenario.spacecraft
    wheels = craft.wheels
    n_wheels = len(wheels)
    plant = make_rigid_body_wheels(
        craft.inertia_kg_m2,
        [w.axis_b for w in wheels],
        [w.rotor_inertia_kg_m2 for w in wheels],
        [w.viscous_damping_n_m_s for w in wheels],
    )
    bias_speed = np.array([w.bias_speed_rad_s for w in wheels])
    bias_momentum_b = (plant.rotor_inertia * bias_speed) @ plant.wheel_axes_b

    init = scenario.initial
    speeds = bias_speed if init.wheel_speed_rad_s == "bias" else np.array(init.wheel_speed_rad_s, dtype=float)
    x0 = np.concatenate([np.array(init.rate_deg_s) * DEG, attitude_quaternion(init.attitude), speeds])

    period = scenario.flight_software.control_period_s
    n_sub = int(round(period / scenario.simulation.step_s))
    n_frames = int(np.ceil(scenario.simulation.duration_s / period - 1e-9))

    controller = scenario.flight_software.controller
    design = None
    kd = kp = np.zeros(3)
    command_times, command_torque = np.array([0.0]), np.zeros((1, n_wheels))
    if isinstance(controller, PDControllerSpec):
        design = design_pd(
            plant.inertia_b,
            settling_time_s=controller.settling_time_s,
            overshoot_pct=controller.overshoot_pct,
            period_s=period,
            axis_spread=controller.axis_spread,
            wheel_bias_momentum_b=bias_momentum_b,
        )
        kd, kp = design.kd_n_m_s, design.kp_n_m
        kind = CONTROLLER_PD
    else:
        command_times, command_torque = _open_loop_table(controller, scenario_dir, n_wheels)
        kind = CONTROLLER_OPEN_LOOP
    # body torque u_b -> wheel motor torques: the body feels -A tau, so tau = -pinv(A) u_b
    wheel_from_body = -np.linalg.pinv(plant.wheel_axes_b.T)

    if scenario.targets:
        target_times = np.array([t.time_s for t in scenario.targets])
        target_q = np.array([attitude_quaternion(t.attitude) for t in scenario.targets])
    else:
        target_times, target_q = np.array([np.inf]), x0[None, 3:7].copy()
    if scenario.external_torque:
        ext_times = np.array([r.time_s for r in scenario.external_torque])
        ext_torque = np.array([r.torque_mn_m for r in scenario.external_torque]) * MILLI
    else:
        ext_times, ext_torque = np.array([0.0]), np.zeros((1, 3))

    def batch(a):
        """A writable (N, ...) copy: callers replace member rows, and numba compiles read-only
        arrays as a separate type."""
        a = np.asarray(a, dtype=float)
        return np.array(np.broadcast_to(a, (batch_size,) + a.shape))

    t_s = np.arange(n_frames + 1) * period
    if scenario.environment is not None:
        environment = precompute_environment(scenario.environment, t_s)
        disturbances = disturbance_params_from_config(scenario.environment.disturbances, plant.inertia_b)
        env = [environment.r_i_m, environment.v_i_m_s, environment.b_i_t, environment.sun_i,
               environment.sun_distance_m, environment.sunlit_fraction, environment.rho_kg_m3]
    else:
        environment, disturbances = None, no_disturbances(plant.inertia_b)
        env = [np.zeros((t_s.size, 3))] * 4 + [np.zeros(t_s.size)] * 3
    # writable copies: numba types read-only arrays separately (it would compile the kernel twice)
    env = [np.array(a, dtype=float, order="C") for a in env]

    inputs = BatchInputs(
        x0=batch(x0),
        inertia_b=batch(plant.inertia_b),
        inertia_s_inv_b=batch(plant.inertia_s_inv_b),
        wheel_axes_b=batch(plant.wheel_axes_b),
        rotor_inertia=batch(plant.rotor_inertia),
        viscous_damping=batch(plant.viscous_damping),
        max_torque=batch([w.max_torque_mn_m * MILLI for w in wheels]),
        max_speed=batch([w.max_speed_rpm * RPM for w in wheels]),
        friction_compensation=batch([1.0 if w.friction_compensation else 0.0 for w in wheels]),
        kd=batch(kd),
        kp=batch(kp),
        wheel_from_body=batch(wheel_from_body),
        target_times=np.ascontiguousarray(target_times, dtype=float),
        target_q_ti=batch(target_q),
        command_times=np.ascontiguousarray(command_times, dtype=float),
        command_torque=batch(command_torque),
        ext_torque_times=np.ascontiguousarray(ext_times, dtype=float),
        ext_torque_b=batch(ext_torque),
        env_on=environment is not None,
        env_r_i_m=env[0],
        env_v_i_m_s=env[1],
        env_b_i_t=env[2],
        env_sun_i=env[3],
        env_sun_distance_m=env[4],
        env_sunlit_fraction=env[5],
        env_rho_kg_m3=env[6],
        controller=kind,
        frame_s=float(period),
        n_frames=n_frames,
        n_sub=n_sub,
    )
    axes = {name: np.array(a) / np.linalg.norm(a) for name, a in scenario.body_axes.items()}
    return BuiltScenario(
        inputs=inputs, design=design, body_axes_b=axes, wheel_bias_momentum_b=bias_momentum_b, environment=environment,
        disturbances=disturbances,
    )
