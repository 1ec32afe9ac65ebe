# Variant of brite_source.yaml (read it first): the same set-up with a BRITE-tuned filter, the
# sensitivity of the reproduction to the filter tuning the source does not give. Everything else
# is brite_source.yaml's, line for line.
name: brite_source_tuned
description: >
  brite_source.yaml with a BRITE-tuned filter (process-noise torque 0.001 mN m instead of the
  CanX-4&5 default 0.05 mN m). The source's BRITE campaign set-up (reference section 11): 6000 s in CanX-2's orbit, 1000 s of
  determination only, then five star fields 16 min apart, each observed for 400 s (2000 s in all);
  the payload-bay star tracker as simple noise.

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
  # tracker, no gyros (reference section 11). The EKF below reads them; the dumping law reads the magnetometer and the
  # wheel tachometers.
  sensors:
    # The magnetometer calibration the flight software uses (believed_*; adcs/sensors/magnetometer.py).
    # ASSUMPTION: the calibration recovered the default mounting errors (0.5 deg per axis, ~1 uT bias)
    # exactly; the source's three-point method is good to about +-1 deg (reference section 4).
    magnetometer: {preset: gnb_magnetometer, believed_misalignment_deg: [0.5, -0.5, 0.5], believed_bias_ut: [1.0, -1.0, 0.5]}
    sun_sensors: {preset: gnb_sun_sensors}
    # The payload-bay tracker, co-aligned with the telescope (reference section 11: "in the payload
    # bay with the telescope"), 70 arcsec per axis (section 4), "modelled as simple noise": no sun
    # exclusion, and no margin above the limb (the Earth itself still occults it, but every field
    # below stays at least 3 deg above the limb over the orbit: none is occulted).
    star_tracker: {boresight_b: [1, 0, 0], sun_exclusion_deg: 0, earth_exclusion_deg: 0}
  # ASSUMPTION: 0.2 A m^2 per axis, typical of nanosatellite torque rods and coils; the
  # reference says only that three orthogonal magnetorquers dump momentum.
  magnetorquers: {max_dipole_a_m2: 0.2}


body_axes:
  # ASSUMPTION: the telescope looks along +X (the reference does not say); the tracker shares it.
  telescope: [1, 0, 0]

initial:
  # ASSUMPTION: the determination-only period starts at the first field's attitude (the source
  # gives no initial state). Flown first from [0, 0, 0, 1], the tracker's boresight faced the Earth
  # for the whole 1000 s (no reading) and the first slew was 62 deg.
  attitude: {quaternion: [-0.034715, -0.058168, -0.511303, 0.856726]}
  rate_deg_s: [0, 0, 0]
  wheel_speed_rad_s: bias

flight_software:
  control_period_s: 1.0   # the GNB flight software runs at 1 Hz (reference section 2)
  # "A quiescent determination-only period (about 1000 s) precedes active operations" (reference
  # section 11): no wheel or magnetorquer commands before t = 1000 s.
  modes: [{time_s: 0, mode: passive}, {time_s: 1000, mode: active}]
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
    # DESIGN CHOICE (the sensitivity to the tuning the source does not give, reference section
    # 11): BRITE's slow PID and 40 rad/s wheels leave far less unmodelled torque than CanX-4&5's
    # 50 s slews, so the torque process noise is cut from the default 0.05 mN m (sized for the
    # CanX-4&5 wheel lag during a slew) to 0.001 mN m, the order of the disturbance torques.
    process_noise: {torque_mn_m: 0.001}
  # ASSUMPTION: gain 0.002 1/s (the momentum error perpendicular to the field decays in about
  # 8 min); the reference gives the dumping duty, not a gain.
  magnetorquer_law: {type: dumping, gain_per_s: 0.002}
  controller:
    type: pid             # BRITE uses PID against constant disturbances (reference sections 1, 7)
    # The reference: slow, settling ~120 s (section 1). ASSUMPTION: 5 % overshoot, as CanX-4&5.
    settling_time_s: 120.0
    overshoot_pct: 5.0
    axis_spread: 0.05     # axes designed for Ts, 0.95 Ts, 0.90 Ts to avoid repeated poles

# "In the simulation the targets changed every ~16 min" (reference section 11): five targets 960 s
# apart from the end of the determination-only period. ASSUMPTION: the fields (the source names
# none). The first is the anti-sun orbit normal of CanX-2's orbit at the epoch (135 deg from the
# sun, 23 deg above the Earth's limb all orbit); the others are it tilted by 20 deg towards four
# directions 90 deg apart (116-153 deg from the sun, >= 3 deg above the limb), so the slews are 20
# and 28 deg. The telescope (+X) points at the field; the roll keeps body +Z nearest inertial +Z.
# Quaternions computed from the TLE at its epoch with adcs.environment (sgp4, sun_teme).
targets:
  - {time_s: 1000, attitude: {quaternion: [-0.034715, -0.058168, -0.511303, 0.856726]}}
  - {time_s: 1960, attitude: {quaternion: [-0.041678, -0.04809, -0.653603, 0.754157]}}
  - {time_s: 2920, attitude: {quaternion: [0.054599, 0.091485, -0.509564, 0.853812]}}
  - {time_s: 3880, attitude: {quaternion: [-0.02254, -0.059512, -0.353475, 0.933277]}}
  - {time_s: 4840, attitude: {quaternion: [-0.122975, -0.206053, -0.497507, 0.83361]}}

# "Averaged over about 2000 s of observation" (reference section 11). ASSUMPTION: each field is
# observed for 400 s from 500 s after its slew began (past the ~120 s PID settling with margin),
# ending 60 s before the next slew: 5 x 400 s = 2000 s.
observations:
  - {start_s: 1500, duration_s: 400}
  - {start_s: 2460, duration_s: 400}
  - {start_s: 3420, duration_s: 400}
  - {start_s: 4380, duration_s: 400}
  - {start_s: 5340, duration_s: 400}

environment:
  orbit:
    # CanX-2's orbit, where the source flew every simulation (reference sections 3 and 11): the
    # 2024 set (580 km, 97.8 deg, 96.2 min); at its epoch beta = 45.0 deg and one ~30 min eclipse
    # per orbit (from t = 2310 s to 4090 s), near the source's "eclipses up to about 35 min".
    # ASSUMPTION: the 2024 set, not the 2017 one (adcs/data/tle/README.md): at the 2017 set's
    # epoch beta = 67 deg and the orbit has no eclipse, unlike the source's.
    tle_name: CANX-2 (2024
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
  # The source: "6000 s of simulated time took about 120 s" (reference section 3).
  duration_s: 6000
  step_s: 0.1             # RK4 substep inside each 1 s control frame
  seed: 1

requirements:
  - file: ../../requirements/brite.yaml
  - file: results.yaml
    ids: [SRC.BRITE.DET.ROLL, SRC.BRITE.DET.PITCH, SRC.BRITE.DET.YAW, SRC.BRITE.DET.SLEW]
