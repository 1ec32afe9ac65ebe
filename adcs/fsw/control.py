"""Control stage of the flight software: error quaternion -> body torque demand -> wheel commands.

Discrete PD (CanX-4&5; reference section 7), from the flight software's belief (adcs.fsw.estimator):

    q_bt = q_bi_est (x) q_ti^-1  (eta >= 0),   u_b = -(Kd omega_b_est + Kp e_bt),
    tau_cmd = W u_b,   W = -pinv(A)   (A: wheel axes as columns; the body feels -A tau)

with Kd, Kp per axis from the pole-placement design (adcs.fsw.design), or an open-loop schedule
of wheel torque commands instead of the controller (dynamics checks, replays), for which the
recorded demand is the torque the body feels, u_b = -A tau_cmd. Commands are held over the frame.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.attitude import error_quaternion_into
from adcs.batching import batched, shared
from adcs.channels import ChannelSpec
from adcs.config.loader import ConfigError, FieldError
from adcs.config.units import MILLI
from adcs.fsw.design import PDDesign, design_pd
from adcs.schedule import schedule_index

CONTROLLER_PD = 0
CONTROLLER_OPEN_LOOP = 1


class ControllerParams(NamedTuple):
    kind: int  # CONTROLLER_PD or CONTROLLER_OPEN_LOOP
    kd: np.ndarray  # (N, 3) N m s
    kp: np.ndarray  # (N, 3) N m
    wheel_from_body: np.ndarray  # (N, W, 3): tau_cmd = W u_b
    command_times: np.ndarray  # (M,) s, ascending (open loop)
    command_torque: np.ndarray  # (N, M, W) N m (open loop)


class ControlRecord(NamedTuple):
    q_bt: np.ndarray
    torque_demand_b: np.ndarray
    wheel_torque_cmd: np.ndarray


CONTROL_CHANNELS = (
    ChannelSpec("q_bt", (4,), "1", "target->body", "error quaternion q_bi_est (x) q_ti^-1 seen by the flight software"),
    ChannelSpec("torque_demand_b", (3,), "N m", "body", "controller body torque demand u_b"),
    ChannelSpec("wheel_torque_cmd", ("W",), "N m", "wheel axes", "commanded net wheel torque (held over the frame)"),
)


def controller_from_config(controller, plant, bias_momentum_b, period_s: float, scenario_dir: Path, n_members: int):
    """(ControllerParams, PDDesign or None) from the validated ``flight_software.controller``;
    ``plant`` is one member's RigidBodyWheels (adcs.dynamics)."""
    n_wheels = plant.rotor_inertia.shape[0]
    design = None
    kd = kp = np.zeros(3)
    command_times, command_torque = np.array([0.0]), np.zeros((1, n_wheels))
    if controller.type == "pd":
        try:
            design = design_pd(
                plant.inertia_b,
                settling_time_s=controller.settling_time_s,
                overshoot_pct=controller.overshoot_pct,
                period_s=period_s,
                axis_spread=controller.axis_spread,
                wheel_bias_momentum_b=bias_momentum_b,
            )
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise FieldError(("flight_software", "controller"), f"cannot design the PD controller for this spacecraft: {exc}") from None
        kd, kp, kind = design.kd_n_m_s, design.kp_n_m, CONTROLLER_PD
    else:
        command_times, command_torque = open_loop_table(controller, scenario_dir, n_wheels)
        kind = CONTROLLER_OPEN_LOOP
    params = ControllerParams(
        kind=kind,
        kd=batched(kd, n_members),
        kp=batched(kp, n_members),
        wheel_from_body=batched(-np.linalg.pinv(plant.wheel_axes_b.T), n_members),
        command_times=shared(command_times),
        command_torque=batched(command_torque, n_members),
    )
    return params, design


@njit(cache=True, inline="always")
def control_into(params, b, t_s, index, q_bi_est, omega_b_est, q_ti, wheel_axes_b, q_bt, u_b, tau_cmd):
    """Write q_bt, u_b and tau_cmd for member b at t_s; returns the advanced command index."""
    error_quaternion_into(q_bi_est, q_ti, q_bt)
    n_wheels = tau_cmd.shape[0]
    if params.kind == CONTROLLER_PD:
        for r in range(3):
            u_b[r] = -(params.kd[b, r] * omega_b_est[r] + params.kp[b, r] * q_bt[r])
        for i in range(n_wheels):
            w = params.wheel_from_body[b, i]
            tau_cmd[i] = w[0] * u_b[0] + w[1] * u_b[1] + w[2] * u_b[2]
    else:
        index = schedule_index(params.command_times, t_s, index)
        for i in range(n_wheels):
            tau_cmd[i] = 0.0 if index < 0 else params.command_torque[b, index, i]
        for r in range(3):
            u_b[r] = 0.0
            for i in range(n_wheels):
                u_b[r] -= wheel_axes_b[i, r] * tau_cmd[i]
    return index


_CSV_KEY = ("flight_software", "controller", "csv")


def open_loop_table(spec: OpenLoopSpec, scenario_dir: Path, n_wheels: int):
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
