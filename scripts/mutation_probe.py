"""Plant physics and contract faults one at a time and print which tests catch each (not run in CI).

Each fault is a targeted edit of one line in a temporary copy of the package (adcs/, verify/,
tests/, scenarios/, requirements/), flown with a fresh kernel cache of its own (XDG_CACHE_HOME in
the copy, NUMBA_CACHE_DIR unset), running only the tests selected for that fault. A fault is
caught when at least one selected test fails. The table printed at the end: fault -> the tests
that failed. Every fault must be caught; exit 1 if one is not.

    .venv/bin/python scripts/mutation_probe.py                    # every fault (about 3 min each: one compilation)
    .venv/bin/python scripts/mutation_probe.py --only wheel_torque_sign --control

``--control`` first runs every selected test on an unmutated copy (they must all pass there).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PARTS = ("adcs", "verify", "tests", "scenarios", "requirements", "pyproject.toml")
PHYSICS = "tests/test_flight_physics.py"


@dataclass(frozen=True)
class Fault:
    name: str
    path: str  # file in the package, relative to the project root
    old: str  # text replaced: must occur exactly once
    new: str
    tests: tuple[str, ...]  # pytest node ids or files to run


FAULTS = (
    Fault("disturbance_sign_into_tau_ext", "adcs/fly/simulation.py",
          "tau_ext[r] += torques[0, r] + torques[1, r] + torques[2, r] + torques[3, r]",
          "tau_ext[r] -= torques[0, r] + torques[1, r] + torques[2, r] + torques[3, r]",
          (f"{PHYSICS}::test_inertial_momentum_changes_by_the_integral_of_each_disturbance",)),
    Fault("external_torque_sign_in_rk4_derivative", "adcs/dynamics.py",
          "r0 = tau_ext_b[0] - (w1 * h2 - w2 * h1)\n    r1 = tau_ext_b[1] - (w2 * h0 - w0 * h2)\n    r2 = tau_ext_b[2] - (w0 * h1 - w1 * h0)",
          "r0 = -tau_ext_b[0] - (w1 * h2 - w2 * h1)\n    r1 = -tau_ext_b[1] - (w2 * h0 - w0 * h2)\n    r2 = -tau_ext_b[2] - (w0 * h1 - w1 * h0)",
          (f"{PHYSICS}::test_inertial_momentum_changes_by_the_integral_of_the_scheduled_torque",
           f"{PHYSICS}::test_inertial_momentum_changes_by_the_integral_of_each_disturbance",
           f"{PHYSICS}::test_pd_hold_settles_at_ke_inverse_d")),
    Fault("wheel_torque_sign_at_the_plant", "adcs/actuators/reaction_wheel.py",
          "applied_out[i] = tau - coulomb", "applied_out[i] = -(tau - coulomb)",
          (f"{PHYSICS}::test_wheel_axial_momentum_integrates_the_delivered_motor_torque",
           f"{PHYSICS}::test_wheel_axial_momentum_integrates_the_commanded_torque",
           f"{PHYSICS}::test_pd_hold_settles_at_ke_inverse_d")),
    Fault("wheel_command_sign_in_control", "adcs/fsw/control.py",
          "params.wheel_from_body[b, i, 0] * u_b[0]", "-params.wheel_from_body[b, i, 0] * u_b[0]",
          (f"{PHYSICS}::test_pd_hold_settles_at_ke_inverse_d", f"{PHYSICS}::test_pid_hold_nulls_the_error_and_carries_d_in_the_integral")),
    Fault("magnetorquer_dipole_sign", "adcs/actuators/magnetorquer.py",
          "out[r] = min(max(m_cmd_b[r], -limit), limit)", "out[r] = -min(max(m_cmd_b[r], -limit), limit)",
          (f"{PHYSICS}::test_magnetorquer_torque_is_the_dipole_cross_the_true_field",
           f"{PHYSICS}::test_dumping_torque_opposes_the_wheel_momentum_error",
           f"{PHYSICS}::test_inertial_momentum_changes_by_the_integral_of_the_magnetorquer_torque")),
    Fault("magnetorquer_torque_sign", "adcs/actuators/magnetorquer.py",
          "return (m_b[1] * b_b[2] - m_b[2] * b_b[1],", "return (-m_b[1] * b_b[2] + m_b[2] * b_b[1],",
          (f"{PHYSICS}::test_magnetorquer_torque_is_the_dipole_cross_the_true_field",
           f"{PHYSICS}::test_dumping_torque_opposes_the_wheel_momentum_error")),
    Fault("thruster_firing_torque_sign", "adcs/fsw/thrust_guidance.py",
          'merged = merged + np.einsum("gf,nfk->ngk", burning.astype(float), firings.torque_b_n_m)',
          'merged = merged - np.einsum("gf,nfk->ngk", burning.astype(float), firings.torque_b_n_m)',
          ("tests/test_mission_expectations.py::test_thruster_firings_follow_the_guidance_cycle",
           "tests/test_mission_expectations.py::test_each_firing_changes_the_inertial_momentum_by_its_impulse")),
    Fault("gyro_lsb_plus_10_percent", "adcs/sensors/gyro.py",
          "lsb_rad_s=per_axis(cfg.lsb_deg_s * DEG),", "lsb_rad_s=per_axis(1.1 * cfg.lsb_deg_s * DEG),",
          ("tests/sensors/test_gyro.py",)),
    Fault("gravity_gradient_sign", "adcs/environment/disturbances.py",
          "k = 3.0 * MU_EARTH_M3_S2 / (r * r * r)", "k = -3.0 * MU_EARTH_M3_S2 / (r * r * r)",
          ("tests/environment/test_env_disturbances.py",)),
    Fault("settling_time_at_first_band_entry", "verify/metrics.py",
          'holds = temporal.always(temporal.predicate(v, "<=", band), 0, v.size) >= 0',
          "holds = np.maximum.accumulate(v <= band)", ("tests/test_metrics.py",)),
    Fault("binomial_bound_wilson", "verify/statistics.py",
          'alternative="greater").proportion_ci(confidence_level=confidence, method="exact")',
          'alternative="greater").proportion_ci(confidence_level=confidence, method="wilson")',
          ("tests/test_monte_carlo.py::test_the_statistical_criterion_needs_enough_passing_members",
           "tests/test_monte_carlo.py::test_the_one_sided_bound_is_the_root_of_the_binomial_tail")),
)


def copy_project(where: Path) -> Path:
    for part in PARTS:
        source = ROOT / part
        if source.is_dir():
            shutil.copytree(source, where / part, ignore=shutil.ignore_patterns("__pycache__", ".pytest_cache"))
        else:
            shutil.copy2(source, where / part)
    return where


def plant(copy: Path, fault: Fault) -> None:
    path = copy / fault.path
    text = path.read_text()
    if text.count(fault.old) != 1:
        raise SystemExit(f"{fault.name}: {fault.path} holds {text.count(fault.old)} copies of the text to replace")
    path.write_text(text.replace(fault.old, fault.new))


def run_tests(copy: Path, tests: tuple[str, ...]) -> tuple[list[str], list[str], float]:
    """(failed node ids, passed node ids, seconds) of ``tests`` in ``copy`` with a fresh cache."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env |= {"XDG_CACHE_HOME": str(copy / ".cache"), "PYTHONPATH": str(copy), "ADCS_VERIFY_RESULT_CACHE": "off"}
    report = copy / "junit.xml"
    started = time.monotonic()
    subprocess.run([sys.executable, "-m", "pytest", *tests, "-q", "-p", "no:cacheprovider", f"--junitxml={report}",
                    "-m", "not slow"], cwd=copy, env=env, capture_output=True, text=True, timeout=3600)
    failed, passed = [], []
    for case in ET.parse(report).getroot().iter("testcase"):
        name = f"{case.get('classname', '').rsplit('.', 1)[-1]}::{case.get('name')}"
        (failed if case.find("failure") is not None or case.find("error") is not None else passed).append(name)
    return failed, passed, time.monotonic() - started


