# CanX-4&5 attitude requirements: GNB ADCS reference section 9 (numbering as in the source).
# The language of every key: docs/requirements-language.md.
requirements:
  - id: AC.07
    text: Attitude determination better than 1 deg RMS.
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 9 (the source's driver is the total thruster pointing error below 5 deg)
    rationale: >
      The angle between the estimated and the true attitude (determination_error), RMS over the
      whole run: sunlit and eclipse alike, the filter's convergence from its initial error included
      (the source states no settling allowance). With the truth estimator the error is zero.
    signal: determination_error
    metric: rms
    comparison: "<="
    limit: {value: 1, unit: deg}

  - id: AC.16
    text: Slew the thruster up to 90 deg within at most 50 s.
    applies_to: [CanX-4&5]
    source: >
      GNB ADCS reference section 9; read as the source used it, section 11: "The source read AC.16
      as a controller-design specification (2 % settling within 50 s for slews up to 90 deg) and
      checked it on design slews, not under the guidance"; section 7: "CanX-4&5: 2 % settling <=
      50 s, 5 % overshoot, PD"
    rationale: >
      A capability test of the controller, judged on design slews: scenarios/canx45_slew30.yaml,
      canx45_slew60.yaml and canx45_slew90.yaml (30, 60 and 90 deg from a hold at the nominal
      25 rad/s wheel bias), the in-orbit 90 deg slew of canx45_disturbed_orbit.yaml and the
      controller and filter studies. The 2 % settling time of the thruster pointing error (true
      attitude): after each target change, the time after which the error stays within 2 % of the
      commanded slew angle, judged up to the next change of the command or 150 s after the change,
      whichever comes first. ASSUMPTION: the 150 s (three times the limit): a slew is a transient,
      and an excursion of the determination error long into a hold (in eclipse) is AC.07's
      concern, not the slew's. The worst target change is the measured value; a change the run
      (or the next command) cuts short before it settles or 50 s elapse is left out, with a note.
      Under the thrust guidance the same words are judged as AC.16.G.
    signal: pointing_error_thruster
    trigger: {upon: target_change}
    metric: {type: settling_time, band_fraction: 0.02, window: {value: 150, unit: s}}
    comparison: "<="
    limit: {value: 50, unit: s}

  - id: AC.16.G
    text: Slew the thruster up to 90 deg within at most 50 s (under the formation-flying guidance).
    applies_to: [CanX-4&5]
    source: >
      GNB ADCS reference section 9; section 11: "One sentence reads it with AC.17: slew up to 90 deg
      within 50 s, to the 5 deg accuracy"; section 10: targets every 65 s, "typically 15-20 deg
      apart (average shift about 14 deg)", an adjusted target after 55 s
    rationale: >
      AC.16 under guidance (canx45_pco, _reconfig, _ato, _mission and the source's campaign in
      scenarios/reference/): after each new target of the guidance (target_change; the
      adjustments 55-59 s into the cycle are not new targets), the time after which the thruster
      pointing error (true attitude) stays within a fixed 5 deg, judged up to the next command
      change (the first adjustment) or 150 s, whichever comes first; limit 50 s. The band is
      AC.17's 5 deg, as the source's own sentence reads AC.16 with AC.17 ("to the 5 deg
      accuracy"). Not 2 % of each shift: 2 % of the 8-14 deg guidance shifts is 0.16-0.28 deg, at
      the determination floor (0.15-0.28 deg RMS in sunlight, 0.6-1.1 deg in eclipse, docs/results.md),
      so it would judge the filter, not the slew. Not the 1.8 deg that is 2 % of the 90 deg design
      slew either: that band is the capability test's (AC.16) carried to every shift, and it still
      sits inside the eclipse determination error (up to 2-4 deg), which is AC.07's concern. 5 deg
      is what the thrusters need at the firing, the purpose of the slew.
    signal: pointing_error_thruster
    trigger: {upon: target_change}
    metric: {type: settling_time, band: {value: 5, unit: deg}, window: {value: 150, unit: s}}
    comparison: "<="
    limit: {value: 50, unit: s}

  - id: AC.17
    text: 5 deg RMS accuracy pointing the thruster.
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 9
    rationale: >
      Evaluated at the moment of firing: the thruster pointing error (angle between body +X and the
      commanded thrust direction) at the first sample at or after each thruster firing, RMS over
      the firings of the run. Between firings the thruster direction does not matter.
    signal: pointing_error_thruster
    trigger: {upon: thruster_firing}
    metric: {type: at_events, reduce: rms}
    comparison: "<="
    limit: {value: 5, unit: deg}
