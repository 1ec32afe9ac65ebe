"""Target stage of the flight software: the target attitude q_ti in force at each frame and the
target frame's rate omega_t_t, by one of four laws (``TargetParams.law``):

- quaternion schedule (LAW_QUATERNION; scenario ``targets``): the row in force;
- thrust-vector schedule, CanX-4&5 control law with the original or the modified heuristic
  (LAW_THRUST_ORIGINAL, LAW_THRUST_MODIFIED; adcs.fsw.target_laws, GNB ADCS reference section 6):
  body +X on the thrust vector in force, +Y as close as possible to the zenith r_i / |r_i|;
  the rows come from the configuration or from the formation-flying generator
  (adcs.fsw.thrust_guidance, reference section 10);
- LVLH pointing (LAW_LVLH): a named body axis to nadir or zenith, another along track
  (adcs.fsw.target_laws.lvlh_target_into), from ``times[0]`` on.

Before the first row takes effect the target is the held attitude ``q_hold`` (the initial
attitude: the spacecraft holds where it starts). omega_t_t, the target frame's rate relative to
inertial in target axes, is zero except for LVLH pointing, where it is (r x v)/|r|^2 in target
axes. The thrust laws read the position r_i; LVLH reads r_i and v_i.
"""

from __future__ import annotations

from typing import Annotated, Literal, NamedTuple, Union

import numpy as np
from numba import njit
from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from adcs.core.batching import batched, shared
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigModel
from adcs.core.schedule import schedule_index, strictly_ascending
from adcs.fsw.target_laws import (
    AXIS_NAMES,
    lvlh_frame_matrix,
    lvlh_target_into,
    thrust_target_modified_into,
    thrust_target_original_into,
    thrust_workspace,
)
from adcs.fsw.thrust_guidance import ThrusterFirings, ThrustGuidanceConfig, ThrustSchedule, thrust_guidance_from_config

__all__ = [
    "LAW_QUATERNION", "LAW_THRUST_ORIGINAL", "LAW_THRUST_MODIFIED", "LAW_LVLH", "LAW_NAMES",
    "TargetParams", "TargetRecord", "TARGET_CHANNELS", "ThrustVectorRow", "ThrustVectorLawConfig",
    "LvlhLawConfig", "TargetLawConfig", "GuidanceBuild", "quaternion_schedule", "targets_from_config",
    "target_law_from_config", "target_law_problems", "target_workspace", "target_into", "targets_along",
]

LAW_QUATERNION = 0
LAW_THRUST_ORIGINAL = 1
LAW_THRUST_MODIFIED = 2
LAW_LVLH = 3
LAW_NAMES = {LAW_QUATERNION: "quaternion", LAW_THRUST_ORIGINAL: "thrust_original",
             LAW_THRUST_MODIFIED: "thrust_modified", LAW_LVLH: "lvlh"}

Vector3 = tuple[float, float, float]
AxisName = Literal["+x", "-x", "+y", "-y", "+z", "-z"]


class TargetParams(NamedTuple):
    """The target law of a batch. Every field is present for every law (one compiled kernel);
    a law's unused arrays are placeholders of the right number of dimensions. For the laws other
    than the quaternion schedule, q_ti holds the target each row gives at its first frame when
    :func:`target_law_from_config` had the environment (for target-change events and plots; the
    kernel does not read it), else the initial attitude."""

    law: int  # LAW_*
    times: np.ndarray  # (K,) s, ascending, shared by the batch: rows take effect at their time
    q_ti: np.ndarray  # (N, K, 4) the quaternion law's targets; other laws: each row's first target (not read)
    thrust_i: np.ndarray  # (N, K, 3) thrust laws: the thrust vectors (unit, inertial); else (N, 1, 3) zeros
    lvlh_c_to: np.ndarray  # (N, 3, 3) LVLH law: C_to (adcs.fsw.target_laws.lvlh_frame_matrix); else identity


class TargetRecord(NamedTuple):
    q_ti: np.ndarray


TARGET_CHANNELS = (ChannelSpec("q_ti", (4,), "1", "inertial->target", "target attitude in force"),)


# ---------------------------------------------------------------------------------------------
# Schema (the lead's scenario schema refers to TargetLawConfig).
# ---------------------------------------------------------------------------------------------


