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
    source: GNB ADCS reference section 9
    rationale: >
      Read as the 2 % settling time of the thruster pointing error (true attitude): after each
      target change, the time after which the error stays within 2 % of the commanded slew angle,
      judged up to the next change of the command or 150 s after the change, whichever comes
      first. ASSUMPTION: the 150 s (three times the limit): a slew is a transient, and an
      excursion of the determination error long into a hold (in eclipse) is AC.07's concern,
      not the slew's. The worst target change is the measured value; a change the run (or the
      next command) cuts short before it settles or 50 s elapse is left out, with a note.
    signal: pointing_error_thruster
    trigger: {upon: target_change}
    metric: {type: settling_time, band_fraction: 0.02, window: {value: 150, unit: s}}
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
