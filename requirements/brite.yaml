# BRITE attitude requirements: GNB ADCS reference section 9 (numbering as in the source).
# The telescope's boresight is the scenario's body axis `telescope` (signal
# pointing_error_telescope); observations are the scenario's `observations` (condition
# `observing`). The language of every key: docs/requirements-language.md.
requirements:
  - id: AC.10
    text: Pointing accuracy of the telescope 0.5 deg RMS.
    applies_to: [BRITE]
    source: GNB ADCS reference section 9 ("0.5 deg accuracy RMS ... with a stability of 1.5 arc-minutes")
    rationale: >
      The angle between the telescope boresight and its target direction, RMS over every sample
      while an observation is scheduled (the slews between observations are not held to it).
    signal: pointing_error_telescope
    scope: {while: [observing]}
    metric: rms
    comparison: "<="
    limit: {value: 0.5, unit: deg}

  - id: AC.11
    text: Pointing stability 1.5 arcmin.
    applies_to: [BRITE]
    source: >
      GNB ADCS reference section 9 ("0.5 deg accuracy RMS ... with a stability of 1.5 arc-minutes",
      the pointing of the telescope, as AC.10); "Stability has no stated averaging window: a
      requirement file must state the one it uses"
    rationale: >
      Judged on the telescope boresight, as AC.10: the largest peak-to-peak change, over any 60 s
      inside an observation, of the boresight's pointing error (pointing_error_telescope, the
      angle between the boresight and its target direction, true attitude). Two choices are
      stated separately. (1) The averaging window: the source states none. ASSUMPTION: 60 s, the
      longest exposure a BRITE photometry frame plausibly uses. (2) The roll about the boresight:
      the reference gives no roll requirement (section 9 states the telescope's pointing only), so
      the roll is not judged; it turns the field about the boresight, not the boresight off it.
      (The earlier reading, every component of attitude_error_b, counted the roll in.) The angle
      is a magnitude: a boresight circling its target at a constant angle would read as stable;
      its components across the boresight (attitude_error_b[1], [2] for the +X telescope) would
      show such motion, but they depend on the axis the scenario names, and the requirement does not.
    signal: pointing_error_telescope
    scope: {while: [observing]}
    metric: {type: stability, measure: peak_to_peak, interval: {value: 60, unit: s}}
    comparison: "<="
    limit: {value: 1.5, unit: arcmin}

  - id: AC.12
    text: Hold a target star field for at least 15 min of each orbital period.
    applies_to: [BRITE]
    source: GNB ADCS reference section 9
    rationale: >
      In each complete orbit of the run, the longest continuous interval during which the
      telescope is within AC.10's 0.5 deg of its target. An incomplete last orbit is not judged;
      a run shorter than one orbit is untested.
    signal: pointing_error_telescope
    scope: {per_orbit: true}
    metric: {type: lock_duration, bound: {value: 0.5, unit: deg}}
    comparison: ">="
    limit: {value: 15, unit: min}

  - id: AC.13
    text: >
      Slew to the target field and settle to the accuracy and stability limits defined in AC.10
      and AC.11 within the orbital period minus the image duration minus the longest eclipse.
    applies_to: [BRITE]
    source: GNB ADCS reference section 9 (about 97 - 15 - 35 = 47 min in CanX-2's orbit)
    rationale: >
      After each target change, the time until the telescope error stays within AC.10's 0.5 deg
      up to the end of the observation of that field (trigger until observation_end: the window
      ends just before the next observation_end, or at the next target change if that comes
      first, or at the run's end). The field must be acquired and held through its observation;
      after the observation ends the attitude is not held to it (the eclipse that may follow is
      judged by DET-BRITE.ECLIPSE, not here). The budget is measured from the run, not fixed at
      47 min: the orbit period (mean osculating semi-major axis), less the longest eclipse in the
      run, less the longest scheduled observation. AC.11's stability is judged by AC.11 itself,
      not here.
    signal: pointing_error_telescope
    trigger: {upon: target_change, until: observation_end}
    metric: {type: settling_time, band: {value: 0.5, unit: deg}}
    comparison: "<="
    limit: {from: orbit_period, minus: [longest_eclipse, observation_duration], unit: min}

  # DET-BRITE: the source's windows (reference section 11): "0.0160 deg RMS per Euler angle,
  # averaged over about 2000 s of observation", and "a quiescent determination-only period
  # (about 1000 s) precedes active operations". The scope is their OR: while observing or in
  # the passive (determination-only) mode. Per axis as the source judged it (its figure, per
  # Euler angle, "barely meets the 0.0167 deg requirement"), and the total angle; the components
  # of determination_error_b (rotation vector from the estimated to the true attitude) equal the
  # 3-2-1 Euler angles of the error to first order (scenarios/reference/results.yaml). Eclipse
  # is judged on its own (DET-BRITE.ECLIPSE), so that the star tracker's blindness stays visible.
  - id: DET-BRITE
    text: Attitude determination 60 arcsec RMS during target acquisition.
    applies_to: [BRITE]
    source: GNB ADCS reference section 9; the windows from section 11 (see the comment above)
    rationale: >
      The total angle between the estimated and the true attitude (determination_error), RMS over
      the samples where an observation is scheduled or the flight software is in its passive
      (determination-only) mode: "during target acquisition" read as the source's own windows,
      the observations and the quiescent determination-only period. The slews between
      observations are not in it (the source gives them separately, about 0.07 deg RMS), nor are
      holds outside an observation. The total is at most sqrt(3) times the per-axis figure.
    signal: determination_error
    scope: {while: [{any_of: [observing, mode_passive]}]}
    metric: rms
    comparison: "<="
    limit: {value: 60, unit: arcsec}

  - id: DET-BRITE.X
    text: Attitude determination 60 arcsec RMS during target acquisition (per axis, body x).
    applies_to: [BRITE]
    source: GNB ADCS reference sections 9 and 11 (per Euler angle)
    rationale: As DET-BRITE, the x component of determination_error_b (per axis, as the source judged it).
    signal: determination_error_b
    component: 0
    scope: {while: [{any_of: [observing, mode_passive]}]}
    metric: rms
    comparison: "<="
    limit: {value: 60, unit: arcsec}

  - id: DET-BRITE.Y
    text: Attitude determination 60 arcsec RMS during target acquisition (per axis, body y).
    applies_to: [BRITE]
    source: GNB ADCS reference sections 9 and 11 (per Euler angle)
    rationale: As DET-BRITE.X, the y component.
    signal: determination_error_b
    component: 1
    scope: {while: [{any_of: [observing, mode_passive]}]}
    metric: rms
    comparison: "<="
    limit: {value: 60, unit: arcsec}

  - id: DET-BRITE.Z
    text: Attitude determination 60 arcsec RMS during target acquisition (per axis, body z).
    applies_to: [BRITE]
    source: GNB ADCS reference sections 9 and 11 (per Euler angle)
    rationale: As DET-BRITE.X, the z component.
    signal: determination_error_b
    component: 2
    scope: {while: [{any_of: [observing, mode_passive]}]}
    metric: rms
    comparison: "<="
    limit: {value: 60, unit: arcsec}

  - id: DET-BRITE.ECLIPSE
    text: Attitude determination 60 arcsec RMS during target acquisition, held in eclipse too.
    applies_to: [BRITE]
    source: >
      Derived from DET-BRITE (GNB ADCS reference section 9); section 11: the source's tracker was
      "modelled as simple noise": no blinding, so its figure says nothing of eclipse
    rationale: >
      The total determination error, RMS over every eclipse sample of the run (sunlit fraction
      below 1), in any mode and whether or not an observation is scheduled. Not a requirement the
      source states: DET-BRITE's 60 arcsec carried into eclipse, where the sun sensors see
      nothing and a blinded star tracker leaves the magnetometer alone (BRITE has no gyros). It
      keeps that blindness visible now that DET-BRITE is judged over the source's windows, which
      may miss the eclipses. A run without eclipse is untested.
    signal: determination_error
    scope: {while: [eclipse]}
    metric: rms
    comparison: "<="
    limit: {value: 60, unit: arcsec}
