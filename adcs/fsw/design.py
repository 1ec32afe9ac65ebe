"""Attitude controller design: per-axis discrete PD by pole placement from time-domain specs.

Implements the chosen method of GNB ADCS reference section 7. Conventions: SI units,
quaternions scalar-last [e1 e2 e3 eta]; the attitude error state is the vector part e of the
error quaternion (e ~ theta/2 * axis for small angles). The control law, evaluated once per
control period T and held by a zero-order hold, is the body torque

    u_b = -(Kd * w_b + Kp * e)      (per axis),   i.e.  u_b = -K x,  x = [w; e],
    K = [diag(Kd) diag(Kp)]  (3x6).

The full linearised plant (linearised_plant) is A = [[I^-1 h_s^x, 0], [1/2 * 1, 0]],
B = [[I^-1], [0]], h_s the wheel momentum bias in body axes, a^x b = a x b.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

from adcs.attitude import cross_matrix

_SOURCE = "GNB ADCS reference section 7"


def _require_positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name}={value!r}: expected a finite value > 0")


def _require_overshoot(overshoot_pct: float) -> None:
    if not (np.isfinite(overshoot_pct) and 0 < overshoot_pct < 100):
        raise ValueError(f"overshoot_pct={overshoot_pct!r}: expected 0 < overshoot_pct < 100 (percent)")


def _sorted_pair(poles) -> np.ndarray:
    """Poles ordered by descending imaginary part, then real part (conjugate pair: +imag first)."""
    return np.array(sorted(np.asarray(poles, dtype=complex), key=lambda p: (-p.imag, p.real)))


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
    return _sorted_pair(np.roots([1.0, 2.0 * zeta * omega_n, omega_n**2]))


def discrete_poles(zeta: float, omega_n: float, period_s: float) -> np.ndarray:
    """Discrete-time images of the continuous poles under sampling at T: z = exp(s T).

    source: GNB ADCS reference section 7
    """
    _require_positive("period_s", period_s)
    return np.exp(continuous_poles(zeta, omega_n) * period_s)


def _axis_plant(inertia_kg_m2: float, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of the single-axis plant x = [w; phi], phi = theta/2."""
    a = np.array([[0.0, 0.0], [0.5, 0.0]])
    b = np.array([[1.0 / inertia_kg_m2], [0.0]])
    ad, bd, *_ = signal.cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), period_s, method="zoh")
    return ad, bd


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
    zeta, omega_n = second_order_from_specs(settling_time_s, overshoot_pct)
    requested = discrete_poles(zeta, omega_n, period_s)
    ad, bd = _axis_plant(inertia_kg_m2, period_s)
    gain = signal.place_poles(ad, bd, requested).gain_matrix
    achieved = _sorted_pair(linalg.eigvals(ad - bd @ gain))
    return float(gain[0, 0]), float(gain[0, 1]), requested, achieved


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


def _full_closed_loop(inertia_b, wheel_bias_momentum_b, gain_matrix, period_s) -> np.ndarray:
    """Eigenvalues of Ad - Bd K for the full linearised plant (ZOH at period_s)."""
    a, b = linearised_plant(inertia_b, wheel_bias_momentum_b)
    ad, bd, *_ = signal.cont2discrete((a, b, np.eye(6), np.zeros((6, 3))), period_s, method="zoh")
    return _sorted_pair(linalg.eigvals(ad - bd @ gain_matrix))


def pole_metrics(z_poles, period_s: float) -> dict[str, np.ndarray]:
    """Magnitude |z|, equivalent continuous pole s = log(z)/T, damping zeta = -Re(s)/|s| and
    2 % settling estimate 4/(zeta wn) = -4/Re(s) of each discrete pole.

    source: GNB ADCS reference section 7
    """
    z = np.asarray(z_poles, dtype=complex)
    s = np.log(z) / period_s
    return {
        "magnitude": np.abs(z),
        "s_poles": s,
        "zeta": -s.real / np.abs(s),
        "settling_time_s": -4.0 / s.real,
    }


