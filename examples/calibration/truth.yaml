# The truths examples/calibration/*.csv were generated with (scripts/make_calibration_examples.py)
magnetometer:
  preset: gnb_magnetometer
  enabled: true
  mounting_q_sb:
  - 0.0
  - 0.0
  - 0.0
  - 1.0
  gain_counts_per_ut:
  - 20.3
  - 19.6
  - 10.2
  misalignment_deg:
  - 0.5
  - -0.5
  - 0.5
  bias_ut:
  - 1.0
  - -1.0
  - 0.5
  noise_std_counts:
  - 1.0
  - 1.0
  - 1.0
  believed_gain_counts_per_ut: null
  believed_misalignment_deg: null
  believed_bias_ut: null
  availability_period_s: 10.0
  available_fraction: 0.8
sun_sensor_fine:
  gap_mm: 0.93
  pixel_pitch_um: 6.5
  pixels_per_axis: 256
  origin_offset_px:
  - 3.3
  - -2.1
  fov_half_angle_deg: 60.0
  believed_gap_mm: null
  believed_pixel_pitch_um: null
  believed_origin_offset_px: null
  centroid_noise_px: 0.0
  min_sunlit_fraction: 0.5
sun_sensor_rig_tilt_deg:
- 0.4
- -0.3
gyro:
  preset: adis16251
  enabled: true
  noise_std_deg_s: 0.0064
  in_run_bias_std_deg_s: 0.07
  on_off_bias_std_deg_s: 0.025
  on_off_hold_s: 3000.0
  scale_factor_error:
  - 0.012
  - -0.008
  - 0.005
  believed_scale_factor_error: null
  lsb_deg_s: 0.00458
  range_deg_s: 20.0
  bartlett_n: 32
  sample_time_ms: 3.90625
wheel:
  preset: sinclair_rw
  axis_b:
  - 1.0
  - 0.0
  - 0.0
  max_torque_mn_m: 1.0
  max_speed_rpm: 6000.0
  viscous_damping_n_m_s: 1.2e-07
  coulomb_friction_mn_m: 0.0001
  speed_noise_rad_s: 0.05
  speed_lsb_rad_s: 0.01
  torque_loop_settling_s: null
wheel_life_test:
  damping_n_m_s_per_test:
  - 1.2e-07
  - 1.212e-07
  - 1.2239999999999998e-07
  - 1.236e-07
  - 1.248e-07
  - 1.26e-07
  - 1.272e-07
  - 1.2839999999999999e-07
  - 1.296e-07
  - 1.9620000000000002e-07
  - 1.98e-07
  - 1.998e-07
  run_up_torque_mn_m: 0.06
  degraded_from_test: 10
