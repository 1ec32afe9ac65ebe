"""Virtual bench rigs: readings from the project's own models for a known truth.

Each function drives one model's own measurement kernel (the code the simulator flies) with
the rig's inputs, so bench data, tests and bundled examples share the model the flight uses:

- :func:`magnetometer_counts`: adcs.sensors.magnetometer.magnetometer_measure_into, the field
  given in the nominal sensor axes (the rig's reference), read every frame;
- :func:`fss_pixels`: adcs.sensors.sun_sensors.fss_measure of the +Z face (C_sb = I), the pixel
  the spot centroid falls in (the sensor's raw output);
- :func:`gyro_rates`: adcs.sensors.gyro.gyro_measure_into, one reading a frame, its output code
  times the part's LSB (the rate the bench reads, before any scale-factor calibration);
- :func:`wheel_speeds`: the rotor equation J dOmega/dt = tau_m - T_c sgn Omega - B Omega
  (adcs.dynamics) with the motor torque of adcs.actuators.reaction_wheel.wheel_motor_torque_into,
  advanced by RK4 substeps, read by its tachometer (wheel_speed_reading_into).
SI throughout; ``seed`` keys the models' counter-based noise (adcs.core.noise).
"""

from __future__ import annotations

import numpy as np

from adcs.actuators.reaction_wheel import (
    drive_from_config,
    member_drive,
    wheel_motor_torque_into,
    wheel_speed_reading_into,
)
from adcs.core.noise import member_keys
from adcs.sensors.gyro import GyroConfig, GyroRecord, gyro_from_config, gyro_measure_into
from adcs.sensors.magnetometer import (
    MagnetometerConfig,
    MagnetometerRecord,
    magnetometer_from_config,
    magnetometer_measure_into,
)
from adcs.sensors.sun_sensors import FineSunSensorConfig, SunSensorsConfig, fss_measure, sun_sensors_from_config

__all__ = ["magnetometer_counts", "fss_pixels", "gyro_rates", "wheel_speeds", "PLUS_Z_FACE"]

PLUS_Z_FACE = 4  # face index whose sensor axes are the body axes (adcs.sensors.sun_sensors.FACE_SENSOR_AXES_B)


def magnetometer_counts(cfg: MagnetometerConfig, b_s_t: np.ndarray, *, seed: int) -> np.ndarray:
    """(n, 3) counts for the fields b_s_t (n, 3), tesla, in the nominal sensor axes."""
    cfg = cfg.model_copy(update={"available_fraction": 1.0})
    params = magnetometer_from_config(cfg, 1)
    b_s_t = np.asarray(b_s_t, dtype=np.float64)
    n = len(b_s_t)
    record = MagnetometerRecord(np.zeros((1, n, 3)), np.zeros((1, n)), np.zeros((1, n, 3)))
    key = member_keys(seed, [0])[0]
    q_bi = np.array([0.0, 0.0, 0.0, 1.0])
    c_bs = params.c_sb[0].T  # C_bs = C_sb^T (a rotation)
    for k in range(n):  # body = inertial (q_bi = identity); the mounting maps body to sensor axes
        magnetometer_measure_into(params, 0, k, k, float(k), key, q_bi, c_bs @ b_s_t[k], record)
    return record.mag_counts[0].copy()


