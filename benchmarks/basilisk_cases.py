"""Basilisk's side of the side-by-side benchmarks (bench_vs_basilisk.py): run with Basilisk's Python.

    BSK/bin/python benchmarks/basilisk_cases.py slew|orbit [--duration-s S]

Set up once in its own environment (Basilisk is not a dependency of adcs-verify):

    python3 -m venv /tmp/bskenv && /tmp/bskenv/bin/pip install bsk      # Basilisk 2.12 on PyPI

The cases are Basilisk's own example ``examples/scenarioAttitudeFeedbackRW.py`` (AVSLab/basilisk),
written out here without its plots and Vizard: a 750 kg hub with three Honeywell HR16 wheels,
perfect navigation (simpleNav with no noise), inertial3D guidance, mrpFeedback (K 3.5, P 30, no
integral term), rwMotorTorque, a 0.1 s task rate and its 100-point message recorders.
- ``slew``: the example as it is, 600 s (the whole process is what bench_vs_basilisk times);
- ``orbit``: the same, flown over ``--duration-s`` (default 11,700 s, the ATO scenario's flight) in a
  690 km circular orbit like CanX-4's; prints the sim-seconds per wall-second of ExecuteSimulation.
Prints one JSON line: the case, the simulated seconds, the wall seconds of the flight and the
final attitude error |sigma_BR| (so a broken set-up shows as a non-converged error, not a speed).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from Basilisk.architecture import messaging
from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpFeedback, rwMotorTorque
from Basilisk.simulation import reactionWheelStateEffector, simpleNav, spacecraft
from Basilisk.utilities import (SimulationBaseClass, fswSetupRW, macros, orbitalMotion, simHelpers, simIncludeGravBody,
                                simIncludeRW)

STEP_S = 0.1  # the example's task rate
INERTIA_KG_M2 = [900.0, 0.0, 0.0, 0.0, 800.0, 0.0, 0.0, 0.0, 600.0]


def fly(duration_s: float, semi_major_axis_m: float, eccentricity: float) -> tuple[float, float]:
    """(wall seconds of ExecuteSimulation, final |sigma_BR|) of the example's set-up over duration_s."""
    sim = SimulationBaseClass.SimBaseClass()
    process = sim.CreateNewProcess("dynamics")
    process.addTask(sim.CreateNewTask("task", macros.sec2nano(STEP_S)))
    hub = spacecraft.Spacecraft()
    hub.ModelTag = "bsk-Sat"
    hub.hub.mHub = 750.0
    hub.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    hub.hub.IHubPntBc_B = simHelpers.np2EigenMatrix3d(INERTIA_KG_M2)
    sim.AddModelToTask("task", hub, 1)
    gravity = simIncludeGravBody.gravBodyFactory()
    earth = gravity.createEarth()
    earth.isCentralBody = True
    gravity.addBodiesTo(hub)

    wheels = simIncludeRW.rwFactory()
    for axis, rpm, position in (([1, 0, 0], 100.0, None), ([0, 1, 0], 200.0, None), ([0, 0, 1], 300.0, [0.5, 0.5, 0.5])):
        extra = {"rWB_B": position} if position else {}
        wheels.create("Honeywell_HR16", axis, maxMomentum=50.0, Omega=rpm, RWModel=messaging.BalancedWheels, **extra)
    effector = reactionWheelStateEffector.ReactionWheelStateEffector()
    effector.ModelTag = "RW_cluster"
    wheels.addToSpacecraft(effector.ModelTag, effector, hub)
    sim.AddModelToTask("task", effector, 2)

    nav = simpleNav.SimpleNav()
    guidance = inertial3D.inertial3D()
    guidance.sigma_R0N = [0.0, 0.0, 0.0]
    error = attTrackingError.attTrackingError()
    control = mrpFeedback.mrpFeedback()
    control.K, control.Ki, control.P = 3.5, -1.0, 30.0
    control.integralLimit = 2.0 / control.Ki * 0.1
    motor = rwMotorTorque.rwMotorTorque()
    motor.controlAxes_B = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    for name, module in (("nav", nav), ("inertial3D", guidance), ("attError", error), ("mrpFeedback", control),
                         ("rwMotorTorque", motor)):
        module.ModelTag = name
        sim.AddModelToTask("task", module)
    sampling = simHelpers.samplingTime(macros.sec2nano(duration_s), macros.sec2nano(STEP_S), 100)
    attitude_log = error.attGuidOutMsg.recorder(sampling)
    sim.AddModelToTask("task", attitude_log)

    vehicle = messaging.VehicleConfigMsg().write(messaging.VehicleConfigMsgPayload(ISCPntB_B=INERTIA_KG_M2))
    fswSetupRW.clearSetup()
    wheel_params = wheels.getConfigMessage()
    elements = orbitalMotion.ClassicElements()
    elements.a, elements.e = semi_major_axis_m, eccentricity
    elements.i, elements.Omega, elements.omega, elements.f = (np.radians(v) for v in (33.3, 48.2, 347.8, 85.3))
    hub.hub.r_CN_NInit, hub.hub.v_CN_NInit = orbitalMotion.elem2rv(earth.mu, elements)
    hub.hub.sigma_BNInit = [[0.1], [0.2], [-0.3]]
    hub.hub.omega_BN_BInit = [[0.001], [-0.01], [0.03]]

    nav.scStateInMsg.subscribeTo(hub.scStateOutMsg)
    error.attNavInMsg.subscribeTo(nav.attOutMsg)
    error.attRefInMsg.subscribeTo(guidance.attRefOutMsg)
    control.guidInMsg.subscribeTo(error.attGuidOutMsg)
    control.vehConfigInMsg.subscribeTo(vehicle)
    control.rwParamsInMsg.subscribeTo(wheel_params)
    control.rwSpeedsInMsg.subscribeTo(effector.rwSpeedOutMsg)
    motor.rwParamsInMsg.subscribeTo(wheel_params)
    motor.vehControlInMsg.subscribeTo(control.cmdTorqueOutMsg)
    effector.rwMotorCmdInMsg.subscribeTo(motor.rwMotorTorqueOutMsg)

    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(duration_s))
    start = time.perf_counter()
    sim.ExecuteSimulation()
    wall_s = time.perf_counter() - start
    return wall_s, float(np.linalg.norm(attitude_log.sigma_BR[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", choices=("slew", "orbit"))
    parser.add_argument("--duration-s", type=float, default=11_700.0, help="the orbit case's flight (default: ATO's)")
    args = parser.parse_args()
    duration_s, orbit = (600.0, (10_000e3, 0.01)) if args.case == "slew" else (args.duration_s, (6_378.137e3 + 690e3, 0.0))
    wall_s, sigma = fly(duration_s, *orbit)
    print(json.dumps({"case": args.case, "sim_s": duration_s, "flight_wall_s": wall_s, "final_sigma_br": sigma}))


if __name__ == "__main__":
    main()
