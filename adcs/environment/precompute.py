"""Environment timeline: orbit, field, sun, shadow and density precomputed once per run on a time grid.

Each model is evaluated by one vectorised call over the whole grid (sgp4_array, one ppigrf call,
numpy for the rest); the simulator interpolates linearly between grid points at its RK4 substeps.
Interpolation error on a 1 s grid: position ~ |a| dt^2 / 8 = 1.1 m, the field's direction
~ (2 pi / 5800 s)^2 (2 x) dt^2 / 8 ~ 1e-6 rad, negligible.

Frame: every vector is in TEME of date (the simulator's inertial frame, see
:mod:`adcs.environment.frames`); the sun is converted into it, the field goes Earth-fixed ->
TEME through GMST. Times: t_s (s) from ``epoch`` (the run's start, UTC).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from datetime import datetime, timedelta

import numpy as np

from . import atmosphere, frames, magfield, orbit, shadow, sun
from .tle_catalog import load_tle

__all__ = ["EnvironmentTimeline", "MIN_ALTITUDE_M", "check_altitude", "precompute_environment", "satrec_from_config", "run_start"]

#: Lowest height the environment models hold at: below the Karman line a body re-enters within
#: hours, the free-molecular aerodynamic torque and SGP4's drag theory no longer apply.
MIN_ALTITUDE_M = 100e3


@dataclass(frozen=True)
class EnvironmentTimeline:
    """Environment on the grid t_s (T,). Arrays are read-only. Frame: TEME of date (inertial)."""

    t_s: np.ndarray  # (T,) s from epoch
    r_i_m: np.ndarray  # (T, 3) position
    v_i_m_s: np.ndarray  # (T, 3) velocity
    b_i_t: np.ndarray  # (T, 3) geomagnetic field, tesla
    sun_i: np.ndarray  # (T, 3) unit vector Earth -> sun
    sun_distance_m: np.ndarray  # (T,)
    sunlit_fraction: np.ndarray  # (T,) 1 = full sun, 0 = umbra
    rho_kg_m3: np.ndarray  # (T,) atmospheric density
    lat_deg: np.ndarray  # (T,) geodetic latitude (WGS-84), for ground tracks
    lon_deg: np.ndarray  # (T,) east longitude in (-180, 180]
    alt_m: np.ndarray  # (T,) height above the WGS-84 ellipsoid
    epoch: datetime  # UTC (naive) instant of t_s = 0
    frame: str = "TEME"
    timings_s: dict = field(default_factory=dict, compare=False)  # wall time per model, for benchmarks

    def __post_init__(self):
        for name in ("t_s", "r_i_m", "v_i_m_s", "b_i_t", "sun_i", "sun_distance_m", "sunlit_fraction",
                     "rho_kg_m3", "lat_deg", "lon_deg", "alt_m"):
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        n = self.t_s.shape[0]
        for name in ("r_i_m", "v_i_m_s", "b_i_t", "sun_i"):
            if getattr(self, name).shape != (n, 3):
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, expected ({n}, 3)")
        for name in ("sun_distance_m", "sunlit_fraction", "rho_kg_m3", "lat_deg", "lon_deg", "alt_m"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, expected ({n},)")

    def eclipse_windows(self) -> list[tuple[float, float]]:
        """[(start_s, end_s), ...] where the sunlit fraction is below 1 (see shadow.eclipse_windows)."""
        return shadow.eclipse_windows(self.t_s, self.sunlit_fraction)


def satrec_from_config(orbit_cfg):
    """sgp4 ``Satrec`` from an :class:`~adcs.environment.config.OrbitConfig`."""
    if orbit_cfg.tle is not None:
        return orbit.satrec_from_tle(orbit_cfg.tle[-2], orbit_cfg.tle[-1])
    if orbit_cfg.tle_name is not None:
        _, l1, l2 = load_tle(orbit_cfg.tle_name)
        return orbit.satrec_from_tle(l1, l2)
    e = orbit_cfg.elements
    return orbit.satrec_from_elements(
        epoch_utc=e.epoch_utc, semi_major_axis_km=e.semi_major_axis_km, altitude_km=e.altitude_km,
        eccentricity=e.eccentricity, inclination_deg=e.inclination_deg, raan_deg=e.raan_deg,
        arg_perigee_deg=e.arg_perigee_deg, mean_anomaly_deg=e.mean_anomaly_deg, bstar=e.bstar)


def run_start(orbit_cfg, sat) -> datetime:
    """The run's start: orbit.start_utc, else the element epoch."""
    return orbit_cfg.start_utc if orbit_cfg.start_utc is not None else orbit.satrec_epoch(sat)