def fss_pixels(cfg: FineSunSensorConfig, sun_s: np.ndarray, *, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(valid (n,) bool, pixel (n, 2) integer indices 0..n_px-1) of the fine sun sensor for the sun
    unit vectors sun_s (n, 3) in its axes: the pixel the model's spot centroid falls in."""
    params = sun_sensors_from_config(SunSensorsConfig(fine=cfg), 1)
    rng = np.random.default_rng(seed)
    valid = np.zeros(len(sun_s), dtype=bool)
    pixel = np.zeros((len(sun_s), 2))
    for k, s in enumerate(np.asarray(sun_s, dtype=np.float64)):
        nx, ny = cfg.centroid_noise_px * rng.standard_normal(2)
        ok, ix, iy = fss_measure(params, 0, PLUS_Z_FACE, s[0], s[1], s[2], nx, ny)
        if ok:
            pixel[k] = ix, iy
            valid[k] = True
    return valid, pixel


def gyro_rates(cfg: GyroConfig, omega_b_rad_s: np.ndarray, *, seed: int, frame_s: float = 1.0) -> np.ndarray:
    """(n, 3) gyro readings, rad/s, for the true rates omega_b_rad_s (n, 3), constant over each
    frame (no angular acceleration), one reading every frame_s."""
    params = gyro_from_config(cfg, 1)
    omega = np.asarray(omega_b_rad_s, dtype=np.float64)
    n = len(omega)
    record = GyroRecord(np.zeros((1, n, 3)), np.zeros((1, n)), np.zeros((1, n, 3)), np.zeros((1, n, 3)))
    rad_s_per_count = np.radians(cfg.lsb_deg_s)
    key = member_keys(seed, [0])[0]
    zero = np.zeros(3)
    for k in range(n):
        gyro_measure_into(params, 0, k, k, k * frame_s, key, omega[k], zero, record)
    return record.gyro_counts[0] * rad_s_per_count


def wheel_speeds(wheel_spec, omega0_rad_s: float, torque_cmd_n_m: np.ndarray, *, frame_s: float, seed: int,
                 substeps: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """(t_s (n,), tachometer speed (n,) rad/s) of one wheel (an adcs.scenario.schema.WheelSpec)
    from speed omega0_rad_s under the commanded torque per frame torque_cmd_n_m (n,), the
    spacecraft held still; a coast-down is a bare motor (friction_compensation false) at 0 N m."""
    dt = frame_s / substeps
    drive = member_drive(drive_from_config([wheel_spec], 1, dt), 0)
    inertia = wheel_spec.rotor_inertia_kg_m2
    b = wheel_spec.viscous_damping_n_m_s
    key = member_keys(seed, [0])[0]
    lag = np.zeros((1, 2))
    motor, applied, reading = np.zeros(1), np.zeros(1), np.zeros(1)
    speed = np.array([float(omega0_rad_s)])
    t = np.arange(len(torque_cmd_n_m)) * frame_s
    out = np.zeros(len(t))
    for k, tau_cmd in enumerate(np.asarray(torque_cmd_n_m, dtype=np.float64)):
        wheel_speed_reading_into(drive, key, k, speed, t[k], reading)
        out[k] = reading[0]
        for j in range(substeps):
            wheel_motor_torque_into(np.array([tau_cmd]), speed, drive, lag, t[k] + j * dt, motor, applied)
            tau = applied[0]  # held over the substep; the viscous term continuous (RK4)
            f = lambda w: (tau - b * w) / inertia  # noqa: E731
            w0 = speed[0]
            k1 = f(w0)
            k2 = f(w0 + 0.5 * dt * k1)
            k3 = f(w0 + 0.5 * dt * k2)
            k4 = f(w0 + dt * k3)
            speed[0] = w0 + dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
    return t, out


def sun_sensor_sweep(cfg: FineSunSensorConfig, *, tilt_rad=(0.0, 0.0), sweep_deg=np.arange(-45.0, 45.5, 1.0),
                     rotation_deg=np.arange(0.0, 360.0, 5.0), seed: int = 0) -> dict[str, np.ndarray]:
    """The source's sweep (reference section 4): the sensor turned about its boresight in
    rotation_deg steps, the light swept through sweep_deg in the rig's x-z plane; the sweep's
    zero and plane are tilted by the small rotation T (tilt_rad about the rig's x, y axes) the
    rig does not know. In the sensor axes s_s = R_z(-rotation) T [sin sweep, 0, cos sweep].
    Returns the valid readings' columns rotation_deg, sweep_deg, pixel_x, pixel_y (the CSV's)."""
    tx, ty = tilt_rad
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(tx), -np.sin(tx)], [0.0, np.sin(tx), np.cos(tx)]]) @ np.array(
        [[np.cos(ty), 0.0, np.sin(ty)], [0.0, 1.0, 0.0], [-np.sin(ty), 0.0, np.cos(ty)]])
    psi, alpha = (a.ravel() for a in np.meshgrid(np.radians(rotation_deg), np.radians(sweep_deg), indexing="ij"))
    rig = np.column_stack([np.sin(alpha), np.zeros_like(alpha), np.cos(alpha)]) @ tilt.T
    c, s = np.cos(psi), np.sin(psi)
    sun_s = np.column_stack([c * rig[:, 0] + s * rig[:, 1], -s * rig[:, 0] + c * rig[:, 1], rig[:, 2]])
    valid, pixel = fss_pixels(cfg, sun_s, seed=seed)
    return {"rotation_deg": np.degrees(psi)[valid], "sweep_deg": np.degrees(alpha)[valid],
            "pixel_x": pixel[valid, 0], "pixel_y": pixel[valid, 1]}
