"""Segments of a long run: which frames each covers and the environment each one reads.

A run of n_frames control frames records T = n_frames + 1 samples (the last closes the run and
integrates nothing, adcs.fly.simulation). Flown in segments of F frames (``simulation.stream.
segment_s`` / control period), segment i records frames [i F, min((i + 1) F, T)); frame k
interpolates the environment between samples k and k + 1, so segment [k0, k1) reads the
environment's rows k0 .. min(k1, n_frames): one row more than it records, the next segment's
first (adcs.fly.simulation.fly_segment). Memory is that of one segment: its record, its
environment timeline and its albedo cells.

Each segment's environment is precomputed on its own rows of the frame grid, t_k = k T_c,
with the field's coefficients at the whole run's midpoint (adcs.environment.precompute): every
model is evaluated sample by sample (SGP4, frames, IGRF point by point, sun, shadow, density,
the albedo cells), so the rows are bit for bit those of one precompute over the whole run
(tests/test_long_run.py checks it).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from adcs.core import derived_cache
from adcs.core.loader import FieldError
from adcs.environment.precompute import EnvironmentTimeline, precompute_environment, run_start, satrec_from_config
from adcs.environment.stage import environment_arrays
from adcs.fsw.ephemeris import OnboardEphemeris, field_date_of_run, no_ephemeris, onboard_ephemeris, onboard_time
from adcs.sensors.sun_sensors import albedo_from_config

__all__ = ["frames_per_segment", "first_segment_rows", "segment_bounds", "segment_inputs", "timeline_rows",
           "onboard_ephemeris_rows"]


def frames_per_segment(timing, stream) -> int:
    """F: control frames per segment (the schema checks that segment_s is a whole number of them)."""
    return max(1, int(round(stream.segment_s / timing.frame_s)))


def first_segment_rows(timing, stream) -> int:
    """Environment rows the first segment reads (adcs.fly.build precomputes only these)."""
    return min(frames_per_segment(timing, stream), timing.n_frames) + 1


def segment_bounds(n_frames: int, frames: int) -> list[tuple[int, int]]:
    """[(k0, k1), ...]: the segments of F = ``frames`` frames covering samples 0 .. n_frames."""
    edges = list(range(0, n_frames + 1, frames)) + [n_frames + 1]
    return list(zip(edges[:-1], edges[1:]))


def onboard_ephemeris_rows(scenario, t_s: np.ndarray, duration_s: float) -> OnboardEphemeris:
    """The flight software's on-board orbit, field and sun (adcs.fsw.ephemeris) at the samples
    t_s of a run of ``duration_s``, from the nominal scenario's element set and its
    ``flight_software.ephemeris``; zeros without an orbit. Sample by sample, so a segment's rows
    are those of the whole run's."""
    if scenario.environment is None:
        return no_ephemeris(onboard_time(scenario.flight_software.ephemeris, t_s))
    sat = satrec_from_config(scenario.environment.orbit)
    start = run_start(scenario.environment.orbit, sat)
    try:
        return onboard_ephemeris(scenario.flight_software.ephemeris, sat, start, t_s, field_date_of_run(start, duration_s))
    except ValueError as exc:
        raise FieldError(("flight_software", "ephemeris"), str(exc)) from None


def segment_inputs(built, scenario, k0: int, k1: int):
    """(FlightInputs, EnvironmentTimeline or None) of segment [k0, k1) of a built scenario: its
    inputs with the environment and albedo of rows k0 .. min(k1, n_frames) (module docstring)."""
    timing = built.inputs.timing
    last = min(k1, timing.n_frames)
    if k0 == 0 and built.inputs.environment.r_i_m.shape[0] == last + 1:
        return built.inputs, built.environment  # the build precomputed the first segment's
    timeline = None
    with derived_cache.lookup_only():  # a segment's field is its own: a long run adds nothing to the set-up cache
        if scenario.environment is not None:
            t_s = np.arange(k0, last + 1) * timing.frame_s
            timeline = precompute_environment(scenario.environment, t_s, field_t_s=0.5 * (timing.n_frames * timing.frame_s))
        env = environment_arrays(timeline, last + 1 - k0)
        albedo = albedo_from_config(scenario.spacecraft.sensors.sun_sensors, env.r_i_m, env.sun_i, env.sun_distance_m)
        ephemeris = onboard_ephemeris_rows(scenario, np.arange(k0, last + 1) * timing.frame_s, timing.n_frames * timing.frame_s)
    return built.inputs._replace(environment=env, albedo=albedo, ephemeris=ephemeris), timeline


def timeline_rows(timeline: EnvironmentTimeline | None, n: int) -> EnvironmentTimeline | None:
    """The first ``n`` samples of a timeline (a segment's recorded rows, without the next one's)."""
    if timeline is None:
        return None
    arrays = {f.name: getattr(timeline, f.name)[:n] for f in dataclasses.fields(timeline)
              if isinstance(getattr(timeline, f.name), np.ndarray)}
    return dataclasses.replace(timeline, **arrays)
