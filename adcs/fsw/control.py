"""Control stage of the flight software: error quaternion -> body torque demand -> wheel commands.

Linear state feedback (reference section 7) on the flight software's belief (adcs.fsw.estimator)
and the target's attitude and rate (adcs.fsw.guidance), once per control period T:

    q_bt = q_bi_est (x) q_ti^-1  (eta >= 0),     w_err = omega_b_est - C(q_bt) omega_t_t,
    u_b = -(K_w w_err + K_e e_bt + K_i p),       then  p <- clamp(p + T e_bt, +-p_max),
    tau_cmd = W u_b,   W = -pinv(A)   (A: wheel axes as columns; the body feels -A tau)

omega_t_t is the target frame's rate relative to inertial, in the target frame, so C(q_bt)
omega_t_t = C_bt omega_t_t is that rate in the body frame: a body turning with the target sees
w_err = 0. The gains come from a design of adcs.fsw.design (pd, pid, lqr, butterworth: K_w, K_e
diagonal per axis or full; K_i = 0 except pid). p is the integral of e_bt (forward Euler, as
in the design's augmented plant); anti-windup: each component is clamped to |p_j| <= p_max
(the pid spec's integral_limit_s, unlimited by default). Alternatively an open-loop schedule of
wheel torque commands replaces the controller (dynamics checks, replays); its recorded demand
is the torque the body feels, u_b = -A tau_cmd, and p is left alone. Commands are held over
the frame.

``flight_software.error_quaternion: as_computed`` drops the eta >= 0 choice (q_bt exactly as the
product gives it, as the source's eq. 3.9 does): a sign flip of the target quaternion then flips
e_bt and the controller is kicked towards the long way round (the failure of reference section 6).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.core.attitude import error_quaternion_into
from adcs.core.batching import batched, shared
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigError, FieldError
from adcs.core.schedule import schedule_index
from adcs.core.units import MILLI
from adcs.fsw.design import ControllerDesign, cached_design

CONTROLLER_FEEDBACK = 0
CONTROLLER_OPEN_LOOP = 1


class ControllerParams(NamedTuple):
    """Control-stage parameters, SI, leading batch axis N.

    kind: CONTROLLER_FEEDBACK or CONTROLLER_OPEN_LOOP. frame_s: the control period T [s].
    shortest_error: q_bt with eta >= 0 (True), or as the product gives it (False, the source's).
    k_w (N, 3, 3) [N m s], k_e (N, 3, 3) [N m], k_i (N, 3, 3) [N m/s]: gains of
    u_b = -(K_w w_err + K_e e_bt + K_i p). integral_limit_s (N, 3): |p_j| <= limit [s]
    (inf: unlimited). wheel_from_body (N, W, 3): tau_cmd = W u_b. Open loop: command_times (M,)
    [s] ascending, shared; command_torque (N, M, W) [N m].
    """

    kind: int
    frame_s: float
    shortest_error: bool
    k_w: np.ndarray
    k_e: np.ndarray
    k_i: np.ndarray
    integral_limit_s: np.ndarray
    wheel_from_body: np.ndarray
    command_times: np.ndarray
    command_torque: np.ndarray


class ControlRecord(NamedTuple):
    q_bt: np.ndarray
    torque_demand_b: np.ndarray
    wheel_torque_cmd: np.ndarray


CONTROL_CHANNELS = (
    ChannelSpec("q_bt", (4,), "1", "target->body", "error quaternion q_bi_est (x) q_ti^-1 seen by the flight software"),
    ChannelSpec("torque_demand_b", (3,), "N m", "body", "controller body torque demand u_b"),
    ChannelSpec("wheel_torque_cmd", ("W",), "N m", "wheel axes", "commanded net wheel torque (held over the frame)"),
)


def design_from_config(controller, inertia_b, bias_momentum_b, period_s: float) -> ControllerDesign:
    """The design a closed-loop ``flight_software.controller`` spec asks for (adcs.fsw.design),
    from the design cache when it was designed before (adcs.fsw.design.cached_design)."""
    common = {"period_s": period_s, "wheel_bias_momentum_b": bias_momentum_b}
    if controller.type == "pd":
        return cached_design("pd", inertia_b, settling_time_s=controller.settling_time_s,
                             overshoot_pct=controller.overshoot_pct, axis_spread=controller.axis_spread, **common)
    if controller.type == "pid":
        return cached_design("pid", inertia_b, settling_time_s=controller.settling_time_s,
                             overshoot_pct=controller.overshoot_pct, axis_spread=controller.axis_spread,
                             integral_pole_factor=controller.integral_pole_factor, **common)
    if controller.type == "lqr":
        return cached_design("lqr", inertia_b, rate_weight=controller.rate_weight,
                             attitude_to_rate_ratio=controller.attitude_to_rate_ratio,
                             weight_nudge=controller.weight_nudge, design_for_bias=controller.design_for_bias, **common)
    return cached_design("butterworth", inertia_b, settling_time_s=controller.settling_time_s,
                         overshoot_pct=controller.overshoot_pct, design_for_bias=controller.design_for_bias, **common)


def controller_from_config(controller, plant, bias_momentum_b, period_s: float, scenario_dir: Path, n_members: int,
                          error_quaternion: str = "shortest"):
    """(ControllerParams, ControllerDesign or None) from the validated ``flight_software.controller``
    and ``error_quaternion`` setting; ``plant`` is one member's RigidBodyWheels (adcs.dynamics)."""
    n_wheels = plant.rotor_inertia.shape[0]
    design = None
    k_w = k_e = k_i = np.zeros((3, 3))
    limit = np.inf
    command_times, command_torque = np.array([0.0]), np.zeros((1, n_wheels))
    if controller.type == "open_loop":
        command_times, command_torque = open_loop_table(controller, scenario_dir, n_wheels)
        kind = CONTROLLER_OPEN_LOOP
    else:
        try:
            design = design_from_config(controller, plant.inertia_b, bias_momentum_b, period_s)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise FieldError(
                ("flight_software", "controller"), f"cannot design the {controller.type} controller for this spacecraft: {exc}"
            ) from None
        k_w, k_e, k_i, kind = design.k_w_n_m_s, design.k_e_n_m, design.k_i_n_m_per_s, CONTROLLER_FEEDBACK
        if controller.type == "pid" and controller.integral_limit_s is not None:
            limit = controller.integral_limit_s
    params = ControllerParams(
        kind=kind,
        frame_s=float(period_s),
        shortest_error=error_quaternion == "shortest",
        k_w=batched(k_w, n_members),
        k_e=batched(k_e, n_members),
        k_i=batched(k_i, n_members),
        integral_limit_s=batched(np.full(3, limit), n_members),
        wheel_from_body=batched(-np.linalg.pinv(plant.wheel_axes_b.T), n_members),
        command_times=shared(command_times),
        command_torque=batched(command_torque, n_members),
    )
    return params, design


@njit(cache=True, inline="always")
def control_into(params, b, t_s, index, q_bi_est, omega_b_est, q_ti, omega_t_t, wheel_axes_b, integral, q_bt, u_b, tau_cmd):
    """Write q_bt, u_b and tau_cmd for member b at t_s, advance the integral state p
    (``integral``, (3,)) of a feedback controller; returns the advanced command index."""
    error_quaternion_into(q_bi_est, q_ti, q_bt)
    if not params.shortest_error and q_bi_est[0] * q_ti[0] + q_bi_est[1] * q_ti[1] + q_bi_est[2] * q_ti[2] + q_bi_est[3] * q_ti[3] < 0.0:
        for r in range(4):  # undo the eta >= 0 choice: the error as the product gives it (q_bi (x) q_ti^-1)
            q_bt[r] = -q_bt[r]
    n_wheels = tau_cmd.shape[0]
    if params.kind == CONTROLLER_FEEDBACK:
        e1, e2, e3, eta = q_bt[0], q_bt[1], q_bt[2], q_bt[3]
        v1, v2, v3 = omega_t_t[0], omega_t_t[1], omega_t_t[2]
        # C(q) v = (eta^2 - e.e) v + 2 (e.v) e - 2 eta e x v
        c0 = eta * eta - (e1 * e1 + e2 * e2 + e3 * e3)
        ev = 2.0 * (e1 * v1 + e2 * v2 + e3 * v3)
        w1 = omega_b_est[0] - (c0 * v1 + ev * e1 - 2.0 * eta * (e2 * v3 - e3 * v2))
        w2 = omega_b_est[1] - (c0 * v2 + ev * e2 - 2.0 * eta * (e3 * v1 - e1 * v3))
        w3 = omega_b_est[2] - (c0 * v3 + ev * e3 - 2.0 * eta * (e1 * v2 - e2 * v1))
        k_w, k_e, k_i = params.k_w, params.k_e, params.k_i
        for r in range(3):
            u_b[r] = -(
                k_w[b, r, 0] * w1 + k_w[b, r, 1] * w2 + k_w[b, r, 2] * w3
                + k_e[b, r, 0] * e1 + k_e[b, r, 1] * e2 + k_e[b, r, 2] * e3
                + k_i[b, r, 0] * integral[0] + k_i[b, r, 1] * integral[1] + k_i[b, r, 2] * integral[2]
            )
        for r in range(3):
            limit = params.integral_limit_s[b, r]
            integral[r] = min(max(integral[r] + params.frame_s * q_bt[r], -limit), limit)
        for i in range(n_wheels):
            tau_cmd[i] = (
                params.wheel_from_body[b, i, 0] * u_b[0]
                + params.wheel_from_body[b, i, 1] * u_b[1]
                + params.wheel_from_body[b, i, 2] * u_b[2]
            )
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
