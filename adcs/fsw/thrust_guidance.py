"""CanX-4&5 formation-flying target generator: the thrust-vector schedule and the thruster
firings of the operating profile (GNB ADCS reference section 10), drawn before flight.

The reference's profile: every 65 s the formation-flying guidance gives a new target thrust
vector, typically 15-20 deg from the previous one (average shift about 14 deg); after 55 s of
slewing an adjusted target arrives, three times in all, then the thrusters fire, and the cycle
repeats; firings jolt the attitude (thrust misalignment). Mission phases: projected circular
orbit (PCO) formation, a reconfiguration manoeuvre, along-track orbit (ATO) formation. Only
those figures are the reference's (65 s, 55 s, three adjustments, ~14 deg on average); every
other figure below is an ASSUMPTION and says so in its field's description.

Cycle c starts at t_c = start_time_s + c cycle_s (cycles starting before the end of the run):

    T_c      = cos(theta_c) T_prev + sin(theta_c) w_c                   at t_c
    T_c,j    = cos(delta_cj) T_c,j-1 + sin(delta_cj) w_cj  (j = 1..n)   at t_c + adjustment_times_s[j-1]
    firing   torque tau_c in body axes over [t_c + firing_time_s, + firing_duration_s)

T_prev is the vector in force before t_c (the last adjusted vector of the previous cycle; before
the first cycle ``initial_thrust_i``, by default the body +X axis of the initial attitude, so the
first cycle is a typical slew). Each w is a unit vector perpendicular to the vector it turns,
uniformly distributed on that circle (the rotation is by theta about the axis w x T, a
uniformly random axis perpendicular to the previous vector); T_c,0 = T_c.

ASSUMPTIONS (distributions; the reference gives only the ~14 deg average and "typically 15-20"):
- theta_c: a normal truncated to [shift_min_deg, shift_max_deg], its location chosen so that
  the truncated distribution's mean is exactly shift_mean_deg; shift_std_deg is the normal's
  scale before truncation (0: every shift is shift_mean_deg). The reference's "typically 15-20
  deg" with a 14 deg average implies a spread of a few degrees with a tail of smaller shifts;
  a 4 deg scale puts a third of the PCO shifts in 15-20 deg and 90 % within 7.4-20.6 deg.
- delta_cj: Rayleigh with scale adjustment_std_deg (the size of an isotropic two-dimensional
  Gaussian correction of std adjustment_std_deg per axis in the plane perpendicular to the
  vector), so its mean is adjustment_std_deg sqrt(pi/2).
- tau_c: magnitude firing_torque_mn_m; direction uniform on the circle perpendicular to body +X
  per firing (``torque_direction: random``: a thrust along +X with its line off the centre of
  mass, or tilted off +X, gives a torque perpendicular to +X; which way depends on the firing
  thrusters and the moving centre of mass), or a fixed body direction (``fixed``).

Phase presets (fields left out take the preset's value; all values are ASSUMPTIONS except the
PCO shift mean, which is the reference's 14 deg average):

    phase            shift mean / std / max   adjustment std   firing duration
    pco              14 / 4 / 30 deg          1.0 deg          2 s
    reconfiguration  25 / 10 / 90 deg         2.0 deg          4 s
    ato              8 / 3 / 20 deg           0.5 deg          1 s

PCO keeps the reference's figures. A reconfiguration manoeuvre moves between formations: larger
and more varied thrust directions (up to the 90 deg slew of requirement AC.16), coarser first
guesses refined by larger adjustments, longer burns (more delta-v). ATO station keeping keeps
the thrust mostly along track: small shifts, small adjustments, short burns. The timing (65 s
cycle, adjustments at 55, 57, 59 s, firing at 60 s) and the torque magnitude are the same in
every phase; the torque magnitude 0.05 mN m (ASSUMPTION) is a 40 mN cold-gas thrust with its
line 1.25 mm off the centre of mass.

Randomness (adcs.core.noise, stream STREAM): every draw is a uniform keyed by the member's noise key
and a counter, so member k of a batch draws what its single run draws and one element's draws
do not move when another setting changes: shift of cycle c counters 2 c (theta) and 2 c + 1
(w); adjustment j of cycle c ADJUST_COUNTER + 2 (c MAX_ADJUSTMENTS + j) (+1 for w); firing c
FIRING_COUNTER + c (direction). Everything is computed once in Python before flight,
vectorised over members; the sequence over cycles is a loop (each vector turns the previous).

Outputs: :class:`ThrustSchedule` (times (K,), thrust_i (N, K, 3)) for the thrust-vector target
law (adcs.fsw.guidance), :class:`ThrusterFirings` (times (F,), torque_b_n_m (N, F, 3), durations (F,))
to merge into the scheduled external torque (:func:`add_firings`), and after flight
:func:`thrust_events` (pointing of the thruster axis at each firing, requirement AC.17).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, field_validator, model_validator

from adcs.core import derived_cache
from adcs.core.batching import batched, shared
from adcs.core.loader import ConfigModel, FieldError
from adcs.core.noise import uniform
from adcs.core.units import DEG, MILLI

__all__ = [
    "STREAM", "PHASES", "PHASE_PRESETS", "ThrustGuidanceConfig", "GeneratorSettings", "ThrustSchedule",
    "ThrusterFirings", "ThrustEvent", "generate", "thrust_guidance_from_config", "add_firings", "thrust_events",
    "body_x_inertial", "shift_location_deg", "thrust_in_force",
]

STREAM = 6001  # noise stream of the formation-flying target generator (adcs.core.noise)
ADJUST_COUNTER = 1 << 60  # + 2 (c MAX_ADJUSTMENTS + j) (+ 1)
FIRING_COUNTER = 1 << 61  # + c
MAX_ADJUSTMENTS = 64

Vector3 = tuple[float, float, float]
Phase = Literal["pco", "reconfiguration", "ato"]
PHASES: tuple[str, ...] = ("pco", "reconfiguration", "ato")

#: the phase-dependent settings (module docstring), in the configuration's units; ASSUMPTIONS
#: except the PCO shift mean (reference section 10: average shift about 14 deg)
PHASE_PRESETS: dict[str, dict[str, float]] = {
    "pco": {"shift_mean_deg": 14.0, "shift_std_deg": 4.0, "shift_max_deg": 30.0,
            "adjustment_std_deg": 1.0, "firing_duration_s": 2.0},
    "reconfiguration": {"shift_mean_deg": 25.0, "shift_std_deg": 10.0, "shift_max_deg": 90.0,
                        "adjustment_std_deg": 2.0, "firing_duration_s": 4.0},
    "ato": {"shift_mean_deg": 8.0, "shift_std_deg": 3.0, "shift_max_deg": 20.0,
            "adjustment_std_deg": 0.5, "firing_duration_s": 1.0},
}


# ---------------------------------------------------------------------------------------------
# Schema and resolved settings.
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GeneratorSettings:
    """Every setting of the generator, resolved from the phase preset, SI (rad, s, N m)."""

    phase: str
    cycle_s: float
    start_time_s: float
    shift_mean_rad: float
    shift_std_rad: float
    shift_min_rad: float
    shift_max_rad: float
    adjustment_times_s: tuple[float, ...]  # offsets within the cycle
    adjustment_std_rad: float
    firing_time_s: float  # offset within the cycle
    firing_duration_s: float
    firing_torque_n_m: float
    torque_direction: str  # "random" | "fixed"
    torque_axis_b: tuple[float, float, float]  # unit; used when fixed


#: settings the members of one batch may each have their own of (Monte Carlo dispersions of the
#: shift sizes and the firing jolt): :func:`stack_settings` makes them (N,) arrays and one
#: :func:`generate` call serves every member, each exactly as its own call would
MEMBER_SETTINGS = ("shift_mean_rad", "shift_std_rad", "shift_min_rad", "shift_max_rad", "adjustment_std_rad", "firing_torque_n_m")


def stack_settings(per_member: list[GeneratorSettings]) -> GeneratorSettings | None:
    """Members' settings as one, those of MEMBER_SETTINGS they differ in as (N,) arrays; None if
    they differ in any other."""
    first = per_member[0]
    others = [f.name for f in fields(GeneratorSettings) if f.name not in MEMBER_SETTINGS]
    if any(getattr(s, f) != getattr(first, f) for s in per_member[1:] for f in others):
        return None
    own = {f: np.array([getattr(s, f) for s in per_member], dtype=np.float64) for f in MEMBER_SETTINGS}
    return replace(first, **{f: v for f, v in own.items() if np.any(v != v[0])})  # a setting all share stays one number


def _member_row(s: GeneratorSettings, b: int) -> GeneratorSettings:
    """Member b's own settings out of stacked ones."""
    return replace(s, **{f: float(np.asarray(getattr(s, f)).reshape(-1)[b]) if np.ndim(getattr(s, f)) else getattr(s, f)
                         for f in MEMBER_SETTINGS})


