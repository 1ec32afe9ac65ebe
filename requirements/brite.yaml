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
    source: GNB ADCS reference section 9
    rationale: >
      The source states no averaging window. ASSUMPTION: 60 s, the longest exposure a BRITE
      photometry frame plausibly uses. Read as the largest peak-to-peak excursion, over any 60 s
      inside an observation, of any component of the attitude error vector (attitude_error_b,
      the rotation vector of the error quaternion: motion of the boresight and roll about it).
    signal: attitude_error_b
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
      until the next target change. The budget is measured from the run, not fixed at 47 min: the
      orbit period (mean osculating semi-major axis), less the longest eclipse in the run, less
      the longest scheduled observation. AC.11's stability is judged by AC.11 itself, not here.
    signal: pointing_error_telescope
    trigger: {upon: target_change}
    metric: {type: settling_time, band: {value: 0.5, unit: deg}}
    comparison: "<="
    limit: {from: orbit_period, minus: [longest_eclipse, observation_duration], unit: min}

  - id: DET-BRITE
    text: Attitude determination 60 arcsec RMS during target acquisition.
    applies_to: [BRITE]
    source: GNB ADCS reference section 9
    rationale: >
      The angle between the estimated and the true attitude, RMS over the whole run. "During
      target acquisition" is read as all of the operation the attitude is needed for: the
      filter must know the attitude before a slew starts, through it and while the field is held,
      and in the determination-only mode before operations. (The observations alone are judged by
      AC.10 and AC.11.)
    signal: determination_error
    metric: rms
    comparison: "<="
    limit: {value: 60, unit: arcsec}
