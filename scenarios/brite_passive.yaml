# BRITE in its determination-only (passive) mode (reference section 10: a quiescent period
# before active operations): the controller and the momentum dumping off, the EKF on the star
# tracker, sun sensors and magnetometer, for 1000 s of quiescence and then a full orbit (the
# sun sensors drop out in eclipse, the star tracker when blinded). Requirement DET-BRITE.
# Every figure the source does not give is marked ASSUMPTION with its reason.
name: brite_passive
description: >
  Determination only for 1000 s plus one orbit (6,900 s) of BRITE-Toronto's orbit, starting in
  eclipse; star tracker, sun sensors, magnetometer, the cascaded EKF; no control.

spacecraft:
  name: BRITE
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
      bias_speed_rad_s: 40.0            # BRITE biases its wheels at 30-50 rad/s (reference section 1)
      # ASSUMPTION: the source gives the coast-down method, not B; 1e-7 N m s/rad gives a
      # coast-down time constant J/B of 516 s.
      viscous_damping_n_m_s: 1.0e-7
    - {<<: *wheel, axis_b: [0, 1, 0]}
    - {<<: *wheel, axis_b: [0, 0, 1]}
  # Sensors of the GNB bus by their named presets (reference section 4; each figure the
  # reference does not give is an ASSUMPTION stated in adcs/sensors/*.py). BRITE carries a star
  # tracker (70 arcsec per axis; boresight +Z, sun and Earth exclusions: ASSUMPTIONS there),
  # no gyros. The EKF below reads them; the dumping law reads the magnetometer and the
  # wheel tachometers.
  sensors:
    # The magnetometer calibration the flight software uses (believed_*; adcs/sensors/magnetometer.py).
    # ASSUMPTION: the calibration recovered the default mounting errors (0.5 deg per axis, ~1 uT bias)
    # exactly; the source's three-point method is good to about +-1 deg (reference section 4).
    magnetometer: {preset: gnb_magnetometer, believed_misalignment_deg: [0.5, -0.5, 0.5], believed_bias_ut: [1.0, -1.0, 0.5]}
    sun_sensors: {preset: gnb_sun_sensors}
    star_tracker: {}
  # ASSUMPTION: 0.2 A m^2 per axis, typical of nanosatellite torque rods and coils; the
  # reference says only that three orthogonal magnetorquers dump momentum.
  magnetorquers: {max_dipole_a_m2: 0.2}


body_axes:
  # ASSUMPTION: the telescope looks along +X, perpendicular to the star tracker's +Z boresight
  # (the reference gives neither).
  telescope: [1, 0, 0]

initial:
  attitude: {quaternion: [0, 0, 0, 1]}
  rate_deg_s: [0, 0, 0]
  wheel_speed_rad_s: bias

flight_software:
  control_period_s: 1.0   # the GNB flight software runs at 1 Hz (reference section 2)
  # On-board ephemeris (adcs.fsw.ephemeris): the source says only that on-board ephemerides give
  # position, sun vector and field model (reference section 2). ASSUMPTION: BRITE carries no GPS:
  # its orbit is SGP4 of an element set uploaded at a ground pass and 3 days old when used
  # (tle_age_days 3, a few km along track), its clock set from the ground to within 0.5 s.
  # ASSUMPTION: the field model is IGRF-14 cut at degree 10 (a flight model's usual truncation)
  # at the run's date; the sun the almanac.
  ephemeris: {field_max_degree: 10, tle_age_days: 3, clock_offset_s: 0.5}
  # The GNB EKF (reference section 8) on the magnetometer, sun sensors and star tracker,
  # cascaded; without gyros the filter propagates the rate through the dynamics alone (no bias
  # states). Its noise figures are the defaults of adcs/fsw/estimator.py (each an ASSUMPTION
  # stated there). BRITE's filter leans on the star tracker and slow motion (reference 8).
  estimator:
    type: ekf
    update: cascaded
    estimate_gyro_bias: false
  # ASSUMPTION: gain 0.002 1/s (the momentum error perpendicular to the field decays in about
  # 8 min); the reference gives the dumping duty, not a gain.
  magnetorquer_law: {type: dumping, gain_per_s: 0.002}
  controller:
    type: pid             # BRITE uses PID against constant disturbances (reference sections 1, 7)
    # The reference: slow, settling ~120 s (section 1). ASSUMPTION: 5 % overshoot, as CanX-4&5.
    settling_time_s: 120.0
    overshoot_pct: 5.0
    axis_spread: 0.05     # axes designed for Ts, 0.95 Ts, 0.90 Ts to avoid repeated poles
  modes: [{time_s: 0, mode: passive}]   # determination only: no wheel or magnetorquer commands

environment:
  orbit:
    # BRITE-Toronto's own orbit (NORAD 40020, 2025-05-13 epoch, 685 km, 97.9 deg, 97.9 min). At
    # the epoch beta = -36.4 deg: the run starts in an eclipse (688 s left of it), then one
    # 32 min eclipse per orbit (from t = 4643 s).
    tle_name: BRITE-TORONTO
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
  duration_s: 6900        # 1000 s of quiescence and one orbit of 5874 s
  step_s: 0.1             # RK4 substep inside each 1 s control frame
  seed: 1

requirements:
  - file: ../requirements/brite.yaml
    ids: [DET-BRITE, DET-BRITE.X, DET-BRITE.Y, DET-BRITE.Z, DET-BRITE.ECLIPSE]
