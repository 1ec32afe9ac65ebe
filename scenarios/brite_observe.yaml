# BRITE active operations over three orbits (reference section 10): each orbit a slew to a new
# inertially fixed star field and a 15 min observation of it (in the orbit's eclipse). PID controller, wheels biased at
# 40 rad/s, magnetorquer momentum dumping, every disturbance on. Requirements AC.10-AC.13 and
# DET-BRITE (requirements/brite.yaml). Sources: GNB ADCS reference sections 1, 4-10. Every
# figure the source does not give is marked ASSUMPTION with its reason.
name: brite_observe
description: >
  Three orbits (17,700 s) of BRITE-Toronto's orbit: at the start of each orbit a slew to a new
  star field, a 15 min observation of it in the orbit's eclipse; payload-bay star tracker, sun sensors, magnetometer, the
  cascaded EKF, PID control, magnetorquer dumping, all disturbances.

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
  # tracker (70 arcsec per axis; sun and Earth exclusions: ASSUMPTIONS there), no gyros. The EKF
  # below reads them; the dumping law reads the magnetometer and the wheel tachometers.
  sensors:
    # The magnetometer calibration the flight software uses (believed_*; adcs/sensors/magnetometer.py).
    # ASSUMPTION: the calibration recovered the default mounting errors (0.5 deg per axis, ~1 uT bias)
    # exactly; the source's three-point method is good to about +-1 deg (reference section 4).
    magnetometer: {preset: gnb_magnetometer, believed_misalignment_deg: [0.5, -0.5, 0.5], believed_bias_ut: [1.0, -1.0, 0.5]}
    sun_sensors: {preset: gnb_sun_sensors}
    # The tracker sits in the payload bay with the telescope (reference section 11), co-aligned
    # with it (+X, as scenarios/reference/brite_source*.yaml): it sees the star field whenever the
    # telescope does. Unlike the source's "simple noise" it keeps the realistic exclusions (the
    # defaults of adcs/sensors/star_tracker.py, ASSUMPTIONS there: 30 deg from the sun, 20 deg
    # above the Earth's limb): outside the observations it may be blinded, and that stays visible.
    star_tracker: {boresight_b: [1, 0, 0]}
  # ASSUMPTION: 0.2 A m^2 per axis, typical of nanosatellite torque rods and coils; the
  # reference says only that three orthogonal magnetorquers dump momentum.
  magnetorquers: {max_dipole_a_m2: 0.2}


body_axes:
  # ASSUMPTION: the telescope looks along +X (the reference does not say); the tracker shares it.
  telescope: [1, 0, 0]

initial:
  # ASSUMPTION: the run starts 60 deg (about body +Z) from the first field, as the earlier fields'
  # first slew did. From [0, 0, 0, 1] the first field is a 175 deg slew, and the PID's integral was
  # still unwinding through the first observation (AC.11's 60 s excursion 7.4 arcmin there, 2.2-2.3 in
  # the others).
  attitude: {quaternion: [0.09121, -0.036756, -0.783644, 0.613377]}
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

# ASSUMPTION: the star fields (the reference names none): three inertially fixed fields, one per
# orbit of 5874 s (97.9 min), each held from its slew to the next, chosen to be observable (reference
# section 10: away from the sun, above the Earth's limb) through their observation and through the
# rest of the eclipse they are held in, so that the payload-bay tracker reads in every eclipse
# (the sun sensors cover the day). Each is the anti-sun orbit normal n tilted by theta towards
# cos(phi) r + sin(phi) v (r the zenith and v the along-track direction at the observation's
# middle): (theta, phi) = (20, 30), (40, 30), (30, 60) deg, slews of 20-21 deg between them.
# Through each observation the telescope stays 146-166 deg from the sun and 27-47 deg above the
# Earth's limb, and through the eclipse it is held in at least 25 deg above it (clear of the
# tracker's 20 deg margin): from BRITE-Toronto's TLE and the almanac (adcs.environment, the run's
# own timeline), confirmed on the recorded flight (the tracker reads through every observation).
# The telescope (+X) points at the field; the roll keeps body +Z nearest inertial +Z.
# (Observing in daylight instead, a field high enough above the limb then is below it half an
# orbit later: the tracker was blind in every eclipse, and without gyros the filter's error grew
# to 5 deg RMS there, 22 deg at most, the next slew starting from it.)
targets:
  - time_s: 300.0
    attitude: {quaternion: [0.097368, 0.013773, -0.985344, 0.139378]}
  - time_s: 6174
    attitude: {quaternion: [0.11025, 0.036395, -0.943174, 0.311357]}
  - time_s: 12048
    attitude: {quaternion: [-0.018931, -0.004117, -0.976972, 0.212486]}

# One 15 min observation per orbit (reference section 10). ASSUMPTION: each in the orbit's eclipse
# (from 4649, 10523 and 16398 s), starting about 100 s after it begins: star photometry without
# stray sunlight, and the tracker sees the field.
observations:
  - {start_s: 4743, duration_s: 900.0}
  - {start_s: 10617, duration_s: 900.0}
  - {start_s: 16491, duration_s: 900.0}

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
  duration_s: 17700       # three orbits of 5874 s
  step_s: 0.1             # RK4 substep inside each 1 s control frame
  seed: 1

requirements:
  - file: ../requirements/brite.yaml