def _check_floor(t, alt) -> None:
    low = int(np.argmin(alt))
    if alt[low] < MIN_ALTITUDE_M:
        raise ValueError(f"the orbit is {alt[low] / 1e3:.1f} km above the ellipsoid at t = {t[low]:g} s; the "
                         f"environment models need at least {MIN_ALTITUDE_M / 1e3:g} km")


def check_altitude(orbit_cfg, t_end_s: float, step_s: float = 60.0) -> None:
    """Propagate the orbit over [0, t_end_s] on a ``step_s`` grid and raise ValueError (as
    :func:`precompute_environment`) if it fails or dips below MIN_ALTITUDE_M: the check of a
    run whose environment is precomputed segment by segment (adcs.fly.segments), made before it
    flies. The height changes by less than 1 km in 60 s, far from the 100 km floor's margin."""
    sat = satrec_from_config(orbit_cfg)
    t = np.append(np.arange(0.0, t_end_s, step_s), t_end_s)
    jd, fr = frames.julian_dates(run_start(orbit_cfg, sat), t)
    r_i, _ = orbit.propagate(sat, jd, fr)
    _check_floor(t, frames.ecef_to_geodetic(frames.teme_to_ecef(r_i, jd, fr))[2])


def precompute_environment(config, t_s, *, field_t_s: float | None = None) -> EnvironmentTimeline:
    """Build the :class:`EnvironmentTimeline` of an EnvironmentConfig on the grid t_s (s from start).

    t_s must be 1-D, finite and strictly increasing (the simulator's control-frame grid, 1 s).
    The field's coefficients are taken at one date, ``field_t_s`` after the start (default the
    grid's midpoint): a run precomputed in segments (adcs.fly.segments) passes its whole run's
    midpoint, and since every other model is evaluated sample by sample, each segment's rows
    are then bit for bit those of the whole run's grid. Raises ValueError when the orbit cannot
    be propagated (sgp4's error) or dips below MIN_ALTITUDE_M.
    """
    t = np.asarray(t_s, dtype=np.float64)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t_s has shape {t.shape}, expected a non-empty 1-D grid")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise ValueError("t_s must be finite and strictly increasing")
    timings = {}

    tic = time.perf_counter()
    sat = satrec_from_config(config.orbit)
    epoch = run_start(config.orbit, sat)
    jd, fr = frames.julian_dates(epoch, t)
    r_i, v_i = orbit.propagate(sat, jd, fr)
    timings["orbit"] = time.perf_counter() - tic

    tic = time.perf_counter()
    r_e = frames.teme_to_ecef(r_i, jd, fr)  # UT1 ~ UTC
    lat, lon, alt = frames.ecef_to_geodetic(r_e)
    timings["frames"] = time.perf_counter() - tic
    _check_floor(t, alt)

    tic = time.perf_counter()
    field_date = epoch + timedelta(seconds=0.5 * (t[0] + t[-1]) if field_t_s is None else float(field_t_s))
    b_i = frames.ecef_to_teme(magfield.igrf_ecef_t(r_e, field_date), jd, fr)
    timings["field"] = time.perf_counter() - tic

    tic = time.perf_counter()
    sun_i, sun_d = sun.sun_teme(jd, fr)
    timings["sun"] = time.perf_counter() - tic

    tic = time.perf_counter()
    nu = shadow.sunlit_fraction(r_i, sun_i, sun_d, model=config.shadow.model)
    timings["shadow"] = time.perf_counter() - tic

    tic = time.perf_counter()
    rho = atmosphere.exponential_density(alt)
    timings["density"] = time.perf_counter() - tic

    return EnvironmentTimeline(
        t_s=t, r_i_m=r_i, v_i_m_s=v_i, b_i_t=b_i, sun_i=sun_i, sun_distance_m=sun_d,
        sunlit_fraction=nu, rho_kg_m3=rho, lat_deg=np.degrees(lat), lon_deg=np.degrees(lon),
        alt_m=alt, epoch=epoch, timings_s=timings)
