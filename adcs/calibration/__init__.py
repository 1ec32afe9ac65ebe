"""Calibration of the sensor and actuator models from bench data (GNB ADCS reference sections 4 and 5).

Each module fits one model's parameters and returns a :class:`adcs.calibration.result.Fit`:
the values under the scenario schema's keys and units, their 1-sigma uncertainties, the fit's
covariance and what the method cannot observe. ``table`` reads the bench data (CSV) with
errors at ``file:line:column``; ``bench`` generates bench data from the project's own models
(the virtual rigs the tests and the bundled examples use). verify.calibrate is the command.
"""