def probe(fault: Fault | None, tests: tuple[str, ...]) -> tuple[list[str], list[str], float]:
    with tempfile.TemporaryDirectory(prefix="mutation_probe_") as tmp:
        copy = copy_project(Path(tmp))
        if fault is not None:
            plant(copy, fault)
        return run_tests(copy, tests)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", help="fault names (default: all)")
    parser.add_argument("--control", action="store_true", help="run the selected tests unmutated first")
    args = parser.parse_args(argv)
    faults = [f for f in FAULTS if not args.only or f.name in args.only]
    if args.control:
        selected = tuple(dict.fromkeys(t for f in faults for t in f.tests))
        failed, passed, seconds = probe(None, selected)
        print(f"control (no fault): {len(passed)} passed, {len(failed)} failed in {seconds:.0f} s {failed}", flush=True)
        if failed:
            return 1
    rows = []
    for fault in faults:
        failed, passed, seconds = probe(fault, fault.tests)
        rows.append((fault.name, failed, len(failed) + len(passed), seconds))
        print(f"{fault.name}: {'CAUGHT' if failed else 'MISSED'} by {len(failed)}/{len(failed) + len(passed)} "
              f"in {seconds:.0f} s: {', '.join(failed)}", flush=True)
    print("\n| fault | caught | tests that failed (of those run) |\n|---|---|---|")
    for name, failed, total, _ in rows:
        print(f"| {name} | {'yes' if failed else 'NO'} | {', '.join(failed) or '-'} ({len(failed)}/{total}) |")
    return 0 if all(failed for _, failed, _, _ in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