def _per_member(x, ndim: int):
    """A setting against (N, ...) arrays of ``ndim`` dimensions: an (N,) array as (N, 1, ...), a number as it is."""
    return np.reshape(x, (-1,) + (1,) * (ndim - 1)) if np.ndim(x) else x


def _preset_doc(name: str, unit: str) -> str:
    return "; ".join(f"{p} {PHASE_PRESETS[p][name]:g} {unit}" for p in PHASES)


class ThrustGuidanceConfig(ConfigModel):
    """The formation-flying target generator (reference section 10; module docstring). Fields
    left out take the phase preset's value."""

    phase: Phase = Field(
        default="pco",
        description="Mission phase whose preset fills the fields left out: pco (projected circular orbit "
                    "formation), reconfiguration (manoeuvre between formations), ato (along-track orbit formation).")
    cycle_s: float = Field(default=65.0, gt=0.0, description="A new thrust vector every cycle_s (reference: 65 s).")
    start_time_s: float = Field(
        default=0.0, ge=0.0,
        description="Time of the first cycle's thrust vector. ASSUMPTION: 0, the profile runs from the start.")
    initial_thrust_i: Vector3 | None = Field(
        default=None,
        description="Inertial thrust direction before the first cycle, the first shift's origin (normalised); "
                    "absent: the body +X axis of the initial attitude.")
    shift_mean_deg: float | None = Field(
        default=None, gt=0.0,
        description="Mean angle between successive cycles' thrust vectors (reference: about 14 deg on average, "
                    f"typically 15-20 deg). Preset: {_preset_doc('shift_mean_deg', 'deg')} (ASSUMPTION except pco).")
    shift_std_deg: float | None = Field(
        default=None, ge=0.0,
        description="Scale of the normal the shift is drawn from before truncation; 0: every shift is the mean. "
                    f"ASSUMPTION, preset: {_preset_doc('shift_std_deg', 'deg')}.")
    shift_min_deg: float = Field(
        default=0.0, ge=0.0, description="Lower truncation of the shift distribution. ASSUMPTION: 0 deg.")
    shift_max_deg: float | None = Field(
        default=None, gt=0.0, le=180.0,
        description=f"Upper truncation of the shift distribution. ASSUMPTION, preset: {_preset_doc('shift_max_deg', 'deg')}.")
    adjustment_times_s: tuple[float, ...] = Field(
        default=(55.0, 57.0, 59.0),
        description="Offsets within the cycle at which an adjusted thrust vector arrives (reference: after 55 s, "
                    "three times). ASSUMPTION: 55, 57 and 59 s, so the last correction has the reference's ~5 s "
                    "before the firing.")
    adjustment_std_deg: float | None = Field(
        default=None, ge=0.0,
        description="Per-axis std of an adjustment (its angle is Rayleigh with this scale, mean 1.25 times it). "
                    f"ASSUMPTION, preset: {_preset_doc('adjustment_std_deg', 'deg')}.")
    firing_time_s: float = Field(
        default=60.0, ge=0.0,
        description="Offset within the cycle at which the thrusters fire (reference: after the adjustments). "
                    "ASSUMPTION: 60 s.")
    firing_duration_s: float | None = Field(
        default=None, gt=0.0,
        description=f"How long the firing torque acts. ASSUMPTION, preset: {_preset_doc('firing_duration_s', 's')}.")
    firing_torque_mn_m: float = Field(
        default=0.05, ge=0.0,
        description="Magnitude of the misalignment torque during a firing (reference: firings jolt the attitude, "
                    "no figure). ASSUMPTION: 0.05 mN m, a 40 mN cold-gas thrust with its line 1.25 mm off the "
                    "centre of mass.")
    torque_direction: Literal["random", "fixed"] = Field(
        default="random",
        description="random: a new direction per firing and member, uniform perpendicular to body +X "
                    "(ASSUMPTION: the thrust is along +X, so its misalignment torque is perpendicular to it); "
                    "fixed: torque_axis_b every time.")
    torque_axis_b: Vector3 = Field(
        default=(0.0, 1.0, 0.0),
        description="Body direction of the firing torque when torque_direction is fixed (normalised). "
                    "ASSUMPTION: +Y.")

    @field_validator("initial_thrust_i", "torque_axis_b")
    @classmethod
    def _direction(cls, v):
        if v is not None and not 1e-12 <= math.sqrt(sum(c * c for c in v)) <= 1e150:
            raise ValueError(f"must be a non-zero vector of moderate length (1e-12 to 1e150), got {list(v)}")
        return v

    @field_validator("adjustment_times_s")
    @classmethod
    def _ascending(cls, v):
        if len(v) > MAX_ADJUSTMENTS:
            raise ValueError(f"at most {MAX_ADJUSTMENTS} adjustments per cycle, got {len(v)}")
        if any(b <= a for a, b in zip(v, v[1:])) or any(t <= 0.0 for t in v):
            raise ValueError(f"adjustment_times_s={list(v)} must be positive and strictly ascending")
        return v

    @model_validator(mode="after")
    def _consistent(self):
        s = self.settings()
        deg = 1.0 / DEG
        if not s.shift_min_rad < s.shift_max_rad:
            raise FieldError(("shift_min_deg",), f"shift_min_deg={s.shift_min_rad * deg:g} must be below "
                             f"shift_max_deg={s.shift_max_rad * deg:g}")
        if not s.shift_min_rad < s.shift_mean_rad < s.shift_max_rad:
            raise FieldError(("shift_mean_deg",), f"shift_mean_deg={s.shift_mean_rad * deg:g} must lie strictly between "
                             f"shift_min_deg={s.shift_min_rad * deg:g} and shift_max_deg={s.shift_max_rad * deg:g}")
        if s.adjustment_times_s and s.adjustment_times_s[-1] >= s.cycle_s:
            raise FieldError(("adjustment_times_s",), f"adjustment_times_s={list(s.adjustment_times_s)} must lie "
                             f"within the cycle (cycle_s={s.cycle_s:g})")
        if s.adjustment_times_s and s.adjustment_times_s[-1] >= s.firing_time_s:
            raise FieldError(("adjustment_times_s",), f"adjustment_times_s={list(s.adjustment_times_s)} must come before "
                             f"the firing (firing_time_s={s.firing_time_s:g}): the adjustments refine the vector it fires along")
        if s.firing_time_s + s.firing_duration_s > s.cycle_s * (1 + 1e-12):
            raise FieldError(("firing_time_s",), f"the firing (firing_time_s={s.firing_time_s:g} + firing_duration_s="
                             f"{s.firing_duration_s:g}) must end within the cycle (cycle_s={s.cycle_s:g})")
        return self

    def settings(self) -> GeneratorSettings:
        """The resolved settings, SI: each field left out takes the phase preset's value."""
        preset = PHASE_PRESETS[self.phase]
        pick = lambda name: preset[name] if getattr(self, name) is None else getattr(self, name)  # noqa: E731
        axis = np.asarray(self.torque_axis_b, dtype=float)
        return GeneratorSettings(
            phase=self.phase,
            cycle_s=float(self.cycle_s),
            start_time_s=float(self.start_time_s),
            shift_mean_rad=pick("shift_mean_deg") * DEG,
            shift_std_rad=pick("shift_std_deg") * DEG,
            shift_min_rad=self.shift_min_deg * DEG,
            shift_max_rad=pick("shift_max_deg") * DEG,
            adjustment_times_s=tuple(float(t) for t in self.adjustment_times_s),
            adjustment_std_rad=pick("adjustment_std_deg") * DEG,
            firing_time_s=float(self.firing_time_s),
            firing_duration_s=float(pick("firing_duration_s")),
            firing_torque_n_m=self.firing_torque_mn_m * MILLI,
            torque_direction=self.torque_direction,
            torque_axis_b=tuple(float(c) for c in axis / np.linalg.norm(axis)),
        )