def _nonzero(v: Vector3) -> Vector3:
    if not 1e-12 <= float(np.sqrt(sum(c * c for c in v))) <= 1e150:
        raise ValueError(f"must be a non-zero vector of moderate length (1e-12 to 1e150), got {list(v)}")
    return v


class ThrustVectorRow(ConfigModel):
    """A commanded thrust direction from ``time_s`` on."""

    time_s: float = Field(ge=0.0, description="Time the row takes effect.")
    thrust_i: Vector3 = Field(description="Thrust direction, inertial (TEME) axes (normalised on build).")

    @field_validator("thrust_i")
    @classmethod
    def _direction(cls, v):
        return _nonzero(v)


class ThrustVectorLawConfig(ConfigModel):
    """CanX-4&5 control law (reference section 6): body +X on the commanded thrust vector, +Y as
    close as possible to the zenith. Needs an environment (the orbit gives the zenith)."""

    type: Literal["thrust_vector"] = Field(description="The thrust-vector target law.")
    heuristic: Literal["original", "modified"] = Field(
        default="modified",
        description="original: C_ti and Grubin's extraction (eta -> 0 failures and sign jumps kept); modified: "
                    "quaternions composed directly with the reference's sign continuity (adcs.fsw.target_laws).")
    schedule: list[ThrustVectorRow] | None = Field(
        default=None, description="Explicit thrust vectors, strictly ascending in time (exclusive with generator).")
    generator: Annotated[
        Union[Annotated[ThrustGuidanceConfig, Tag("one")], Annotated[list[ThrustGuidanceConfig], Tag("phases")]],
        Discriminator(lambda v: "phases" if isinstance(v, list) else "one"),
    ] | None = Field(
        default=None, description="The formation-flying target generator of reference section 10 (exclusive with "
                                  "schedule); a list: mission phases back to back, each from its start_time_s.")

    _ascending = field_validator("schedule")(lambda rows: strictly_ascending(rows))

    @field_validator("generator")
    @classmethod
    def _phases_ascending(cls, generator):
        if isinstance(generator, list):
            if not generator:
                raise ValueError("a list of mission phases needs at least one")
            starts = [g.start_time_s for g in generator]
            if any(b <= a for a, b in zip(starts, starts[1:])):
                raise ValueError(f"the phases' start_time_s must be strictly ascending, got {starts}")
            for i, (a, b) in enumerate(zip(generator, generator[1:])):
                if b.start_time_s - a.start_time_s < a.cycle_s:
                    raise ValueError(f"phase {i} ({a.phase}) has no whole {a.cycle_s:g} s cycle before phase {i + 1} starts")
        return generator

    @model_validator(mode="after")
    def _one_source(self):
        if (self.schedule is None) == (self.generator is None):
            raise ValueError("thrust_vector needs exactly one of 'schedule' or 'generator'")
        return self


class LvlhLawConfig(ConfigModel):
    """Pointing in the orbit's LVLH frame (adcs.fsw.target_laws): a body axis to nadir or to the
    zenith, another along track. Needs an environment (the orbit)."""

    type: Literal["lvlh"] = Field(description="The LVLH target law.")
    pointing: Literal["nadir", "zenith"] = Field(
        description="nadir: pointing_axis to -r (Earth pointing); zenith: pointing_axis to +r (zenith tracking).")
    pointing_axis: AxisName = Field(default="+z", description="Body axis pointed to nadir or zenith.")
    along_track_axis: AxisName = Field(
        default="+x",
        description="Body axis along track (o1 = o2 x o3, the velocity direction on a circular orbit); "
                    "perpendicular to pointing_axis. With nadir, +z and +x the body frame is the LVLH frame.")
    start_time_s: float = Field(
        default=0.0, ge=0.0, description="Time from which the law applies; before it the initial attitude is held.")

    @model_validator(mode="after")
    def _perpendicular(self):
        if AXIS_NAMES[self.pointing_axis][1] == AXIS_NAMES[self.along_track_axis][1]:
            raise ValueError(f"along_track_axis={self.along_track_axis!r} must be perpendicular to "
                             f"pointing_axis={self.pointing_axis!r}")
        return self


TargetLawConfig = Annotated[Union[ThrustVectorLawConfig, LvlhLawConfig], Field(discriminator="type")]


