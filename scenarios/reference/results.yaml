# The source's published results as data (GNB ADCS reference section 11, the source's chapter 5),
# each judged by the same machinery as a requirement: `comparison: within` a tolerance of the
# source's value (docs/requirements-language.md). The reference scenarios of this folder select
# them; docs/validation.md sets each beside the tool's value (scripts/validation_report.py).
#
# The tolerance bands, fixed before the runs were judged: ASSUMPTION +-25 % of the source's value
# (the source gives its figures as "about", from one simulation each, with an unstated inertia and
# filter tuning), except the share of firings within 5 deg, judged to +-1 percentage point (one
# firing in about a hundred; the share cannot exceed 100 %).
#
# Per Euler angle: the source's figures are RMS per Euler angle of the determination error. For
# errors of a few degrees or less the 3-2-1 Euler angles of the error rotation equal the
# components of its rotation vector (determination_error_b) to first order, so the components are
# judged (the second-order difference is below 0.1 % of the angle at 2.3 deg).
requirements:
  - id: SRC.BRITE.DET.ROLL
    text: BRITE determination 0.0160 deg RMS per Euler angle during about 2000 s of observation (body x).
    applies_to: [BRITE]
    source: GNB ADCS reference section 11 (published results, BRITE determination)
    rationale: >
      The x component of the determination error (rotation vector from the estimated to the true
      attitude), RMS over the scheduled observations (the scenario's 2000 s of observation).
    signal: determination_error_b
    component: 0
    scope: {while: [observing]}
    metric: rms
    comparison: within
    limit: {value: 0.0160, unit: deg}
    tolerance: {value: 0.0040, unit: deg}

  - id: SRC.BRITE.DET.PITCH
    text: BRITE determination 0.0160 deg RMS per Euler angle during about 2000 s of observation (body y).
    applies_to: [BRITE]
    source: GNB ADCS reference section 11 (published results, BRITE determination)
    rationale: As SRC.BRITE.DET.ROLL, the y component.
    signal: determination_error_b
    component: 1
    scope: {while: [observing]}
    metric: rms
    comparison: within
    limit: {value: 0.0160, unit: deg}
    tolerance: {value: 0.0040, unit: deg}

  - id: SRC.BRITE.DET.YAW
    text: BRITE determination 0.0160 deg RMS per Euler angle during about 2000 s of observation (body z).
    applies_to: [BRITE]
    source: GNB ADCS reference section 11 (published results, BRITE determination)
    rationale: As SRC.BRITE.DET.ROLL, the z component.
    signal: determination_error_b
    component: 2
    scope: {while: [observing]}
    metric: rms
    comparison: within
    limit: {value: 0.0160, unit: deg}
    tolerance: {value: 0.0040, unit: deg}

  - id: SRC.BRITE.DET.SLEW
    text: BRITE determination rises to about 0.07 deg RMS during slews.
    applies_to: [BRITE]
    source: GNB ADCS reference section 11 (published results, BRITE determination)
    rationale: >
      Each slew is the 300 s after a target change (the ~120 s PID settling with margin; the
      observations start 500 s after it). The per-axis figure is judged on the largest absolute
      component at each sample (reduce max_abs), an upper bound of each axis's RMS. Every slew
      must be within the band ("rises to about 0.07 deg" read as each slew, not only the worst).
    signal: determination_error_b
    reduce: max_abs
    trigger: {upon: target_change, for: {value: 300, unit: s}}
    metric: rms
    comparison: within
    limit: {value: 0.07, unit: deg}
    tolerance: {value: 0.0175, unit: deg}

  - id: SRC.CANX.DET.X
    text: CanX-4&5 determination no better than about 2.3 deg RMS per axis over the mission (body x).
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 11 (published results, CanX-4&5 determination)
    rationale: >
      The x component of the determination error, RMS over the whole run (the mission's phases:
      PCO, reconfiguration, ATO), sunlit and eclipse alike.
    signal: determination_error_b
    component: 0
    metric: rms
    comparison: within
    limit: {value: 2.3, unit: deg}
    tolerance: {value: 0.575, unit: deg}

  - id: SRC.CANX.DET.Y
    text: CanX-4&5 determination no better than about 2.3 deg RMS per axis over the mission (body y).
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 11 (published results, CanX-4&5 determination)
    rationale: As SRC.CANX.DET.X, the y component.
    signal: determination_error_b
    component: 1
    metric: rms
    comparison: within
    limit: {value: 2.3, unit: deg}
    tolerance: {value: 0.575, unit: deg}

  - id: SRC.CANX.DET.Z
    text: CanX-4&5 determination no better than about 2.3 deg RMS per axis over the mission (body z).
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 11 (published results, CanX-4&5 determination)
    rationale: As SRC.CANX.DET.X, the z component.
    signal: determination_error_b
    component: 2
    metric: rms
    comparison: within
    limit: {value: 2.3, unit: deg}
    tolerance: {value: 0.575, unit: deg}

  - id: SRC.CANX.DET.ECLIPSE
    text: CanX-4&5 determination has large excursions in eclipse.
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 11 (published results, CanX-4&5 determination)
    rationale: >
      "Large excursions" read as: in eclipse, the largest per-axis determination error exceeds
      the source's mission RMS per axis (2.3 deg). Not a band: the source gives no size.
    signal: determination_error_b
    reduce: max_abs
    scope: {while: [eclipse]}
    metric: max
    comparison: ">="
    limit: {value: 2.3, unit: deg}

  - id: SRC.CANX.FIRE.MEAN
    text: CanX-4&5 thrust pointing error at firing, mean 2.31 deg.
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 11 (published results, thrust pointing at firing)
    rationale: The thruster pointing error (true attitude) at each firing, the mean over the firings.
    signal: pointing_error_thruster
    trigger: {upon: thruster_firing}
    metric: {type: at_events, reduce: mean}
    comparison: within
    limit: {value: 2.31, unit: deg}
    tolerance: {value: 0.5775, unit: deg}

  - id: SRC.CANX.FIRE.STD
    text: CanX-4&5 thrust pointing error at firing, standard deviation 1.13 deg.
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 11 (published results, thrust pointing at firing)
    rationale: >
      The standard deviation over the firings of the pointing error at each firing (population
      std; the source does not say which, and over ~170 firings the two differ by 0.3 %).
    signal: pointing_error_thruster
    trigger: {upon: thruster_firing}
    metric: {type: at_events, reduce: std}
    comparison: within
    limit: {value: 1.13, unit: deg}
    tolerance: {value: 0.2825, unit: deg}

  - id: SRC.CANX.FIRE.WITHIN5
    text: CanX-4&5 thrust pointing at firing, 99.09 % of firings within 5 deg.
    applies_to: [CanX-4&5]
    source: GNB ADCS reference section 11 (published results, thrust pointing at firing)
    rationale: The share of the firings whose pointing error at the firing is within 5 deg.
    signal: pointing_error_thruster
    trigger: {upon: thruster_firing}
    metric: {type: fraction_within, bound: {value: 5, unit: deg}}
    comparison: within
    limit: {value: 99.09, unit: "%"}
    tolerance: {value: 1.0, unit: "%"}