# ---------------------------------------------------------------------------------------------
# Outputs.
# ---------------------------------------------------------------------------------------------


class ThrustSchedule(NamedTuple):
    """Commanded thrust directions, piecewise constant from each row's time."""

    times_s: np.ndarray  # (K,) ascending, shared by the batch
    thrust_i: np.ndarray  # (N, K, 3) unit, inertial
    row_kind: np.ndarray  # (K,) int: 0 a new cycle's vector, j >= 1 the j-th adjustment


class ThrusterFirings(NamedTuple):
    """Thruster firings: a body torque torque_b_n_m[n, f] over [times_s[f], times_s[f] + durations_s[f])."""

    times_s: np.ndarray  # (F,) ascending, shared by the batch
    torque_b_n_m: np.ndarray  # (N, F, 3)
    durations_s: np.ndarray  # (F,)


class ThrustEvent(NamedTuple):
    """One firing of one member: the commanded thrust direction, the body +X axis (both inertial,
    unit) and the angle between them (rad), at the start of the firing."""

    time_s: float
    thrust_i: np.ndarray  # (3,)
    body_x_i: np.ndarray  # (3,)
    pointing_error_rad: float


# ---------------------------------------------------------------------------------------------
# Generation.
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _uniforms_into(keys, stream, counters, out):
    """out[n, j] = uniform(keys[n], stream, counters[j]) (adcs.core.noise)."""
    for n in range(keys.shape[0]):
        for j in range(counters.shape[0]):
            out[n, j] = uniform(keys[n], stream, counters[j])


