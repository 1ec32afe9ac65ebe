"""Hardware by name (issue 21 item 8; adcs.core.presets, adcs.scenario.catalogue): a preset lays
its values under what a scenario states, the bundled scenarios name every part's preset, and
results.json and docs/hardware.md list them."""

from pathlib import Path

import pytest

from adcs.core.loader import FieldError
from adcs.core.presets import Preset, catalogue_of, merged
from adcs.fly.run import load_scenario
from adcs.scenario.catalogue import CATALOGUE, preset_value_notes, selected_presets
from adcs.sensors.sun_sensors import SunSensorsConfig
from verify.report.parameters import effective_parameters
from verify.report.results import results_document
from verify.run_record import RunRecord

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted(p for p in (ROOT / "scenarios").rglob("*.yaml") if p.name != "results.yaml")
TOY = catalogue_of(Preset("part_a", "a toy part", {"x": (1.0, "ref 1"), "inner.y": (2.0, "ASSUMPTION: 2")}))


def test_stated_keys_override_the_preset_and_nested_sections_merge_key_by_key():
    assert merged({"preset": "part_a"}, TOY, "toy") == {"preset": "part_a", "x": 1.0, "inner": {"y": 2.0}}
    assert merged({"preset": "part_a", "x": None, "inner": {"z": 3}}, TOY, "toy") == {
        "preset": "part_a", "x": None, "inner": {"y": 2.0, "z": 3}}
    assert merged({"x": 5.0}, TOY, "toy") == {"x": 5.0}  # no preset: nothing laid under
    with pytest.raises(FieldError, match="unknown toy preset 'part_b' .*did you mean 'part_a'") as caught:
        merged({"preset": "part_b"}, TOY, "toy")
    assert caught.value.loc == ("preset",)
    with pytest.raises(ValueError, match="defined twice"):
        catalogue_of(TOY["part_a"], TOY["part_a"])


def test_the_sun_sensor_preset_keeps_a_stated_fine_key_and_the_rest_of_its_section():
    cfg = SunSensorsConfig(preset="gnb_sun_sensors", fine={"gap_mm": 0.93})
    assert cfg.fine.gap_mm == 0.93 and cfg.fine.pixel_pitch_um == 6.5 and cfg.coarse.noise_counts == 5.0


@pytest.mark.parametrize("path", BUNDLED, ids=[str(p.relative_to(ROOT)) for p in BUNDLED])
def test_every_bundled_scenario_names_the_preset_of_every_part(path):
    craft = load_scenario(path).spacecraft
    chosen = selected_presets(craft)
    parts = [f"spacecraft.wheels[{i}]" for i in range(len(craft.wheels))]
    parts += [f"spacecraft.sensors.{name}" for name in ("gyro", "magnetometer", "sun_sensors")
              if getattr(craft.sensors, name) is not None]
    assert sorted(chosen) == sorted(parts)
    assert all(name.startswith("sinclair_rw") for part, name in chosen.items() if ".wheels[" in part)


def test_the_report_and_results_json_name_the_presets():
    path = ROOT / "scenarios" / "reference" / "canx45_source_nolag.yaml"
    scenario = load_scenario(path)
    rows = {p["path"]: p for p in effective_parameters(scenario, path)}
    lag = rows["spacecraft.wheels[0].torque_loop_settling_s"]  # stated null: the file's, not the preset's
    assert lag["value"] is None and lag["line"] is not None and lag["preset"] is None
    stiction = rows["spacecraft.wheels[0].stiction_speed_rad_s"]
    assert (stiction["value"], stiction["line"], stiction["preset"]) == (10.0, None, "sinclair_rw")
    gyro = rows["spacecraft.sensors.gyro.noise_std_deg_s"]
    assert gyro["preset"] == "adis16251" and gyro["comment"].startswith("from preset adis16251: white noise")
    assert set(preset_value_notes(scenario.spacecraft)) >= {"spacecraft.sensors.sun_sensors.fine.gap_mm"}
    record = RunRecord(name="r", scenario=str(path), scenario_sha256="", seed=0, spacecraft="X", description="",
                       members=1, member=None, selected=[], controller_design=None, parameters=[], git=None,
                       presets=selected_presets(scenario.spacecraft))
    presets = results_document("0", [record])["runs"][0]["presets"]
    assert presets["spacecraft.wheels[2]"] == "sinclair_rw" and presets["spacecraft.sensors.gyro"] == "adis16251"


def test_docs_list_every_preset_and_its_fields():
    text = (ROOT / "docs" / "hardware.md").read_text()
    for catalogue in CATALOGUE.values():
        for name, preset in catalogue.items():
            assert f"`{name}`" in text, name
            for field in preset.values:
                assert f"`{field}`" in text, (name, field)
