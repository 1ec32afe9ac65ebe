"""Attitude controller design: the four methods of GNB ADCS reference section 7.

Conventions: SI units, quaternions scalar-last [e1 e2 e3 eta]; the attitude error state is the
vector part e of the error quaternion q_bt (e ~ theta/2 * axis for small angles), p its
integral. Every design returns a ControllerDesign whose gains enter the control law, evaluated
once per control period T and held by a zero-order hold (ZOH),

    u_b = -(K_w w + K_e e + K_i p),    p_{k+1} = p_k + T e_k       (K_i = 0 except for PID),

w the body rate relative to the target frame (adcs.fsw.control).

The plant linearised at w = 0, q = [0 0 0 1] (linearised_plant), x = [w; e], is
    A = [[I^-1 h_s^x, 0], [1/2 * 1, 0]],   B = [[I^-1], [0]]    (h_s: wheel momentum bias),
discretised with a ZOH at T to (Ad, Bd); with the integral states, x = [w; e; p] and
    Ad_p = [[Ad, 0], [[0, T 1], 1]],   Bd_p = [[Bd], [0]].

Methods (design_pd, design_pid, design_lqr, design_butterworth):
- pd, the source's choice: per axis, x = [w; phi], phi = theta/2, the poles of the second-order
  time-domain specs placed in the z-plane; K_w, K_e diagonal.
- pid (BRITE): per axis, x = [w; phi; p], the PD poles plus a real integral pole.
- lqr: discrete LQR on the full 6-state plant; K_w, K_e full.
- butterworth: the spec pole pair plus four Butterworth poles, placed on the full plant (MIMO).
Every design uses the zero-bias plant (h_s = 0) unless asked otherwise (the source found the
zero-bias design flown on biased wheels better than designs for the biased plant). The closed
loop is always evaluated on the full plant, full inertia with its products of inertia, both
with the given wheel bias momentum and with zero bias.

Import cost and the design cache: scipy.signal (place_poles, cont2discrete, buttap) costs about
0.6 s to import on the reference 2-core machine (it brings scipy.stats, interpolate, optimize
and more), a third of a warm run's wall time, so it is imported only inside the functions that
call it (scipy.linalg stays at the top: numba imports it anyway to find BLAS), and the flight
software asks for its design through cached_design (adcs.fsw.control), which keeps every design
it computes in the set-up cache beside the compiled kernels (adcs.core.derived_cache: keyed by the
method, every input exactly and the numpy, scipy and adcs source versions): a run of an
unchanged design loads it in well under a millisecond and imports no scipy.signal. Chosen over
a closed-form per-axis placement for the PD and PID designs (textbook for the double
integrator, but it agrees with place_poles only to round-off): scipy stays the one
implementation of every method (house rule: the field's libraries, not hand-written copies),
and a cached design is scipy's result bit for bit, so a run flies the same gains whether its
design was cached or not. A cold cache, or a design not made before, pays the import once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from adcs.core import derived_cache
from adcs.core.attitude import cross_matrix

_SOURCE = "GNB ADCS reference section 7"


def _require_positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name}={value!r}: expected a finite value > 0")


def _require_overshoot(overshoot_pct: float) -> None:
    if not (np.isfinite(overshoot_pct) and 0 < overshoot_pct < 100):
        raise ValueError(f"overshoot_pct={overshoot_pct!r}: expected 0 < overshoot_pct < 100 (percent)")


def _require_spread(axis_spread: float) -> None:
    if not (0 <= axis_spread < 0.5):
        raise ValueError(f"axis_spread={axis_spread!r}: expected 0 <= axis_spread < 0.5")


def _sorted_poles(poles) -> np.ndarray:
    """Poles by ascending real part, a conjugate pair +imag first."""
    return np.array(sorted(np.asarray(poles, dtype=complex), key=lambda p: (round(p.real, 12), -p.imag)))


def second_order_from_specs(settling_time_s: float, overshoot_pct: float) -> tuple[float, float]:
    """Damping ratio and natural frequency of a standard second-order system from its specs.

    OS = 100 exp(-zeta pi / sqrt(1 - zeta^2)), inverted in closed form:
        zeta = -ln(OS/100) / sqrt(pi^2 + ln^2(OS/100));
    2 % settling time Ts ~ 4 / (zeta omega_n), so omega_n = 4 / (zeta Ts).
    Returns (zeta, omega_n [rad/s]).

    source: GNB ADCS reference section 7
    """
    _require_positive("settling_time_s", settling_time_s)
    _require_overshoot(overshoot_pct)
    log_os = np.log(overshoot_pct / 100.0)
    zeta = -log_os / np.hypot(np.pi, log_os)
    return float(zeta), float(4.0 / (zeta * settling_time_s))


def continuous_poles(zeta: float, omega_n: float) -> np.ndarray:
    """Roots of s^2 + 2 zeta omega_n s + omega_n^2: s = -zeta wn +/- wn sqrt(zeta^2 - 1).

    Returned as a (2,) complex array, +imag first.

    source: GNB ADCS reference section 7
    """
    return _sorted_poles(np.roots([1.0, 2.0 * zeta * omega_n, omega_n**2]))


def discrete_poles(zeta: float, omega_n: float, period_s: float) -> np.ndarray:
    """Discrete-time images of the continuous poles under sampling at T: z = exp(s T).

    source: GNB ADCS reference section 7
    """
    _require_positive("period_s", period_s)
    return np.exp(continuous_poles(zeta, omega_n) * period_s)


def butterworth_poles(order: int, omega_n: float) -> np.ndarray:
    """Poles lambda = wn p of the Butterworth polynomial of ``order`` scaled to wn [rad/s].

    p are the roots of the normalised Butterworth polynomial (|p| = 1, left half-plane),
    p_k = exp(j pi (2k + n - 1) / (2n)), k = 1..n; the reference's p = lambda / wn.

    source: GNB ADCS reference section 7
    """
    from scipy import signal  # here: see "Import cost" in the module docstring

    return _sorted_poles(omega_n * signal.buttap(order)[1])


def _zoh(a, b, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy import signal  # here: see "Import cost" in the module docstring

    n, m = b.shape
    ad, bd, *_ = signal.cont2discrete((a, b, np.eye(n), np.zeros((n, m))), period_s, method="zoh")
    return ad, bd


def _place_poles(ad, bd, poles) -> np.ndarray:
    """K with eig(Ad - Bd K) = poles (scipy.signal.place_poles)."""
    from scipy import signal  # here: see "Import cost" in the module docstring

    return signal.place_poles(ad, bd, poles).gain_matrix


def _with_integral(ad, bd, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """[w; e] -> [w; e; p] with p_{k+1} = p_k + T e_k (e: the second half of the state)."""
    n, m = bd.shape
    h = n // 2
    a = np.zeros((n + h, n + h))
    a[:n, :n] = ad
    a[n:, h:n] = period_s * np.eye(h)
    a[n:, n:] = np.eye(h)
    return a, np.vstack([bd, np.zeros((h, m))])


def _axis_plant(inertia_kg_m2: float, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of the single-axis plant x = [w; phi], phi = theta/2."""
    return _zoh(np.array([[0.0, 0.0], [0.5, 0.0]]), np.array([[1.0 / inertia_kg_m2], [0.0]]), period_s)


