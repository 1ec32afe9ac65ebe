"""Benchmark: precompute the environment for one and ten orbits on a 1 s grid, per model.

Run: .venv/bin/python benchmarks/bench_environment.py
Reports the best of N repetitions (wall clock) for each model and the total; the albedo model's
cells over one orbit (adcs.environment.albedo, 5 deg cells; it was a timed test, target 1 s); and the
cost of the numba disturbance kernel per call (what the simulator pays at every RK4 substep).
"""

from __future__ import annotations

import time

import numpy as np

from adcs.environment import albedo, disturbances
from adcs.environment.config import EnvironmentConfig, disturbance_params_from_config
from adcs.environment.precompute import precompute_environment

ORBIT_S = 5812  # CanX-2 (2017 TLE) nodal period, rounded
MODELS = ("orbit", "frames", "field", "sun", "shadow", "density")


def bench(cfg, n_orbits: int, repeats: int) -> dict:
    t = np.arange(0.0, n_orbits * ORBIT_S, 1.0)
    best = None
    for _ in range(repeats):
        tic = time.perf_counter()
        tl = precompute_environment(cfg, t)
        total = time.perf_counter() - tic
        row = {**tl.timings_s, "total": total}
        if best is None or total < best["total"]:
            best = row
    best["samples"] = t.size
    return best


@disturbances.numba.njit
def _kernel_loop(c_bi, r, v, b, s, params, n):
    out = np.zeros((4, 3))
    for _ in range(n):
        disturbances.disturbance_torques_into(c_bi, r, v, b, s, disturbances.AU_M, 1.0, 1e-13, params, out)
    return out


def main() -> None:
    cfg = EnvironmentConfig(orbit={"tle_name": "CANX-2 (2017"})
    precompute_environment(cfg, np.arange(0.0, 10.0))  # warm imports and caches
    print(f"{'grid':>14} {'samples':>8} " + " ".join(f"{m:>8}" for m in MODELS) + f" {'total':>8}   (ms)")
    for n_orbits, repeats in ((1, 5), (10, 2)):
        row = bench(cfg, n_orbits, repeats)
        print(f"{n_orbits:>3} orbit(s) 1 s {row['samples']:>8} "
              + " ".join(f"{row[m] * 1e3:8.1f}" for m in MODELS) + f" {row['total'] * 1e3:8.1f}")

    tl = precompute_environment(cfg, np.arange(0.0, ORBIT_S, 1.0))
    albedo.albedo_cells(tl.r_i_m[:10], tl.sun_i[:10], tl.sun_distance_m[:10])  # compile
    best = np.inf
    for _ in range(3):
        tic = time.perf_counter()
        albedo.albedo_cells(tl.r_i_m, tl.sun_i, tl.sun_distance_m)
        best = min(best, time.perf_counter() - tic)
    print(f"albedo_cells, one orbit ({tl.t_s.size} samples): {best * 1e3:.0f} ms (target 1000 ms)")

    params = disturbance_params_from_config(cfg.disturbances, np.diag([0.047, 0.047, 0.047]))
    args = (np.eye(3), np.array([7e6, 0.0, 0.0]), np.array([0.0, 7.5e3, 0.0]),
            np.array([2e-5, 0.0, 3e-5]), np.array([0.0, 1.0, 0.0]), params)
    _kernel_loop(*args, 1)
    n = 1_000_000
    tic = time.perf_counter()
    _kernel_loop(*args, n)
    per_call = (time.perf_counter() - tic) / n
    print(f"disturbance_torques_into (all four on, 6 panels), inside njit: {per_call * 1e9:.0f} ns per call")


if __name__ == "__main__":
    main()