def _uniforms(keys: np.ndarray, counters) -> np.ndarray:
    counters = np.asarray(counters, dtype=np.uint64).reshape(-1)
    out = np.empty((keys.shape[0], counters.size))
    _uniforms_into(np.ascontiguousarray(keys, dtype=np.uint64), np.uint64(STREAM), counters, out)
    return out


def shift_location_deg(mean_deg: float, std_deg: float, min_deg: float, max_deg: float) -> float:
    """Location of the normal (scale std_deg) whose truncation to [min_deg, max_deg] has mean
    mean_deg (min_deg < mean_deg < max_deg)."""
    from scipy.optimize import brentq  # here: scipy.stats and optimize cost 0.5 s to import, needed only with guidance
    from scipy.stats import truncnorm

    if std_deg == 0.0:
        return mean_deg

    def mean_minus_target(loc):
        a, b = (min_deg - loc) / std_deg, (max_deg - loc) / std_deg
        return truncnorm.mean(a, b, loc=loc, scale=std_deg) - mean_deg

    span = max_deg - min_deg
    return float(brentq(mean_minus_target, min_deg - span - 10 * std_deg, max_deg + span + 10 * std_deg, xtol=1e-12))


def _shift_angles(s: GeneratorSettings, u: np.ndarray) -> np.ndarray:
    """theta (rad) from uniforms u (N, C) by the inverse CDF of the truncated normal (with
    members' own shift settings: row by row, each as its own call computes it). A single run's
    angles are kept in the set-up cache (adcs.core.derived_cache): its warm run does not import
    scipy.stats (0.5 s) nor solve for the location; a batch's rows, a campaign's, are computed."""
    shift = ("shift_mean_rad", "shift_std_rad", "shift_min_rad", "shift_max_rad")
    if any(np.ndim(getattr(s, f)) for f in shift):
        return np.concatenate([_truncated_normal_angles(_member_row(s, b), u[b:b + 1]) for b in range(u.shape[0])])
    if u.shape[0] == 1:
        return derived_cache.cached("shift_angles", (*(getattr(s, f) for f in shift), u),
                                    lambda: _truncated_normal_angles(s, u))
    return _truncated_normal_angles(s, u)


