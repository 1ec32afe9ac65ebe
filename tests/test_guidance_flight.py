"""Target laws in the frame loop: thrust-vector guidance with firings, and LVLH pointing."""

import numpy as np

from adcs.core.attitude import quat_to_matrix
from adcs.fly.build import build
from adcs.fly.run import load_scenario, record_to_signals
from adcs.fly.simulation import fly
from adcs.fsw.thrust_guidance import thrust_events

ORBIT = "canx45_disturbed_orbit.yaml"


def flown(scenario_variant, target_law, duration_s, estimator="truth", dumping=True):
    def edit(s):
        if not dumping:
            s["flight_software"].pop("magnetorquer_law")
        s["targets"] = []
        s["flight_software"]["target_law"] = target_law
        s["flight_software"]["estimator"] = estimator
        s["simulation"]["duration_s"] = duration_s

    path = scenario_variant(ORBIT, edit_scenario=edit)
    built = build(load_scenario(path), path.parent)
    return built, record_to_signals(built, fly(built.inputs), {})


def test_thrust_guidance_fires_on_its_cycle_and_the_event_list_matches_the_signals(scenario_variant):
    law = {"type": "thrust_vector", "heuristic": "modified", "generator": {"phase": "pco"}}
    built, s = flown(scenario_variant, law, 400)
    t = s.t_s
    firings = [e.time_s for e in s.events if e.kind == "thruster_firing"]
    assert firings == [60.0, 125.0, 190.0, 255.0, 320.0, 385.0]
    changes = [e.time_s for e in s.events if e.kind == "target_change"]
    adjustments = [e.time_s for e in s.events if e.kind == "target_adjustment"]
    assert changes[:3] == [0.0, 65.0, 130.0] and adjustments[:3] == [55.0, 57.0, 59.0]
    # the target frame's +X is the commanded thrust vector (section 6, goal 1)
    c_ti = quat_to_matrix(s["q_ti"][0])
    np.testing.assert_allclose(c_ti[:, 0, :], s["thrust_cmd_i"][0], atol=1e-9)
    # the event list's pointing is the thruster pointing error at the firing sample
    events = thrust_events(t, built.guidance.firings, built.inputs.targets.times, built.inputs.targets.thrust_i, s["q_bi"])[0]
    at = np.searchsorted(t, firings)
    np.testing.assert_allclose([e.pointing_error_rad for e in events], s["pointing_error_thruster"][0][at], atol=1e-9)
    # the misalignment jolt is in the external torque while the thrusters burn
    burning = (t >= 60.0) & (t < 60.0 + built.guidance.firings.durations_s[0])
    assert np.abs(s["ext_torque_b"][0][burning]).max() > 10 * np.abs(s["ext_torque_b"][0][(t > 40) & (t < 60)]).max()


def test_lvlh_nadir_pointing_holds_with_the_orbit_rate_fed_forward(scenario_variant):
    """Turning steadily at the orbital rate omega, the body needs the wheels' torque
    u = omega x (I omega + h_w) - tau_ext (gyroscopic, less the environment's and the
    magnetorquers' torque); a PD supplies it from a steady error e = -K_e^-1 u (theta = 2|e|, about
    0.1 deg here), which the flight matches while the x and z wheels, which carry u (omega is
    along body y, the orbit normal), are out of their low-speed drop-outs (the z wheel crosses
    10 rad/s in this run: the error doubles there). Without the magnetorquers' dumping: their
    dipole changes every frame and u is not steady.
    A PID's integral removes the error."""
    law = {"type": "lvlh", "pointing": "nadir", "pointing_axis": "+z", "along_track_axis": "+x", "start_time_s": 0.0}
    built, s = flown(scenario_variant, law, 1500, dumping=False)
    inp = built.inputs
    late = s.t_s > 1120  # after the z wheel's crossing and its transient (600-1080 s)
    assert np.abs(s["wheel_speed"][0][late][:, [0, 2]]).min() > 10.5  # out of the drop-out band
    speeds = s["wheel_speed"][0][late]
    omega = s["omega_b"][0][late]
    h = omega @ inp.plant.inertia_b[0].T + (speeds * inp.plant.rotor_inertia[0]) @ inp.plant.wheel_axes_b[0]
    u = np.cross(omega, h) - s["ext_torque_b"][0][late]
    e = -np.linalg.solve(inp.controller.k_e[0], u.T).T
    pd_error = s["attitude_error"][0][late]
    np.testing.assert_allclose(pd_error, 2 * np.linalg.norm(e, axis=1), rtol=0.05)
    # the body turns once per orbit: its rate is the orbital rate about the orbit normal
    r, v = s["r_i"][0][late], s["v_i"][0][late]
    orbital = np.linalg.norm(np.cross(r, v), axis=1) / np.sum(r * r, axis=1)
    np.testing.assert_allclose(np.linalg.norm(omega, axis=1), orbital, rtol=0.02)

    pid = {"type": "pid", "settling_time_s": 30.0, "overshoot_pct": 5.0}
    path = scenario_variant(ORBIT, edit_scenario=lambda sc: (
        sc.__setitem__("targets", []), sc["flight_software"].update(target_law=law, estimator="truth", controller=pid),
        sc["simulation"].update(duration_s=1500)))
    built = build(load_scenario(path), path.parent)
    s = record_to_signals(built, fly(built.inputs), {})
    pid_error = s["attitude_error"][0][s.t_s > 1000]
    assert np.median(pid_error) < 0.1 * np.median(pd_error)  # (drop-out crossings still kick it now and then)
    # +Z (the pointing axis) looks down: C_bi^T z = -r / |r|
    r = s["r_i"][0][s.t_s > 1000]
    z_i = quat_to_matrix(s["q_bi"][0][s.t_s > 1000])[:, 2, :]
    cos = np.sum(z_i * -r / np.linalg.norm(r, axis=1, keepdims=True), axis=1)
    assert np.median(np.degrees(np.arccos(np.clip(cos, -1, 1)))) < 0.01