@dataclass(frozen=True)
class PDDesign:
    """Result of design_pd: gains, per-axis specs and poles, and the full-plant closed loop.

    closed_loop_eigenvalues is for the full inertia with the given wheel bias momentum,
    closed_loop_eigenvalues_zero_bias for the full inertia without it (the source designs for
    zero bias and flies the zero-bias gains on biased wheels). stable: every eigenvalue of both
    closed loops lies strictly inside the unit circle.
    """

    kd_n_m_s: np.ndarray
    kp_n_m: np.ndarray
    gain_matrix: np.ndarray
    axis_settling_time_s: np.ndarray
    axis_overshoot_pct: np.ndarray
    zeta: np.ndarray
    omega_n_rad_s: np.ndarray
    requested_z_poles: np.ndarray
    achieved_z_poles: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    closed_loop_eigenvalues_zero_bias: np.ndarray
    stable: bool
    period_s: float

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
        """Short human-readable table for the design-review report."""
        lines = [
            f"Discrete PD by per-axis pole placement (T = {self.period_s:g} s, ZOH)",
            "axis   Ts [s]   OS [%]   zeta     wn [rad/s]  Kd [N m s]   Kp [N m]",
        ]
        for j in range(3):
            lines.append(
                f"{'xyz'[j]:>4} {self.axis_settling_time_s[j]:8.2f} {self.axis_overshoot_pct[j]:8.2f}"
                f" {self.zeta[j]:8.4f} {self.omega_n_rad_s[j]:11.5f} {self.kd_n_m_s[j]:12.4e}"
                f" {self.kp_n_m[j]:11.4e}"
            )
        for label, zero_bias in (("given bias", False), ("zero bias", True)):
            m, w = self.metrics(zero_bias), self.worst_case(zero_bias)
            lines.append(f"full plant, {label}:")
            lines.append("  |z|     " + " ".join(f"{v:8.5f}" for v in m["magnitude"]))
            lines.append("  zeta    " + " ".join(f"{v:8.4f}" for v in m["zeta"]))
            lines.append("  Ts [s]  " + " ".join(f"{v:8.2f}" for v in m["settling_time_s"]))
            lines.append(
                f"  worst: |z| = {w['max_magnitude']:.5f}, zeta = {w['min_zeta']:.4f},"
                f" Ts = {w['max_settling_time_s']:.2f} s"
            )
        lines.append(f"stable: {self.stable}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-friendly dict: arrays as lists, complex numbers as [re, im]."""

        def plain(v):
            a = np.asarray(v)
            if np.iscomplexobj(a):
                return np.stack([a.real, a.imag], axis=-1).tolist()
            return a.tolist()

        out = {name: plain(getattr(self, name)) for name in self.__dataclass_fields__}
        out["worst_case"] = self.worst_case()
        out["worst_case_zero_bias"] = self.worst_case(zero_bias=True)
        return out


def design_pd(
    inertia_b,
    *,
    settling_time_s: float,
    overshoot_pct: float,
    period_s: float,
    axis_spread: float = 0.05,
    wheel_bias_momentum_b=None,
) -> PDDesign:
    """Three-axis discrete PD: per-axis pole placement, checked on the full linearised plant.

    Axis j (0, 1, 2) is designed with design_axis_pd on the diagonal inertia I_jj, overshoot OS
    and settling time Ts * (1 - axis_spread * j): the source nudges the specs ~5 % apart per
    axis to avoid repeated poles; shrinking (never stretching) Ts keeps every axis at least as
    fast as the requirement. K = [diag(Kd) diag(Kp)] (3x6), u = -K [w; e].
    The closed loop eig(Ad - Bd K) is then evaluated on the full plant
        A = [[I^-1 h_s^x, 0], [1/2 * 1, 0]],  B = [[I^-1], [0]]
    (full inertia including products of inertia, ZOH at T), both with the given wheel bias
    momentum h_s [N m s, body axes] and with h_s = 0.

    source: GNB ADCS reference section 7
    """
    inertia_b = np.asarray(inertia_b, dtype=float)
    if inertia_b.shape != (3, 3) or not np.allclose(inertia_b, inertia_b.T):
        raise ValueError(f"inertia_b={inertia_b.tolist()!r}: expected a symmetric 3x3 matrix [kg m^2]")
    if np.any(linalg.eigvalsh(inertia_b) <= 0):
        raise ValueError(f"inertia_b={inertia_b.tolist()!r}: expected a positive-definite matrix")
    _require_positive("settling_time_s", settling_time_s)
    _require_overshoot(overshoot_pct)
    _require_positive("period_s", period_s)
    if not (0 <= axis_spread < 0.5):
        raise ValueError(f"axis_spread={axis_spread!r}: expected 0 <= axis_spread < 0.5")
    h_s = np.zeros(3) if wheel_bias_momentum_b is None else np.asarray(wheel_bias_momentum_b, float)
    if h_s.shape != (3,) or not np.all(np.isfinite(h_s)):
        raise ValueError(f"wheel_bias_momentum_b={wheel_bias_momentum_b!r}: expected a finite (3,) vector [N m s]")

    ts_axes = settling_time_s * (1.0 - axis_spread * np.arange(3))
    specs = [second_order_from_specs(ts, overshoot_pct) for ts in ts_axes]
    axes = [design_axis_pd(inertia_b[j, j], ts_axes[j], overshoot_pct, period_s) for j in range(3)]
    kd = np.array([a[0] for a in axes])
    kp = np.array([a[1] for a in axes])
    gain = np.hstack([np.diag(kd), np.diag(kp)])
    eig = _full_closed_loop(inertia_b, h_s, gain, period_s)
    eig0 = _full_closed_loop(inertia_b, np.zeros(3), gain, period_s)
    return PDDesign(
        kd_n_m_s=kd,
        kp_n_m=kp,
        gain_matrix=gain,
        axis_settling_time_s=ts_axes,
        axis_overshoot_pct=np.full(3, float(overshoot_pct)),
        zeta=np.array([s[0] for s in specs]),
        omega_n_rad_s=np.array([s[1] for s in specs]),
        requested_z_poles=np.array([a[2] for a in axes]),
        achieved_z_poles=np.array([a[3] for a in axes]),
        closed_loop_eigenvalues=eig,
        closed_loop_eigenvalues_zero_bias=eig0,
        stable=bool(np.all(np.abs(eig) < 1) and np.all(np.abs(eig0) < 1)),
        period_s=float(period_s),
    )
