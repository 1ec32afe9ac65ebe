# Controller comparison study (flight-software issue; GNB ADCS reference section 7): the same
# six 30-90 deg slews on the non-linear plant (Sinclair wheels, preset sinclair_rw,
# 25 rad/s bias) with the mission's models in its orbit (CanX-4's: sensors, the cascaded EKF,
# every disturbance, magnetorquer dumping; the 760 s lie in sunlight, before the first
# eclipse), with the butterworth design. Compare
# findings.txt (settling and overshoot per slew) and controller_design.txt across
# controller_pd.yaml, controller_lqr.yaml and controller_butterworth.yaml.
name: controller_butterworth
description: Six 30-90 deg slews, butterworth controller, the mission's models in CanX-4's orbit (EKF, sensors, disturbances).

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
  # The mission's sensors by their named presets (as canx45_ato.yaml): gyros, magnetometer,
  # sun sensors; 0.2 A m^2 magnetorquers (ASSUMPTION, as there).
  sensors:
    gyro: {preset: adis16251}
    # The magnetometer calibration the flight software uses (believed_*; adcs/sensors/magnetometer.py).
    # ASSUMPTION: the calibration recovered the default mounting errors (0.5 deg per axis, ~1 uT bias)
    # exactly; the source's three-point method is good to about +-1 deg (reference section 4).
    magnetometer: {preset: gnb_magnetometer, believed_misalignment_deg: [0.5, -0.5, 0.5], believed_bias_ut: [1.0, -1.0, 0.5]}
    sun_sensors: {preset: gnb_sun_sensors}
  magnetorquers: {max_dipole_a_m2: 0.2}

body_axes:
  thruster: [1, 0, 0]     # +X face carries the thrusters (reference section 1)
  gps_antenna: [0, 1, 0]  # +Y face carries the GPS antenna

initial:
  attitude: {quaternion: [0, 0, 0, 1]}
  rate_deg_s: [0, 0, 0]
  wheel_speed_rad_s: bias

flight_software:
  control_period_s: 1.0
  # On-board ephemeris (adcs.fsw.ephemeris): the source says only that on-board ephemerides give
  # position, sun vector and field model (reference section 2). ASSUMPTION: CanX-4&5 carry GPS
  # receivers (the +Y GPS antenna, reference section 1), so the on-board position and time are
  # GPS's, far better than any element set: flown as the truth's orbit (tle_age_days 0) and
  # clock (0 s). ASSUMPTION: the field model is IGRF-14 cut at degree 10 (a flight model's usual
  # truncation; 20 nT, 80 arcsec in direction at 600 km) at the run's date; the sun the almanac.
  ephemeris: {field_max_degree: 10, tle_age_days: 0, clock_offset_s: 0.0}
  estimator: {type: ekf, update: cascaded, gyro_power_cycle_s: 3000}   # the mission's filter (canx45_ato.yaml)
  magnetorquer_law: {type: dumping, gain_per_s: 0.002}                # ASSUMPTION, as canx45_ato.yaml
  controller:
    type: butterworth     # two poles from the specs, four from the 4th-order Butterworth prototype x wn
    settling_time_s: 30.0
    overshoot_pct: 5.0

targets:                  # six slews of 30-90 deg about changing axes, 120 s apart
  - {time_s: 10.0, attitude: {axis: [0, 0.6, 0.8], angle_deg: 30}}
  - {time_s: 130.0, attitude: {axis: [0, 0.6, 0.8], angle_deg: 90}}
  - {time_s: 250.0, attitude: {axis: [1, 0, 0], angle_deg: 45}}
  - {time_s: 370.0, attitude: {axis: [0.577, 0.577, 0.577], angle_deg: -60}}
  - {time_s: 490.0, attitude: {axis: [0, 0, 1], angle_deg: 0}}
  - {time_s: 610.0, attitude: {axis: [0.6, -0.8, 0], angle_deg: 90}}

environment:
  orbit:
    # The mission's orbit: CanX-4's own (NORAD 40055, 2025-10-26 epoch); at the epoch beta =
    # -45.4 deg, the first eclipse at t = 1581 s (after this run).
    tle_name: CANX-4
  shadow: {model: conical}
  disturbances:   # all four at the defaults of adcs/environment/config.py (as the missions)
    gravity_gradient: {enabled: true}
    aero: {enabled: true}
    srp: {enabled: true}
    magnetic: {enabled: true}

simulation:
  duration_s: 760
  step_s: 0.1
  seed: 1

requirements:
  - file: ../../requirements/canx45.yaml
    ids: [AC.16]