def target_law_problems(law, *, n_targets: int, has_environment: bool) -> list[str]:
    """What is wrong with combining target law ``law`` (None: the quaternion schedule) with
    ``n_targets`` quaternion targets and an environment or not: one sentence per problem."""
    if law is None:
        return []
    problems = []
    if n_targets:
        problems.append(f"a {law.type} target law replaces the quaternion 'targets' ({n_targets} given): give one or the other")
    if not has_environment:
        what = "the zenith (the orbit position)" if law.type == "thrust_vector" else "the orbit (position and velocity)"
        problems.append(f"the {law.type} target law needs {what}: the scenario needs an 'environment'")
    return problems


# ---------------------------------------------------------------------------------------------
# Building.
# ---------------------------------------------------------------------------------------------


class GuidanceBuild(NamedTuple):
    params: TargetParams
    firings: ThrusterFirings  # empty (F = 0) unless the generator made them
    thrust: ThrustSchedule | None  # the generator's schedule (with row kinds), else None


def _placeholders(n_members: int):
    return batched(np.zeros((1, 3)), n_members), batched(np.eye(3), n_members)


def quaternion_schedule(times, q_ti) -> TargetParams:
    """TargetParams of the quaternion schedule from its arrays (times (K,), q_ti (N, K, 4))."""
    q_ti = np.asarray(q_ti, dtype=np.float64)
    thrust, c_to = _placeholders(q_ti.shape[0])
    return TargetParams(LAW_QUATERNION, shared(times), np.array(q_ti, order="C"), thrust, c_to)


def targets_from_config(targets, q_initial, n_members: int) -> TargetParams:
    """The quaternion schedule from the validated ``targets`` rows; an empty schedule holds
    ``q_initial`` for ever."""
    if not targets:
        return quaternion_schedule([np.inf], batched(np.asarray(q_initial)[None], n_members))
    q = np.array([t.attitude.as_quaternion() for t in targets])
    return quaternion_schedule([t.time_s for t in targets], batched(q, n_members))


def _empty_firings(n_members: int) -> ThrusterFirings:
    return ThrusterFirings(shared(np.zeros(0)), np.zeros((n_members, 0, 3)), shared(np.zeros(0)))


def target_law_from_config(
    law, targets, q_initial, n_members: int, *, member_keys=None, duration_s: float | None = None,
    t_s=None, r_i_m=None, v_i_m_s=None, member_laws=None,
) -> GuidanceBuild:
    """TargetParams (and the generator's firings) from the validated target law (None: the
    quaternion schedule of ``targets``). The generator needs ``member_keys`` (N,) and
    ``duration_s``. With the frame grid ``t_s`` (T,) and the environment's ``r_i_m``,
    ``v_i_m_s`` (T, 3), ``q_ti`` of the other laws is filled with the target each row gives at
    its first frame (for target-change events); without them it holds ``q_initial``.
    ``member_laws``: each member's own law, differing from ``law`` only in its generator's
    per-member settings (adcs.fsw.thrust_guidance.MEMBER_SETTINGS), generated in one call."""
    q_initial = np.asarray(q_initial, dtype=np.float64)
    if law is None:
        return GuidanceBuild(targets_from_config(targets, q_initial, n_members), _empty_firings(n_members), None)
    thrust_placeholder, c_to = _placeholders(n_members)
    firings, schedule = _empty_firings(n_members), None
    if law.type == "thrust_vector":
        code = LAW_THRUST_ORIGINAL if law.heuristic == "original" else LAW_THRUST_MODIFIED
        if law.generator is not None:
            if member_keys is None or duration_s is None:
                raise ValueError("the thrust-vector generator needs member_keys and duration_s")
            schedule, firings = thrust_guidance_from_config(
                law.generator, member_keys, duration_s, q_initial,
                None if member_laws is None else [m.generator for m in member_laws])
            times, thrust = schedule.times_s, schedule.thrust_i
        else:
            times = np.array([r.time_s for r in law.schedule], dtype=np.float64)
            rows = np.array([r.thrust_i for r in law.schedule], dtype=np.float64).reshape(-1, 3)
            thrust = batched(rows / np.linalg.norm(rows, axis=-1, keepdims=True), n_members)
        if times.size == 0:  # no cycle within the run: hold
            times, thrust = np.array([np.inf]), thrust_placeholder
        params = TargetParams(code, shared(times), batched(q_initial[None], n_members) * np.ones((1, times.size, 1)),
                              np.ascontiguousarray(thrust), c_to)
    else:
        c = lvlh_frame_matrix(law.pointing, law.pointing_axis, law.along_track_axis)
        params = TargetParams(LAW_LVLH, shared([law.start_time_s]), batched(q_initial[None], n_members),
                              thrust_placeholder, batched(c, n_members))
    if t_s is not None and r_i_m is not None and v_i_m_s is not None:
        params = params._replace(q_ti=_row_targets(params, np.asarray(t_s, float), r_i_m, v_i_m_s, q_initial))
    return GuidanceBuild(params, firings, schedule)