def design_axis_pd(
    inertia_kg_m2: float, settling_time_s: float, overshoot_pct: float, period_s: float
) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Discrete PD gains for one axis by z-plane pole placement.

    Plant x = [w; phi]: A_minor = [[0, 0], [0.5, 0]], B_minor = [[1/I], [0]], discretised with a
    zero-order hold at T; the poles z = exp(s T) of the spec second-order system
    (second_order_from_specs) are placed with u = -K x, K = [Kd, Kp], eig(Ad - Bd K) = z.
    Returns (Kd [N m s], Kp [N m], requested_z_poles (2,), achieved_z_poles (2,)).

    source: GNB ADCS reference section 7
    """
    _require_positive("inertia_kg_m2", inertia_kg_m2)
    _require_positive("period_s", period_s)
    requested = discrete_poles(*second_order_from_specs(settling_time_s, overshoot_pct), period_s)
    ad, bd = _axis_plant(inertia_kg_m2, period_s)
    gain = _place_poles(ad, bd, requested)
    achieved = _sorted_poles(linalg.eigvals(ad - bd @ gain))
    return float(gain[0, 0]), float(gain[0, 1]), requested, achieved


def design_axis_pid(
    inertia_kg_m2: float, settling_time_s: float, overshoot_pct: float, period_s: float, integral_pole_factor: float
) -> tuple[float, float, float, np.ndarray, np.ndarray]:
    """Discrete PID gains for one axis by z-plane pole placement on the augmented plant.

    x = [w; phi; p], p_{k+1} = p_k + T phi_k: Ad_p = [[Ad, 0], [[0, T], 1]], Bd_p = [[Bd], [0]]
    (Ad, Bd of design_axis_pd). Poles: the spec pair z = exp(s T) and the integral pole
    z_i = exp(f Re(s) T), f = integral_pole_factor (f = 1: |z_i| = |z| of the pair, "near the
    real part of the PD poles"). u = -K x, K = [Kd, Kp, Ki].
    Returns (Kd [N m s], Kp [N m], Ki [N m/s], requested_z_poles (3,), achieved_z_poles (3,)).

    source: GNB ADCS reference section 7
    """
    _require_positive("inertia_kg_m2", inertia_kg_m2)
    _require_positive("period_s", period_s)
    _require_positive("integral_pole_factor", integral_pole_factor)
    zeta, omega_n = second_order_from_specs(settling_time_s, overshoot_pct)
    s_integral = -integral_pole_factor * zeta * omega_n
    requested = _sorted_poles(np.append(discrete_poles(zeta, omega_n, period_s), np.exp(s_integral * period_s)))
    ad, bd = _with_integral(*_axis_plant(inertia_kg_m2, period_s), period_s)
    gain = _place_poles(ad, bd, requested)
    achieved = _sorted_poles(linalg.eigvals(ad - bd @ gain))
    return float(gain[0, 0]), float(gain[0, 1]), float(gain[0, 2]), requested, achieved


def linearised_plant(inertia_b, wheel_bias_momentum_b=None) -> tuple[np.ndarray, np.ndarray]:
    """Full plant linearised about w = 0, q = [0 0 0 1], state x = [w; e], input u_b:

    I dw/dt + w x (I w + h_s) = u  ->  I dw/dt = h_s x w + u,   de/dt = w / 2, so
        A = [[I^-1 h_s^x, 0], [1/2 * 1, 0]],   B = [[I^-1], [0]]   (h_s = 0 if None).

    source: GNB ADCS reference section 7
    """
    inv_i = linalg.inv(np.asarray(inertia_b, dtype=float))
    h_s = np.zeros(3) if wheel_bias_momentum_b is None else wheel_bias_momentum_b
    a = np.zeros((6, 6))
    a[:3, :3] = inv_i @ cross_matrix(h_s)
    a[3:, :3] = 0.5 * np.eye(3)
    return a, np.vstack([inv_i, np.zeros((3, 3))])


def discrete_plant(inertia_b, wheel_bias_momentum_b, period_s: float, *, integral: bool = False):
    """(Ad, Bd): linearised_plant under a ZOH at T; with ``integral``, the states [w; e; p]."""
    ad, bd = _zoh(*linearised_plant(inertia_b, wheel_bias_momentum_b), period_s)
    return _with_integral(ad, bd, period_s) if integral else (ad, bd)


def pole_metrics(z_poles, period_s: float) -> dict[str, np.ndarray]:
    """Per discrete pole z: magnitude |z|, continuous equivalent s = log(z)/T, natural
    frequency omega_n = |s|, damping zeta = -Re(s)/|s| and the 2 % settling estimate
    4/(zeta wn) = -4/Re(s).

    source: GNB ADCS reference section 7
    """
    z = np.asarray(z_poles, dtype=complex)
    s = np.log(z) / period_s
    return {
        "magnitude": np.abs(z),
        "s_poles": s,
        "omega_n_rad_s": np.abs(s),
        "zeta": -s.real / np.abs(s),
        "settling_time_s": -4.0 / s.real,
    }


def _plain(v):
    """JSON-friendly: arrays as lists, complex numbers as [re, im]."""
    a = np.asarray(v)
    if np.iscomplexobj(a):
        return np.stack([a.real, a.imag], axis=-1).tolist()
    return a.tolist()


def _text(v) -> str:
    a = np.asarray(v)
    if a.ndim == 0:
        return f"{a.item():g}" if a.dtype.kind in "fi" else str(a.item())
    return np.array2string(a, precision=6, max_line_width=100, separator=" ").replace("\n", "\n" + " " * 26)


_METHOD_TITLES = {
    "pd": "discrete PD by per-axis pole placement from time-domain specs",
    "pid": "discrete PID by per-axis pole placement (PD poles from the specs, integral pole)",
    "lqr": "discrete LQR on the full linearised plant",
    "butterworth": "spec pole pair + Butterworth poles placed on the full linearised plant",
}


@dataclass(frozen=True)
class ControllerDesign:
    """One controller design, any method: gains, requested poles and the closed loops.

    method: "pd", "pid", "lqr" or "butterworth". Gains of u_b = -(K_w w + K_e e + K_i p):
    k_w_n_m_s, k_e_n_m, k_i_n_m_per_s, each (3, 3) (rows: torque axis, columns: state axis).
    parameters: the design inputs and the values derived from them, by name.
    requested_z_poles: (3, n) per axis for per-axis methods (pd: n = 2, pid: n = 3), (6,) for
    full-plant placement (butterworth), None for lqr (no poles are requested).
    achieved_z_poles: the closed loop on the design plant, shaped like requested_z_poles
    ((6,) for lqr). closed_loop_eigenvalues: eig(Ad - Bd K) of the full plant (6 states, 9
    with the integral) with wheel_bias_momentum_b; closed_loop_eigenvalues_zero_bias: with
    h_s = 0. stable: every eigenvalue of both closed loops lies strictly inside the unit circle.
    """

    method: str
    period_s: float
    k_w_n_m_s: np.ndarray
    k_e_n_m: np.ndarray
    k_i_n_m_per_s: np.ndarray
    parameters: dict
    requested_z_poles: np.ndarray | None
    achieved_z_poles: np.ndarray
    wheel_bias_momentum_b: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    closed_loop_eigenvalues_zero_bias: np.ndarray
    stable: bool

    def metrics(self, zero_bias: bool = False) -> dict[str, np.ndarray]:
        """pole_metrics of the full-plant closed loop (given bias, or zero bias)."""
        z = self.closed_loop_eigenvalues_zero_bias if zero_bias else self.closed_loop_eigenvalues
        return pole_metrics(z, self.period_s)

    def worst_case(self, zero_bias: bool = False) -> dict[str, float]:
        """Largest |z|, smallest damping ratio and longest settling estimate of the closed loop."""
        m = self.metrics(zero_bias)
        return {
            "max_magnitude": float(m["magnitude"].max()),
            "min_zeta": float(m["zeta"].min()),
            "max_settling_time_s": float(m["settling_time_s"].max()),
        }

    def summary(self) -> str:
        """Human-readable design review: parameters, gains, requested poles, full-plant closed loops."""
        lines = [
            f"Controller design '{self.method}': {_METHOD_TITLES[self.method]} (T = {self.period_s:g} s, ZOH; {_SOURCE})",
            "u_b = -(K_w w_err + K_e e + K_i p),  p_(k+1) = p_k + T e_k  (w_err: body rate relative to the target)",
            "design parameters:",
        ]
        lines += [f"  {name:<24}{_text(value)}" for name, value in self.parameters.items()]
        lines.append(f"{'gains':<7}{'K_w [N m s]':<38}{'K_e [N m]':<38}K_i [N m/s]")
        for r in range(3):
            row = [self.k_w_n_m_s[r], self.k_e_n_m[r], self.k_i_n_m_per_s[r]]
            lines.append(f"{'xyz'[r]:>5}  " + "   ".join(" ".join(f"{v:11.4e}" for v in g) for g in row))
        if self.requested_z_poles is not None:
            requested = np.atleast_2d(self.requested_z_poles)
            labels = "xyz" if self.requested_z_poles.ndim == 2 else "-"
            lines.append("requested z poles" + (" per axis" if labels == "xyz" else " (full plant)") + ":")
            for label, poles in zip(labels, requested):
                lines.append(f"  {label}  " + "  ".join(f"{p.real:.6f}{p.imag:+.6f}j" for p in poles))
        bias = " ".join(f"{v:.4g}" for v in self.wheel_bias_momentum_b)
        for label, zero_bias in ((f"wheel bias h_s = [{bias}] N m s", False), ("zero bias", True)):
            z = self.closed_loop_eigenvalues_zero_bias if zero_bias else self.closed_loop_eigenvalues
            m, w = self.metrics(zero_bias), self.worst_case(zero_bias)
            lines.append(f"closed loop on the full plant, {label}:")
            lines.append("   pole   Re z       Im z       |z|       zeta     wn [rad/s]   Ts [s]")
            for j in range(z.size):
                lines.append(
                    f"  {j + 1:>5} {z[j].real:9.6f} {z[j].imag:+10.6f} {m['magnitude'][j]:9.6f}"
                    f" {m['zeta'][j]:8.4f} {m['omega_n_rad_s'][j]:11.5f} {m['settling_time_s'][j]:9.2f}"
                )
            lines.append(
                f"  worst: |z| = {w['max_magnitude']:.5f}, zeta = {w['min_zeta']:.4f},"
                f" Ts = {w['max_settling_time_s']:.2f} s"
            )
        lines.append(f"stable: {self.stable}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-friendly dict: arrays as lists, complex numbers as [re, im]."""
        out = {name: _plain(getattr(self, name)) for name in self.__dataclass_fields__ if name != "parameters"}
        out["parameters"] = {name: _plain(value) for name, value in self.parameters.items()}
        out["worst_case"] = self.worst_case()
        out["worst_case_zero_bias"] = self.worst_case(zero_bias=True)
        return out


def _checked_plant(inertia_b, period_s, wheel_bias_momentum_b) -> tuple[np.ndarray, np.ndarray]:
    """(inertia (3, 3), h_s (3,)) validated; h_s = 0 if None."""
    inertia_b = np.asarray(inertia_b, dtype=float)
    if inertia_b.shape != (3, 3) or not np.allclose(inertia_b, inertia_b.T):
        raise ValueError(f"inertia_b={inertia_b.tolist()!r}: expected a symmetric 3x3 matrix [kg m^2]")
    if np.any(linalg.eigvalsh(inertia_b) <= 0):
        raise ValueError(f"inertia_b={inertia_b.tolist()!r}: expected a positive-definite matrix")
    _require_positive("period_s", period_s)
    h_s = np.zeros(3) if wheel_bias_momentum_b is None else np.asarray(wheel_bias_momentum_b, float)
    if h_s.shape != (3,) or not np.all(np.isfinite(h_s)):
        raise ValueError(f"wheel_bias_momentum_b={wheel_bias_momentum_b!r}: expected a finite (3,) vector [N m s]")
    return inertia_b, h_s


def _full_closed_loop(inertia_b, h_s, k_w, k_e, k_i, period_s) -> np.ndarray:
    """eig(Ad - Bd K) of the full plant: x = [w; e; p], K = [K_w K_e K_i] when K_i != 0, else
    x = [w; e], K = [K_w K_e]."""
    integral = bool(np.any(k_i))
    ad, bd = discrete_plant(inertia_b, h_s, period_s, integral=integral)
    gain = np.hstack([k_w, k_e, k_i] if integral else [k_w, k_e])
    return _sorted_poles(linalg.eigvals(ad - bd @ gain))


def _design(method, inertia_b, h_s, period_s, k_w, k_e, k_i, parameters, requested, achieved) -> ControllerDesign:
    eig = _full_closed_loop(inertia_b, h_s, k_w, k_e, k_i, period_s)
    eig0 = _full_closed_loop(inertia_b, np.zeros(3), k_w, k_e, k_i, period_s)
    return ControllerDesign(
        method=method,
        period_s=float(period_s),
        k_w_n_m_s=k_w,
        k_e_n_m=k_e,
        k_i_n_m_per_s=k_i,
        parameters=parameters,
        requested_z_poles=requested,
        achieved_z_poles=achieved,
        wheel_bias_momentum_b=h_s,
        closed_loop_eigenvalues=eig,
        closed_loop_eigenvalues_zero_bias=eig0,
        stable=bool(np.all(np.abs(eig) < 1) and np.all(np.abs(eig0) < 1)),
    )


def _axis_specs(settling_time_s, overshoot_pct, axis_spread) -> dict:
    """Per-axis specs: axis j (0, 1, 2) gets Ts (1 - axis_spread j) and the common OS."""
    _require_positive("settling_time_s", settling_time_s)
    _require_overshoot(overshoot_pct)
    _require_spread(axis_spread)
    ts_axes = settling_time_s * (1.0 - axis_spread * np.arange(3))
    specs = [second_order_from_specs(ts, overshoot_pct) for ts in ts_axes]
    return {
        "settling_time_s": float(settling_time_s),
        "overshoot_pct": float(overshoot_pct),
        "axis_spread": float(axis_spread),
        "axis_settling_time_s": ts_axes,
        "zeta": np.array([s[0] for s in specs]),
        "omega_n_rad_s": np.array([s[1] for s in specs]),
    }


def design_pd(
    inertia_b,
    *,
    settling_time_s: float,
    overshoot_pct: float,
    period_s: float,
    axis_spread: float,
    wheel_bias_momentum_b=None,
) -> ControllerDesign:
    """Three-axis discrete PD: per-axis pole placement, checked on the full linearised plant.

    Axis j (0, 1, 2) is designed with design_axis_pd on the diagonal inertia I_jj, overshoot OS
    and settling time Ts * (1 - axis_spread * j): the source nudges the specs ~5 % apart per
    axis to avoid repeated poles; shrinking (never stretching) Ts keeps every axis at least as
    fast as the requirement. K_w = diag(Kd), K_e = diag(Kp), K_i = 0.
    The closed loop eig(Ad - Bd K) is then evaluated on the full plant (full inertia including
    products of inertia, ZOH at T), with the given wheel bias momentum h_s [N m s, body axes]
    and with h_s = 0.

    source: GNB ADCS reference section 7
    """
    inertia_b, h_s = _checked_plant(inertia_b, period_s, wheel_bias_momentum_b)
    parameters = _axis_specs(settling_time_s, overshoot_pct, axis_spread)
    ts_axes = parameters["axis_settling_time_s"]
    axes = [design_axis_pd(inertia_b[j, j], ts_axes[j], overshoot_pct, period_s) for j in range(3)]
    return _design(
        "pd", inertia_b, h_s, period_s,
        k_w=np.diag([a[0] for a in axes]), k_e=np.diag([a[1] for a in axes]), k_i=np.zeros((3, 3)),
        parameters=parameters,
        requested=np.array([a[2] for a in axes]),
        achieved=np.array([a[3] for a in axes]),
    )


def design_pid(
    inertia_b,
    *,
    settling_time_s: float,
    overshoot_pct: float,
    period_s: float,
    axis_spread: float,
    integral_pole_factor: float,
    wheel_bias_momentum_b=None,
) -> ControllerDesign:
    """Three-axis discrete PID (BRITE): per-axis pole placement on the integral-augmented plant.

    Axis j is designed with design_axis_pid on I_jj, the specs spread as in design_pd, the
    integral pole at z_i = exp(f Re(s_j) T), f = integral_pole_factor. K_w = diag(Kd),
    K_e = diag(Kp), K_i = diag(Ki); u = -(K_w w + K_e e + K_i p), p_{k+1} = p_k + T e_k.
    The closed loop is evaluated on the full 9-state plant [w; e; p] (products of inertia,
    given bias and zero bias).

    source: GNB ADCS reference section 7
    """
    inertia_b, h_s = _checked_plant(inertia_b, period_s, wheel_bias_momentum_b)
    parameters = _axis_specs(settling_time_s, overshoot_pct, axis_spread)
    parameters["integral_pole_factor"] = float(integral_pole_factor)
    ts_axes = parameters["axis_settling_time_s"]
    axes = [design_axis_pid(inertia_b[j, j], ts_axes[j], overshoot_pct, period_s, integral_pole_factor) for j in range(3)]
    return _design(
        "pid", inertia_b, h_s, period_s,
        k_w=np.diag([a[0] for a in axes]), k_e=np.diag([a[1] for a in axes]), k_i=np.diag([a[2] for a in axes]),
        parameters=parameters,
        requested=np.array([a[3] for a in axes]),
        achieved=np.array([a[4] for a in axes]),
    )


def lqr_weights(rate_weight: float, attitude_to_rate_ratio: float, weight_nudge: float) -> tuple[np.ndarray, np.ndarray]:
    """(Q (6, 6), R (3, 3)) of the reference's LQR: R = 1, Q diagonal with
        Q_jj = rate_weight * c_j * (1 + weight_nudge * j),  c = (1, 1, 1, r, r, r),  j = 0..5,
    r = attitude_to_rate_ratio (the reference: weights on e 10x those on w, each term 1 % apart).

    source: GNB ADCS reference section 7
    """
    _require_positive("rate_weight", rate_weight)
    _require_positive("attitude_to_rate_ratio", attitude_to_rate_ratio)
    if not (np.isfinite(weight_nudge) and 0 <= weight_nudge < 1):
        raise ValueError(f"weight_nudge={weight_nudge!r}: expected 0 <= weight_nudge < 1")
    c = np.array([1.0, 1.0, 1.0, attitude_to_rate_ratio, attitude_to_rate_ratio, attitude_to_rate_ratio])
    return np.diag(rate_weight * c * (1.0 + weight_nudge * np.arange(6))), np.eye(3)


def design_lqr(
    inertia_b,
    *,
    period_s: float,
    rate_weight: float,
    attitude_to_rate_ratio: float,
    weight_nudge: float,
    wheel_bias_momentum_b=None,
    design_for_bias: bool = False,
) -> ControllerDesign:
    """Discrete LQR on the full linearised plant x = [w; e] (ZOH at T).

    Minimises J = sum_k x_k^T Q x_k + u_k^T R u_k (Q, R from lqr_weights) with u = -K x:
        P = A^T P A - A^T P B (R + B^T P B)^-1 B^T P A + Q   (scipy.linalg.solve_discrete_are),
        K = (R + B^T P B)^-1 B^T P A,   K_w = K[:, :3], K_e = K[:, 3:], K_i = 0,
    (A, B) = (Ad, Bd) of the plant with zero bias, or with the given bias if design_for_bias.
    ASSUMPTION: the reference gives the weights' ratios, not their scale. The scenario default
    rate_weight = 1e-6 (SI: u in N m, w in rad/s, R = 1; adcs.scenario.schema) puts the
    CanX-4&5 closed-loop poles at wn ~ 0.18-0.20 rad/s, zeta ~ 0.71 (the bandwidth of the 30 s
    PD design); rate_weight = 1 gives |z| ~ 0.005-0.1, the "aggressive poles" the reference
    reports.

    source: GNB ADCS reference section 7
    """
    inertia_b, h_s = _checked_plant(inertia_b, period_s, wheel_bias_momentum_b)
    q, r = lqr_weights(rate_weight, attitude_to_rate_ratio, weight_nudge)
    h_design = h_s if design_for_bias else np.zeros(3)
    ad, bd = discrete_plant(inertia_b, h_design, period_s)
    p = linalg.solve_discrete_are(ad, bd, q, r)
    gain = linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)
    parameters = {
        "rate_weight": float(rate_weight),
        "attitude_to_rate_ratio": float(attitude_to_rate_ratio),
        "weight_nudge": float(weight_nudge),
        "design_bias_momentum_b": h_design,
        "q_diagonal": np.diag(q),
        "r_diagonal": np.diag(r),
        "riccati_p": p,
    }
    return _design(
        "lqr", inertia_b, h_s, period_s,
        k_w=gain[:, :3], k_e=gain[:, 3:], k_i=np.zeros((3, 3)),
        parameters=parameters,
        requested=None,
        achieved=_sorted_poles(linalg.eigvals(ad - bd @ gain)),
    )


