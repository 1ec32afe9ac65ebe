"""thrust_events.csv: the thruster firings of a run, for the AC.17 evidence."""

from __future__ import annotations

import numpy as np

from adcs.fsw.thrust_guidance import thrust_events


def thrust_events_csv(built, signals) -> str:
    """Member 0's thruster firings (adcs.fsw.thrust_guidance.thrust_events): time, commanded thrust
    direction and the true body +X at the firing (inertial), and the angle between them."""
    targets = built.inputs.targets
    events = thrust_events(built.t_s, built.guidance.firings, targets.times, targets.thrust_i, signals["q_bi"])[0]
    rows = ["time_s,thrust_x,thrust_y,thrust_z,body_x_x,body_x_y,body_x_z,pointing_error_deg"]
    for e in events:
        rows.append(",".join([f"{e.time_s:g}", *(f"{v:.9f}" for v in (*e.thrust_i, *e.body_x_i)),
                              f"{np.degrees(e.pointing_error_rad):.6f}"]))
    return "\n".join(rows) + "\n"
