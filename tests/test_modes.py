"""Flight-software modes on a schedule: detumble (B-dot), passive (determination only), active."""

import numpy as np

from adcs.fly.build import build
from adcs.fly.run import load_scenario, record_to_signals
from adcs.fly.simulation import fly
from adcs.fsw.modes import MODE_ACTIVE, MODE_DETUMBLE, MODE_PASSIVE

ORBIT = "canx45_disturbed_orbit.yaml"


def test_detumble_then_passive_then_active(scenario_variant):
    def edit(s):
        s["initial"]["rate_deg_s"] = [2.0, -1.5, 1.0]
        fsw = s["flight_software"]
        fsw["modes"] = [{"time_s": 0.0, "mode": "detumble"}, {"time_s": 3000.0, "mode": "passive"},
                        {"time_s": 3300.0, "mode": "active"}]
        fsw["detumble_gain_a_m2_s_per_t"] = 2.0e4
        fsw["magnetorquer_law"] = {"type": "dumping", "gain_per_s": 0.002}
        s["targets"] = [{"time_s": 3400.0, "attitude": {"axis": [0, 0.6, 0.8], "angle_deg": 30}}]
        s["simulation"]["duration_s"] = 3600

    path = scenario_variant(ORBIT, edit_scenario=edit)
    built = build(load_scenario(path), path.parent)
    s = record_to_signals(built, fly(built.inputs), {})
    t, mode = s.t_s, s["mode"][0]
    detumble, passive, active = t < 3000, (t >= 3000) & (t < 3300), t >= 3300
    assert np.all(mode[detumble] == MODE_DETUMBLE) and np.all(mode[passive] == MODE_PASSIVE)
    assert np.all(mode[active] == MODE_ACTIVE)
    assert [(e.kind, e.time_s) for e in s.events if e.kind.startswith("mode_")] == [
        ("mode_detumble", 0.0), ("mode_passive", 3000.0), ("mode_active", 3300.0)]
    # no wheel torque outside active; dipoles only while detumbling or active
    assert np.all(s["wheel_torque_cmd"][0][~active] == 0.0)
    assert np.all(s["dipole_b"][0][passive] == 0.0)
    assert np.abs(s["dipole_b"][0][detumble]).max() > 0.0
    # B-dot removes rotational energy relative to the field: the body rate falls
    rate = np.degrees(np.linalg.norm(s["omega_b"][0], axis=1))
    assert rate[0] > 2.5 and rate[2990] < 0.5 * rate[0], (rate[0], rate[2990])
    # active: the 30 deg slew is flown and settles (in the controller's view, from its estimate;
    # the true error adds the determination error)
    from adcs.core.attitude import principal_angle

    assert np.degrees(principal_angle(s["q_bt"][0][-1])) < 0.5 and np.degrees(s["attitude_error"][0][-1]) < 1.0
    assert np.abs(s["wheel_torque_cmd"][0][active]).max() > 0.0