def _truncated_normal_angles(s: GeneratorSettings, u: np.ndarray) -> np.ndarray:
    """:func:`_shift_angles` computed, for one set of shift settings."""
    from scipy.stats import truncnorm

    mean, std = s.shift_mean_rad / DEG, s.shift_std_rad / DEG
    lo, hi = s.shift_min_rad / DEG, s.shift_max_rad / DEG
    if std == 0.0:
        return np.full(u.shape, s.shift_mean_rad)
    loc = shift_location_deg(mean, std, lo, hi)
    return truncnorm.ppf(u, (lo - loc) / std, (hi - loc) / std, loc=loc, scale=std) * DEG


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for rows of (N, 3): np.cross's own products and differences (the same bits),
    without its axis handling, which cost most of a small batch's generation time."""
    a0, a1, a2, b0, b1, b2 = a[:, 0], a[:, 1], a[:, 2], b[:, 0], b[:, 1], b[:, 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _turn(t: np.ndarray, angle: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """cos(angle) t + sin(angle) w, w = cos(psi) p1 + sin(psi) p2 with (p1, p2, t) right-handed
    orthonormal; p1 from the inertial axis least aligned with t (rows of (N, 3))."""
    helper = np.eye(3)[np.argmin(np.abs(t), axis=-1)]
    p1 = _unit(_cross(t, helper))
    p2 = _cross(t, p1)
    w = np.cos(psi)[:, None] * p1 + np.sin(psi)[:, None] * p2
    return _unit(np.cos(angle)[:, None] * t + np.sin(angle)[:, None] * w)


def body_x_inertial(q_bi) -> np.ndarray:
    """Body +X in inertial axes, C_bi^T x = the first row of C(q_bi), batched (..., 4) -> (..., 3)."""
    q = np.asarray(q_bi, dtype=np.float64)
    e1, e2, e3, eta = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([eta * eta + e1 * e1 - e2 * e2 - e3 * e3, 2.0 * (e1 * e2 + eta * e3), 2.0 * (e1 * e3 - eta * e2)], -1)


def generate(
    settings: GeneratorSettings, member_keys, duration_s: float, initial_thrust_i, *, first_cycle: int = 0,
    whole_cycles: bool = False,
) -> tuple[ThrustSchedule, ThrusterFirings]:
    """The thrust-vector schedule and the firings of the cycles that start before ``duration_s``
    (``whole_cycles``: that also end by it), for the members with noise keys ``member_keys`` (N,)
    (adcs.core.noise.member_keys), each starting from its row of ``initial_thrust_i`` ((N, 3) or (3,),
    normalised here). ``first_cycle``: the number of the first cycle in the draws' counters (a
    later phase of a mission continues the count, so its draws are its own)."""
    s = settings
    keys = np.atleast_1d(np.asarray(member_keys, dtype=np.uint64))
    n = keys.shape[0]
    t_prev = _unit(np.array(np.broadcast_to(np.asarray(initial_thrust_i, dtype=np.float64), (n, 3))))
    span = (duration_s - s.start_time_s) / s.cycle_s
    n_cycles = max(0, int(math.floor(span + 1e-9) if whole_cycles else math.ceil(span - 1e-12)))
    n_adj = len(s.adjustment_times_s)
    cycles = np.arange(first_cycle, first_cycle + n_cycles, dtype=np.uint64)
    # draws, (N, C) each; counters as in the module docstring
    u_shift = _uniforms(keys, 2 * cycles)
    u_axis = _uniforms(keys, 2 * cycles + 1)
    j = np.arange(n_adj, dtype=np.uint64)
    adj_counter = np.uint64(ADJUST_COUNTER) + 2 * (cycles[:, None] * np.uint64(MAX_ADJUSTMENTS) + j[None, :])
    u_adj = _uniforms(keys, adj_counter).reshape(n, n_cycles, n_adj)
    u_adj_axis = _uniforms(keys, adj_counter + 1).reshape(n, n_cycles, n_adj)
    theta = _shift_angles(s, u_shift)
    delta = _per_member(s.adjustment_std_rad, 3) * np.sqrt(-2.0 * np.log(u_adj))

    rows = 1 + n_adj
    thrust = np.empty((n, n_cycles * rows, 3))
    for c in range(n_cycles):
        t_prev = _turn(t_prev, theta[:, c], 2.0 * np.pi * u_axis[:, c])
        thrust[:, c * rows] = t_prev
        for a in range(n_adj):
            t_prev = _turn(t_prev, delta[:, c, a], 2.0 * np.pi * u_adj_axis[:, c, a])
            thrust[:, c * rows + 1 + a] = t_prev
    t_c = s.start_time_s + np.arange(n_cycles) * s.cycle_s
    offsets = np.concatenate([[0.0], np.asarray(s.adjustment_times_s, dtype=float)])
    times = (t_c[:, None] + offsets[None, :]).reshape(-1)
    kind = np.tile(np.arange(rows), n_cycles)

    if s.torque_direction == "random":
        psi = 2.0 * np.pi * _uniforms(keys, np.uint64(FIRING_COUNTER) + cycles)
        direction = np.stack([np.zeros_like(psi), np.cos(psi), np.sin(psi)], axis=-1)
    else:
        direction = np.broadcast_to(np.asarray(s.torque_axis_b, dtype=float), (n, n_cycles, 3))
    firings = ThrusterFirings(
        times_s=shared(t_c + s.firing_time_s),
        torque_b_n_m=np.array(_per_member(s.firing_torque_n_m, 3) * direction, dtype=np.float64, order="C").reshape(n, n_cycles, 3),
        durations_s=shared(np.full(n_cycles, s.firing_duration_s)),
    )
    return ThrustSchedule(shared(times), np.ascontiguousarray(thrust), kind), firings


def generate_phases(
    phases: list[GeneratorSettings], member_keys, duration_s: float, initial_thrust_i
) -> tuple[ThrustSchedule, ThrusterFirings]:
    """Mission phases back to back: phase i flies the whole cycles that fit between its
    start_time_s and the next phase's (the last: the cycles that start before ``duration_s``),
    each continuing from the previous phase's last thrust vector and its cycle count."""
    schedules, firings, start, first = [], [], initial_thrust_i, 0
    for i, phase in enumerate(phases):
        last = i == len(phases) - 1
        end = duration_s if last else phases[i + 1].start_time_s
        schedule, fired = generate(phase, member_keys, end, start, first_cycle=first, whole_cycles=not last)
        schedules.append(schedule)
        firings.append(fired)
        first += fired.times_s.size
        if schedule.times_s.size:
            start = schedule.thrust_i[:, -1]
    return (
        ThrustSchedule(shared(np.concatenate([x.times_s for x in schedules])),
                       np.ascontiguousarray(np.concatenate([x.thrust_i for x in schedules], axis=1)),
                       np.concatenate([x.row_kind for x in schedules])),
        ThrusterFirings(shared(np.concatenate([f.times_s for f in firings])),
                        np.ascontiguousarray(np.concatenate([f.torque_b_n_m for f in firings], axis=1)),
                        shared(np.concatenate([f.durations_s for f in firings]))),
    )


def thrust_guidance_from_config(
    cfg: ThrustGuidanceConfig | list[ThrustGuidanceConfig], member_keys, duration_s: float, q_initial_bi,
    per_member: list[ThrustGuidanceConfig] | None = None,
) -> tuple[ThrustSchedule, ThrusterFirings]:
    """:func:`generate` (a list of sections: :func:`generate_phases`) from the validated
    configuration; the first shift starts from the first section's ``initial_thrust_i`` or,
    absent, from the body +X axis of the initial attitude q_initial_bi ((4,) or (N, 4)).
    ``per_member``: each member's own one-section configuration, differing from ``cfg`` only in
    MEMBER_SETTINGS (:func:`stack_settings`; ValueError otherwise)."""
    sections = cfg if isinstance(cfg, list) else [cfg]
    n = np.atleast_1d(np.asarray(member_keys)).shape[0]
    if sections[0].initial_thrust_i is not None:
        start = batched(sections[0].initial_thrust_i, n)
    else:
        start = np.array(np.broadcast_to(body_x_inertial(q_initial_bi), (n, 3)))
    if isinstance(cfg, list):
        return generate_phases([c.settings() for c in sections], member_keys, duration_s, start)
    settings = cfg.settings()
    if per_member is not None:
        settings = stack_settings([c.settings() for c in per_member])
        if settings is None or per_member[0].initial_thrust_i != cfg.initial_thrust_i:
            raise ValueError("the members' generators differ in more than their shift sizes and firing torque")
    return generate(settings, member_keys, duration_s, start)


# ---------------------------------------------------------------------------------------------
# Merging into the external-torque schedule; post-flight events.
# ---------------------------------------------------------------------------------------------


def _in_force(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the row in force at each t (last times[i] <= t, with adcs.core.schedule's 1e-9 s
    tolerance), -1 before the first row."""
    return np.searchsorted(times, np.asarray(t) + 1e-9, side="right") - 1


def add_firings(times_s, torque_b_n_m, firings: ThrusterFirings) -> tuple[np.ndarray, np.ndarray]:
    """A piecewise-constant torque schedule (times (E,), torque (N, E, 3), each row in force
    from its time, zero before the first; the row format of adcs.environment.stage.ExternalTorque)
    with the firings added: rows at every original time and every firing start and end, each
    the original torque in force there plus the firings burning there (overlaps add)."""
    times_s = np.asarray(times_s, dtype=np.float64)
    torque = np.asarray(torque_b_n_m, dtype=np.float64)
    if firings.times_s.size == 0:
        return shared(times_s), np.array(torque, order="C")
    starts, ends = firings.times_s, firings.times_s + firings.durations_s
    grid = np.unique(np.concatenate([times_s, starts, ends]))
    index = _in_force(times_s, grid)
    merged = np.where((index >= 0)[None, :, None], torque[:, np.maximum(index, 0)], 0.0)
    burning = (starts[None, :] <= grid[:, None] + 1e-9) & (grid[:, None] + 1e-9 < ends[None, :])  # (G, F)
    merged = merged + np.einsum("gf,nfk->ngk", burning.astype(float), firings.torque_b_n_m)
    return shared(grid), np.array(merged, order="C")


def thrust_in_force(t_s, thrust_times_s, thrust_i) -> np.ndarray:
    """(N, T, 3) the commanded thrust vector in force at each time of t_s (NaN before the first row)."""
    rows = _in_force(np.asarray(thrust_times_s, dtype=np.float64), np.asarray(t_s, dtype=np.float64))
    thrust_i = np.asarray(thrust_i, dtype=np.float64)
    return np.where((rows >= 0)[None, :, None], thrust_i[:, np.maximum(rows, 0)], np.nan)


def thrust_events(t_s, firings: ThrusterFirings, thrust_times_s, thrust_i, q_bi) -> list[list[ThrustEvent]]:
    """Per member, one :class:`ThrustEvent` per firing that starts within the recorded grid
    t_s (T,): the commanded thrust vector in force at the firing (rows (K,), (N, K, 3); NaN
    before the first row), the true body +X axis from q_bi (N, T, 4) and the angle between them.
    Between grid samples the body axis is interpolated linearly and normalised (exact on the
    grid; the generator's firings fall on it when the cycle times are multiples of the frame)."""
    t_s = np.asarray(t_s, dtype=np.float64)
    q = np.asarray(q_bi, dtype=np.float64)
    n = q.shape[0]
    t_f = np.asarray(firings.times_s, dtype=np.float64)
    t_f = t_f[(t_f >= t_s[0] - 1e-9) & (t_f <= t_s[-1] + 1e-9)]
    k = np.clip(np.searchsorted(t_s, t_f + 1e-9, side="right") - 1, 0, t_s.size - 1)
    k1 = np.minimum(k + 1, t_s.size - 1)
    span = t_s[k1] - t_s[k]
    w = np.where(span > 0.0, (t_f - t_s[k]) / np.where(span > 0.0, span, 1.0), 0.0)
    w = np.where(np.abs(t_f - t_s[k]) <= 1e-9, 0.0, w)
    x = _unit((1.0 - w)[None, :, None] * body_x_inertial(q[:, k]) + w[None, :, None] * body_x_inertial(q[:, k1]))
    rows = _in_force(np.asarray(thrust_times_s, dtype=np.float64), t_f)
    thrust_i = np.asarray(thrust_i, dtype=np.float64)
    cmd = np.where((rows >= 0)[None, :, None], thrust_i[:, np.maximum(rows, 0)] if thrust_i.shape[1] else np.nan, np.nan)
    cmd = cmd / np.linalg.norm(cmd, axis=-1, keepdims=True)
    angle = np.arctan2(np.linalg.norm(np.cross(cmd, x), axis=-1), np.sum(cmd * x, axis=-1))  # (N, F)
    return [
        [ThrustEvent(float(t_f[f]), cmd[m, f], x[m, f], float(angle[m, f])) for f in range(t_f.size)]
        for m in range(n)
    ]