def _row_targets(params: TargetParams, t_s, r_i_m, v_i_m_s, q_hold) -> np.ndarray:
    """(N, K, 4): the target each row gives at its first frame (the frame loop's rotation; the
    sign continuity is chained over the rows, not the frames, so the sign may differ). A row
    after the run uses the last frame's position; a row that never takes effect (the time
    inf of an empty schedule) keeps q_hold."""
    times = params.times
    finite = np.isfinite(times)
    k = np.minimum(np.searchsorted(t_s, times[finite] - 1e-9, side="left"), t_s.size - 1)
    out = np.array(np.broadcast_to(q_hold, params.q_ti.shape), order="C")
    for b in range(out.shape[0]):
        q, _ = targets_along(params, times[finite], np.asarray(r_i_m)[k], np.asarray(v_i_m_s)[k], q_hold, member=b)
        out[b, finite] = q
    return out


# ---------------------------------------------------------------------------------------------
# Kernel.
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def target_workspace():
    """Scratch arrays of :func:`target_into` (adcs.fsw.target_laws.thrust_workspace)."""
    return thrust_workspace()


@njit(cache=True, inline="always")
def target_into(params, b, t_s, index, q_hold, r_i, v_i, q_prev, q_ti, omega_t_t, work):
    """Member b's target at t_s into q_ti (4,) and its rate into omega_t_t (3,); returns the
    advanced row index. r_i, v_i (3,): position and velocity (inertial) at t_s; q_prev: the
    previous frame's target (q_hold at the first frame; must not alias q_ti), for the sign
    continuity of the modified heuristic and of LVLH, set to this target on return; work:
    :func:`target_workspace`, scratch (its matrix holds C_mi for the modified heuristic, C_ti
    for the original and LVLH)."""
    index = schedule_index(params.times, t_s, index)
    for r in range(3):
        omega_t_t[r] = 0.0
    law = params.law
    if law == LAW_QUATERNION or index < 0:
        for r in range(4):
            q_ti[r] = q_hold[r] if index < 0 else params.q_ti[b, index, r]
    elif law == LAW_THRUST_MODIFIED:
        c, q_mi, q_tm, axis = work
        thrust_target_modified_into(params.thrust_i[b, index], r_i, q_prev, c, q_mi, q_tm, axis, q_ti)
    elif law == LAW_THRUST_ORIGINAL:
        thrust_target_original_into(params.thrust_i[b, index], r_i, work[0], q_ti)
    else:
        lvlh_target_into(params.lvlh_c_to[b], r_i, v_i, q_prev, work[0], q_ti, omega_t_t)
    q_prev[:] = q_ti
    return index


@njit(cache=True, error_model="numpy")
def _along_loop(params, b, t_s, r_i, v_i, q_hold, q_out, w_out):
    work = target_workspace()
    q_prev = q_hold.copy()
    index = -1
    for k in range(t_s.shape[0]):
        index = target_into(params, b, t_s[k], index, q_hold, r_i[k], v_i[k], q_prev, q_out[k], w_out[k], work)


def targets_along(params: TargetParams, t_s, r_i, v_i, q_hold, *, member: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(q_ti (T, 4), omega_t_t (T, 3)) of one member over the times t_s (T,) with the position
    and velocity r_i, v_i (T, 3), exactly as the frame loop computes them (the same kernel, the
    previous target chained from q_hold)."""
    t = np.ascontiguousarray(t_s, dtype=np.float64)
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(r_i, dtype=np.float64), (t.size, 3)))
    v = np.ascontiguousarray(np.broadcast_to(np.asarray(v_i, dtype=np.float64), (t.size, 3)))
    q, w = np.empty((t.size, 4)), np.empty((t.size, 3))
    _along_loop(params, int(member), t, r, v, np.ascontiguousarray(q_hold, dtype=np.float64), q, w)
    return q, w
