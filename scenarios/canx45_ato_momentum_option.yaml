# DESIGN OPTION beside canx45_ato.yaml (read it first): the same flight with the wheels' bias held
# in inertial space instead of in the body (adcs/fsw/momentum.py, bias_frame: inertial), and a
# 100 rad/s bias instead of 25: the momentum management of issue 21 item 4. Under the thrust
# guidance the body turns at 0.26 deg/s on average (a slew every 65 s); holding a body-fixed bias
# would take more torque than the magnetorquers have, so today's law leaves the wheels' momentum
# lagging the body and a wheel sits in its 10 rad/s drop-out band for most of the run (the
# findings' drop-out dwell). An inertial bias is what the wheels keep by themselves while the body
# turns: each wheel's speed is then the component of the bias on its axis, and it is in the band
# only while its axis is within asin(10 / |H|) of perpendicular to the bias H: for attitudes
# spread over the sphere a fraction 10 / |H| of the time (|H| = sqrt(3) x 100 = 173 rad/s: 6 %).
# Everything else, the seed included, is canx45_ato.yaml's.
name: canx45_ato_momentum_option
description: >
  canx45_ato.yaml with the wheel bias held in inertial space at 100 rad/s per wheel (a design option). Two orbits (11,700 s) of the ATO phase's thrust cycles in CanX-4's orbit, every model on.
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
      # DESIGN OPTION: 100 rad/s (955 rpm), not the reference's 25 rad/s: with the bias held
      # inertially a wheel sits in the band about 10 / (sqrt(3) bias) of the time (flown: at
      # 25 rad/s 20-31 % per wheel, at 50 rad/s 10-17 %, at 100 rad/s 4-8 %); the wheels then
      # turn at up to 173 rad/s (9 mN m s), well inside the assumed 628 rad/s.
      bias_speed_rad_s: 100.0
      # ASSUMPTION: the source gives the coast-down method, not B; 1e-7 N m s/rad gives a
      # coast-down time constant J/B of 516 s.
      viscous_damping_n_m_s: 1.0e-7
    - {<<: *wheel, axis_b: [0, 1, 0]}
    - {<<: *wheel, axis_b: [0, 0, 1]}
  # Sensors of the GNB bus by their named presets (reference section 4; each figure the
  # reference does not give is an ASSUMPTION stated in adcs/sensors/*.py). CanX-4&5 carries
  # gyros, no star tracker. The EKF below reads them; the dumping law reads the magnetometer
  # and the wheel tachometers.
  sensors:
    gyro: {preset: adis16251}
    # The magnetometer calibration the flight software uses (believed_*; adcs/sensors/magnetometer.py).
    # ASSUMPTION: the calibration recovered the default mounting errors (0.5 deg per axis, ~1 uT bias)
    # exactly; the source's three-point method is good to about +-1 deg (reference section 4).
    magnetometer: {preset: gnb_magnetometer, believed_misalignment_deg: [0.5, -0.5, 0.5], believed_bias_ut: [1.0, -1.0, 0.5]}
    sun_sensors: {preset: gnb_sun_sensors}
  # ASSUMPTION: 0.2 A m^2 per axis, typical of nanosatellite torque rods and coils; the
  # reference says only that three orthogonal magnetorquers dump momentum.
  magnetorquers: {max_dipole_a_m2: 0.2}

body_axes:
  thruster: [1, 0, 0]     # +X face carries the thrusters (reference section 1)
  gps_antenna: [0, 1, 0]  # +Y face carries the GPS antenna

initial:
  attitude: {quaternion: [0, 0, 0, 1]}
  rate_deg_s: [0, 0, 0]
  wheel_speed_rad_s: bias

flight_software:
  control_period_s: 1.0   # the GNB flight software runs at 1 Hz (reference section 2)
  # On-board ephemeris (adcs.fsw.ephemeris): the source says only that on-board ephemerides give
  # position, sun vector and field model (reference section 2). ASSUMPTION: CanX-4&5 carry GPS
  # receivers (the +Y GPS antenna, reference section 1), so the on-board position and time are
  # GPS's, far better than any element set: flown as the truth's orbit (tle_age_days 0) and
  # clock (0 s). ASSUMPTION: the field model is IGRF-14 cut at degree 10 (a flight model's usual
  # truncation; 20 nT, 80 arcsec in direction at 600 km) at the run's date; the sun the almanac.
  ephemeris: {field_max_degree: 10, tle_age_days: 0, clock_offset_s: 0.0}
  # The GNB EKF (reference section 8) on the gyros, magnetometer and sun sensors, cascaded in
  # the reference's measurement order [b; s; w], with gyro-bias states; its noise figures are
  # the defaults of adcs/fsw/estimator.py (each an ASSUMPTION stated there). In eclipse the sun
  # sensors drop out and the filter leans on the magnetometer and the gyros.
  estimator:
    type: ekf
    update: cascaded
    # The gyros' on-off bias is redrawn at every power cycle (the gyro model's on_off_hold_s,
    # 3000 s: once per orbit, reference section 4). The flight software commands the cycles, so
    # the filter is told and resets its bias covariance (measured in canx45_disturbed_orbit.yaml:
    # untold, a redraw in eclipse is observable only across the field and the orbit's
    # determination RMS grew to 4.3 deg; told, 0.20 deg).
    gyro_power_cycle_s: 3000
  # The error quaternion with eta >= 0 (the shortest rotation; the source's eq. 3.9 without
  # that choice is studied in scenarios/studies/singularity_*.yaml).
  error_quaternion: shortest
  target_law:
    type: thrust_vector
    heuristic: modified
    # The formation-flying target generator of reference section 10: a new thrust vector every
    # 65 s (ATO phase: ~8 deg shifts along track), three adjustments after 55 s, a firing with a
    # misalignment jolt; every figure beyond the reference's is an ASSUMPTION stated in
    # adcs/fsw/thrust_guidance.py.
    generator: {phase: ato}
  # ASSUMPTION: gain 0.002 1/s (the momentum error perpendicular to the field decays in about
  # 8 min); the reference gives the dumping duty, not a gain.
  # DESIGN OPTION: dump towards the bias held in inertial space (adcs/fsw/momentum.py): the
  # wheels' bias momentum read as an inertial vector (their momentum at the initial attitude
  # [0, 0, 0, 1]), seen in the body through the EKF's attitude. The gain is canx45_ato.yaml's.
  magnetorquer_law: {type: dumping, gain_per_s: 0.002, bias_frame: inertial}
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


environment:
  orbit:
    # CanX-4's own orbit (NORAD 40055, 2025-10-26 epoch, 624 km, 98.3 deg, 97.3 min). At the
    # epoch the sun is 45 deg out of the orbit plane (beta = -45.4 deg): one 29.4 min eclipse
    # per orbit (the first at t = 1581 s).
    tle_name: CANX-4
  shadow: {model: conical}
  disturbances:
    # Defaults sized for the GNB bus (adcs/environment/config.py states each):
    # a 0.20 m cube, geometric centre [5, 3, 2] mm from the centre of mass, Cd 2.2,
    # reflectivities 0.1 specular / 0.1 diffuse, residual dipole 1e-3 A m^2 per axis.
    gravity_gradient: {enabled: true}
    aero: {enabled: true}
    srp: {enabled: true}
    magnetic: {enabled: true}

simulation:
  duration_s: 11700
  step_s: 0.1
  seed: 1

requirements:
  - file: ../requirements/canx45.yaml
    ids: [AC.07, AC.16.G, AC.17]
