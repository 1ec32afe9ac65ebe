"""Scenario (validated config) -> SI parameter arrays with a leading batch axis.

This is where boundary units become SI (through adcs.config.units), where the controller
is designed from its specs (adcs.fsw.design), where input files are read and the environment
is precomputed. Nothing here integrates the attitude. Every problem found here is an input
problem: a FieldError naming the scenario key it is about (or a ConfigError at a line of a
file the scenario names), never an internal error.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

import numpy as np

from adcs.attitude import quat_from_axis_angle
from adcs.config.environment_schema import EnvironmentConfig, disturbance_params_from_config
from adcs.config.loader import ConfigError, FieldError
from adcs.config.scenario_schema import AttitudeSpec, OpenLoopSpec, PDControllerSpec, Scenario
from adcs.config.units import DEG, MILLI, RPM
from adcs.dynamics import make_rigid_body_wheels
from adcs.environment.disturbances import DisturbanceParams, no_disturbances
from adcs.environment.magfield import IGRF_VALID_FROM, IGRF_VALID_TO
from adcs.environment.orbit import satrec_epoch
from adcs.environment.precompute import EnvironmentTimeline, precompute_environment, run_start, satrec_from_config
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


_CSV_KEY = ("flight_software", "controller", "csv")


def _open_loop_table(spec: OpenLoopSpec, scenario_dir: Path, n_wheels: int):
    """(times_s (M,), torque_n_m (M, W)) from the inline rows or the CSV file.

    A file that cannot be read is a FieldError at the scenario's ``csv`` key; a bad row is a
    ConfigError at its line of the CSV, naming the column (its header) as the field.
    """
    if spec.wheel_torque_commands is not None:
        rows = [(r.time_s, *r.wheel_torque_mn_m) for r in spec.wheel_torque_commands]
        table = np.array(rows, dtype=float)
        return table[:, 0], table[:, 1:] * MILLI
    path = (scenario_dir / spec.csv).resolve()
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            lines = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise FieldError(_CSV_KEY, f"cannot read the open-loop command file {path}: {getattr(exc, 'strerror', None) or exc}") from None
    header = lines[0] if lines else []
    expected = f"time_s, then {n_wheels} torques in mN m (one per wheel)"
    values = []
    for number, row in enumerate(lines[1:], start=2):
        if not row:
            continue

        def bad(message, cell=None):
            """The problem at this row: at a cell (named by its header), or of the row as a whole."""
            if cell is None:
                return ConfigError(str(path), message, line=number, column=1, field="<row>")
            column = 1 + sum(len(c) + 1 for c in row[:cell])
            name = header[cell].strip() if cell < len(header) and header[cell].strip() else f"column[{cell + 1}]"
            return ConfigError(str(path), message, line=number, column=column, field=name.replace(" ", "_"))

        if len(row) != 1 + n_wheels:
            raise bad(f"expected {1 + n_wheels} columns ({expected}), got {len(row)}")
        parsed = []
        for cell, text in enumerate(row):
            try:
                value = float(text)
            except ValueError:
                raise bad(f"expected a number ({expected}), got {text.strip()!r}", cell) from None
            if not np.isfinite(value):
                raise bad(f"expected a finite number, got {text.strip()!r}", cell)
            parsed.append(value)
        if parsed[0] < 0 or (values and parsed[0] <= values[-1][0]):
            after = f" after {values[-1][0]:g}" if values else ""
            raise bad(f"time_s must be >= 0 and strictly ascending, got {parsed[0]:g}{after}", 0)
        values.append(parsed)
    if not values:
        raise FieldError(_CSV_KEY, f"{path} has no command rows; expected a header, then rows of {expected}")
    table = np.array(values)
    return table[:, 0], table[:, 1:] * MILLI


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
        try:
            design = design_pd(
                plant.inertia_b,
                settling_time_s=controller.settling_time_s,
                overshoot_pct=controller.overshoot_pct,
                period_s=period,
                axis_spread=controller.axis_spread,
                wheel_bias_momentum_b=bias_momentum_b,
            )
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise FieldError(("flight_software", "controller"), f"cannot design the PD controller for this spacecraft: {exc}") from None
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
        environment = _environment(scenario.environment, t_s)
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
