"""The hardware catalogue: every named preset a scenario may select with ``preset:`` (adcs.core.presets).

    spacecraft.wheels[i]             adcs.actuators.reaction_wheel.WHEEL_PRESETS   sinclair_rw, sinclair_rw_first_tuning
    spacecraft.sensors.gyro          adcs.sensors.gyro.PRESETS                     adis16251
    spacecraft.sensors.magnetometer  adcs.sensors.magnetometer.PRESETS             gnb_magnetometer
    spacecraft.sensors.sun_sensors   adcs.sensors.sun_sensors.PRESETS              gnb_sun_sensors

A part without a preset takes its model's defaults: the ideal part wherever the model has an ideal
(a wheel without torque-loop lag or low-speed drop-out; sensors without noise, bias, scale-factor
or mounting errors, a magnetometer read every frame); docs/hardware.md lists every field.
"""

from __future__ import annotations

from adcs.actuators.reaction_wheel import WHEEL_PRESETS
from adcs.core.loader import dotted_path
from adcs.core.presets import preset_notes
from adcs.sensors import gyro, magnetometer, sun_sensors

CATALOGUE = {"wheel": WHEEL_PRESETS, "gyro": gyro.PRESETS, "magnetometer": magnetometer.PRESETS,
             "sun_sensors": sun_sensors.PRESETS}


def _parts(spacecraft):
    """(data path, validated model, its catalogue) of every part of ``spacecraft`` that takes a preset."""
    for i, wheel in enumerate(spacecraft.wheels):
        yield ("spacecraft", "wheels", i), wheel, WHEEL_PRESETS
    for name in ("gyro", "magnetometer", "sun_sensors"):
        yield ("spacecraft", "sensors", name), getattr(spacecraft.sensors, name), CATALOGUE[name]


def selected_presets(spacecraft) -> dict[str, str]:
    """{dotted path of the part: preset name} of every part that names one (results.json's "presets")."""
    return {dotted_path(path): model.preset for path, model, _ in _parts(spacecraft)
            if model is not None and model.preset is not None}


def preset_value_notes(spacecraft) -> dict[str, tuple[str, str]]:
    """{dotted path of a field: (preset name, note)} of every value a selected preset supplies
    (verify.report.parameters)."""
    return {f"{dotted_path(path)}.{field}": (model.preset, note) for path, model, catalogue in _parts(spacecraft)
            for field, note in preset_notes(model, catalogue).items()}
