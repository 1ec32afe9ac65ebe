# CanX-4&5: one 60 deg slew of the thruster face (+X) about a non-principal axis: AC.16's
# capability test at 60 deg (requirements/canx45.yaml: the source checked AC.16 on design slews of
# up to 90 deg, reference section 11). Variant of canx45_slew90.yaml (read it first): the same
# spacecraft, controller, initial hold at the 25 rad/s bias and run, only the slew angle differs.
# Sources: GNB ADCS reference (../shared/reference/gnb-adcs.md) sections 1, 5, 7, 9, 11.
# Every figure the source does not give is marked ASSUMPTION with the reason.
name: canx45_slew60
description: >
  60 deg slew of the CanX-4&5 thruster axis about body axis [0, 0.6, 0.8] (non-principal:
  the inertia has products of inertia), PD controller by per-axis pole placement, truth
  estimator, wheels biased at 25 rad/s, no environment torques.

spacecraft:
  name: CanX-4&5
  mass_kg: 6.5          # ASSUMPTION: the source says "under 7 kg" for the GNB bus
  # ASSUMPTION: the source gives no inertia. A 7 kg, 20 cm uniform cube has ~0.047 kg m^2 per
  # axis (reference section 1); the diagonal is spread +-10 % and products of inertia of
  # 1-3 % added for a non-uniform bus, so that no body axis is principal. Rotors included.
  inertia_kg_m2:
    - [0.0470, 0.0012, -0.0008]
    - [0.0012, 0.0520, 0.0015]
    - [-0.0008, 0.0015, 0.0430]
  wheels:               # three orthogonal wheels (reference section 5)
    - &wheel
      axis_b: [1, 0, 0]
      preset: sinclair_rw               # rotor 5.16e-5 kg m^2, 7 s torque loop, drop-out below 10 rad/s (reference section 5)
      # ASSUMPTION: the source gives no maximum torque or speed. 2 mN m and 6000 rpm
      # (5.16e-5 kg m^2 x 628 rad/s = 32 mN m s) are typical of a 30 mN m s nanosatellite wheel.
      max_torque_mn_m: 2.0
      max_speed_rpm: 6000               # ASSUMPTION (above)
      bias_speed_rad_s: 25.0            # CanX-4&5 bias (reference sections 1 and 7)
      # ASSUMPTION: the source gives the coast-down method, not B; 1e-7 N m s/rad gives a
      # coast-down time constant J/B of 516 s.
      viscous_damping_n_m_s: 1.0e-7
    - {<<: *wheel, axis_b: [0, 1, 0]}
    - {<<: *wheel, axis_b: [0, 0, 1]}

body_axes:
  thruster: [1, 0, 0]     # +X face carries the thrusters (reference section 1)
  gps_antenna: [0, 1, 0]  # +Y face carries the GPS antenna

initial:
  attitude: {quaternion: [0, 0, 0, 1]}
  rate_deg_s: [0, 0, 0]
  wheel_speed_rad_s: bias

flight_software:
  control_period_s: 1.0   # the GNB flight software runs at 1 Hz (reference section 2)
  estimator: truth        # sensors and the EKF come later
  controller:
    type: pd              # CanX-4&5 uses PD (reference section 7)
    # DESIGN CHOICE: the specification is 2 % settling <= 50 s with 5 % overshoot. With ideal
    # wheels a 40 s design settled the 90 deg slew in 42 s (the rule Ts = 4/(zeta wn) is 3.4 %
    # optimistic at zeta = 0.69 and the 25 rad/s bias slows the slowest closed-loop mode).
    # With the Sinclair wheel preset, sinclair_rw (7 s torque loop, drop-outs below
    # 10 rad/s: after this slew the x wheel holds the bias momentum near 0 rad/s) the 40 s
    # design settles in 56 s and fails; a 30 s design settles in 31 s. The design spec
    # therefore carries margin against the requirement.
    settling_time_s: 30.0
    overshoot_pct: 5.0
    axis_spread: 0.05     # axes designed for Ts, 0.95 Ts, 0.90 Ts to avoid repeated poles

targets:
  - time_s: 10.0
    attitude: {axis: [0, 0.6, 0.8], angle_deg: 60}

simulation:
  duration_s: 150
  step_s: 0.1             # RK4 substep inside each 1 s control frame
  seed: 1

requirements:
  - file: ../requirements/canx45.yaml
    ids: [AC.16]
