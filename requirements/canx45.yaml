# CanX-4&5 attitude requirements (GNB ADCS reference section 9; numbering as in the source).
requirements:
  - id: AC.16
    text: Slew the thruster up to 90 deg within at most 50 s.
    applies_to: [CanX-4&5]
    # Read as the 2 % settling time of the thruster pointing error: the time after a target
    # change after which the error stays within 2 % of the commanded slew angle.
    metric: settling_time
    signal: pointing_error_thruster
    trigger: target_change
    band_fraction: 0.02
    comparison: "<="
    limit: {value: 50, unit: s}