def design_butterworth(
    inertia_b,
    *,
    settling_time_s: float,
    overshoot_pct: float,
    period_s: float,
    wheel_bias_momentum_b=None,
    design_for_bias: bool = False,
) -> ControllerDesign:
    """Butterworth pole configuration placed on the full linearised plant x = [w; e] (MIMO).

    Reading of the reference ("two poles from the specs, the other four from Butterworth
    polynomials with p = lambda / wn"): two poles are the spec pair s = -zeta wn +/- j wn
    sqrt(1 - zeta^2) (second_order_from_specs), the other 6 - 2 = 4 are the roots p of the
    normalised 4th-order Butterworth polynomial scaled by the spec's wn, lambda = wn p
    (butterworth_poles). All six are mapped to z = exp(s T) and placed with
    scipy.signal.place_poles on (Ad, Bd) of the plant with zero bias (or with the given bias if
    design_for_bias): eig(Ad - Bd K) = z, K = [K_w K_e] full, K_i = 0. Which axis gets which
    pole is left to place_poles (the reference found the axes' performance unequal).

    source: GNB ADCS reference section 7
    """
    inertia_b, h_s = _checked_plant(inertia_b, period_s, wheel_bias_momentum_b)
    zeta, omega_n = second_order_from_specs(settling_time_s, overshoot_pct)
    h_design = h_s if design_for_bias else np.zeros(3)
    ad, bd = discrete_plant(inertia_b, h_design, period_s)
    s = np.concatenate([continuous_poles(zeta, omega_n), butterworth_poles(ad.shape[0] - 2, omega_n)])
    requested = _sorted_poles(np.exp(s * period_s))
    gain = _place_poles(ad, bd, requested)
    parameters = {
        "settling_time_s": float(settling_time_s),
        "overshoot_pct": float(overshoot_pct),
        "zeta": zeta,
        "omega_n_rad_s": omega_n,
        "butterworth_order": ad.shape[0] - 2,
        "design_bias_momentum_b": h_design,
    }
    return _design(
        "butterworth", inertia_b, h_s, period_s,
        k_w=gain[:, :3], k_e=gain[:, 3:], k_i=np.zeros((3, 3)),
        parameters=parameters,
        requested=requested,
        achieved=_sorted_poles(linalg.eigvals(ad - bd @ gain)),
    )


# --- the design cache (module docstring: "Import cost and the design cache") ----------------

_DESIGNERS = {"pd": design_pd, "pid": design_pid, "lqr": design_lqr, "butterworth": design_butterworth}


def cached_design(method: str, inertia_b, **inputs) -> ControllerDesign:
    """design_<method>(inertia_b, **inputs) ("pd", "pid", "lqr", "butterworth"), loaded from the
    set-up cache (adcs.core.derived_cache) when the same inputs were designed before by the same
    versions, else designed and stored. A design that raises is not cached."""
    designer = _DESIGNERS[method]
    inputs_key = {"inertia_b": inertia_b, **inputs}
    return derived_cache.cached(f"design_{method}", inputs_key, lambda: designer(inertia_b, **inputs))
