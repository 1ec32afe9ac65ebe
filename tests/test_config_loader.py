"""Tests of adcs.core.loader: YAML files into pydantic models, errors naming file, line, column, field."""

from typing import Annotated, Literal, Union

import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st
from pydantic import BaseModel, ConfigDict, Field, field_validator

from adcs.core.loader import ConfigError, load_model, load_yaml


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Wheel(Strict):
    axis: Literal["x", "y", "z"]
    max_torque_mn_m: float
    inertia_kg_m2: float = 1e-5


class Torquer(Strict):
    kind: Literal["torquer"]
    dipole_a_m2: float


class Thruster(Strict):
    kind: Literal["thruster"]
    thrust_n: float


class Craft(Strict):
    name: str
    mass_kg: float = Field(gt=0)
    wheels: list[Wheel] = []
    extra: Annotated[Union[Torquer, Thruster], Field(discriminator="kind")] | None = None
    spare: Wheel | None = None

    @field_validator("name")
    @classmethod
    def _one_word(cls, name: str) -> str:
        if " " in name:
            raise ValueError(f"name must be one word, got {name!r}")
        return name


GOOD = """\
# a small craft
name: cubesat
mass_kg: 4.5
wheels:
  - axis: x
    max_torque_mn_m: 1.0
  - axis: y
    max_torque_mn_m: 2
extra: {kind: torquer, dipole_a_m2: 0.2}
"""


def write(tmp_path, text, name="craft.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(path, model=Craft) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_model(path, model)
    return info.value


def test_good_file_loads(tmp_path):
    craft = load_model(write(tmp_path, GOOD), Craft)
    assert craft.wheels[1] == Wheel(axis="y", max_torque_mn_m=2.0)
    assert craft.extra == Torquer(kind="torquer", dipole_a_m2=0.2)


def test_marks_of_values_items_and_keys(tmp_path):
    data, marks = load_yaml(write(tmp_path, GOOD))
    assert data["wheels"][1]["axis"] == "y"
    assert marks.values[("wheels", 1)] == (7, 5)
    assert marks.values[("wheels", 1, "max_torque_mn_m")] == (8, 22)
    assert marks.keys[("wheels", 1, "max_torque_mn_m")] == (8, 5)
    assert marks.values[("extra", "kind")] == (9, 15)


def test_wrong_type_names_line_column_and_field(tmp_path):
    path = write(tmp_path, GOOD.replace("max_torque_mn_m: 2", "max_torque_mn_m: fast"))
    err = error_of(path)
    assert (err.line, err.column, err.field) == (8, 22, "wheels[1].max_torque_mn_m")
    assert err.message == "expected a number, got 'fast'"
    assert str(err) == f"{path}:8:22: wheels[1].max_torque_mn_m: expected a number, got 'fast'"


def test_literal_error_lists_choices(tmp_path):
    err = error_of(write(tmp_path, GOOD.replace("axis: y", "axis: w")))
    assert (err.line, err.field) == (7, "wheels[1].axis")
    assert err.message == "expected one of 'x', 'y' or 'z', got 'w'"


def test_unknown_key_points_at_key_and_lists_allowed_fields(tmp_path):
    text = GOOD.replace("    max_torque_mn_m: 2\n", "    max_torque_mn_m: 2\n    intertia: 3\n")
    err = error_of(write(tmp_path, text))
    assert (err.line, err.column, err.field) == (9, 5, "wheels[1].intertia")
    assert err.message.startswith("unknown field 'intertia' (allowed fields: axis, inertia_kg_m2, max_torque_mn_m)")
    assert err.message.endswith("did you mean 'inertia_kg_m2'?")


@pytest.mark.parametrize(
    ("replacement", "allowed"),
    [
        ("extra: {kind: torquer, dipole_a_m2: 0.2, volts: 5}", "dipole_a_m2, kind"),  # discriminated union
        ("spare: {axis: z, max_torque_mn_m: 1, volts: 5}", "axis, inertia_kg_m2, max_torque_mn_m"),  # optional
    ],
)
def test_unknown_key_in_union_and_optional_models(tmp_path, replacement, allowed):
    err = error_of(write(tmp_path, GOOD.replace("extra: {kind: torquer, dipole_a_m2: 0.2}", replacement)))
    assert err.line == 9 and err.field.endswith(".volts")
    assert err.message == f"unknown field 'volts' (allowed fields: {allowed})"


def test_bad_discriminator_points_at_it(tmp_path):
    err = error_of(write(tmp_path, GOOD.replace("kind: torquer", "kind: laser")))
    assert (err.line, err.column, err.field) == (9, 15, "extra.kind")
    assert err.message == "expected one of 'torquer', 'thruster', got 'laser'"


def test_missing_field_points_at_parent_mapping(tmp_path):
    text = GOOD.replace("  - axis: y\n    max_torque_mn_m: 2\n", "  - max_torque_mn_m: 2\n")
    err = error_of(write(tmp_path, text))
    assert (err.line, err.column, err.field) == (7, 5, "wheels[1].axis")
    assert err.message == "missing required field 'axis'"


def test_duplicate_key_names_both_lines(tmp_path):
    err = error_of(write(tmp_path, GOOD + "mass_kg: 5\n"))
    assert (err.line, err.column, err.field) == (10, 1, "mass_kg")
    assert err.message == "duplicate key 'mass_kg' (first defined on line 3)"


def test_yaml_syntax_error_has_line(tmp_path):
    err = error_of(write(tmp_path, "name: cubesat\nwheels: [1, 2\nmass_kg: 3\n"))
    assert err.line == 3 and err.field == "<syntax>"
    assert err.message.startswith("invalid YAML: expected ',' or ']'")
    assert "starting on line 2" in err.message


def test_empty_file(tmp_path):
    err = error_of(write(tmp_path, "# only a comment\n"))
    assert err.line == 1 and err.message.startswith("file is empty; expected a mapping")
    assert str(err) == f"{err.path}:1:1: <document>: {err.message}"


def test_top_level_must_be_a_mapping(tmp_path):
    err = error_of(write(tmp_path, "- 1\n- 2\n"))
    assert err.line == 1 and err.message.endswith("at the top level, got a list")


@pytest.mark.parametrize("make", [lambda tmp: tmp / "absent.yaml", lambda tmp: tmp])
def test_missing_file_or_directory(tmp_path, make):
    err = error_of(make(tmp_path))
    assert err.path == str(make(tmp_path)) and err.line is None


def test_python_tag_is_refused(tmp_path):
    err = error_of(write(tmp_path, 'name: !!python/object/apply:os.system ["echo pwned"]\nmass_kg: 1\n'))
    assert (err.line, err.column, err.field) == (1, 7, "name")
    assert "tag '!!python/object/apply:os.system' is not allowed" in err.message


def test_unreadable_scalar_is_an_error_not_a_crash(tmp_path):
    err = error_of(write(tmp_path, "name: cubesat\nmass_kg: 2024-02-30\n"))
    assert (err.line, err.field) == (2, "mass_kg") and "as a date" in err.message


def test_several_errors_sorted_by_line(tmp_path):
    text = GOOD.replace("mass_kg: 4.5", "mass_kg: -1").replace("axis: x", "axis: q") + "colour: red\n"
    err = error_of(write(tmp_path, text))
    assert [(p.line, p.field) for p in err.problems] == [(3, "mass_kg"), (5, "wheels[0].axis"), (10, "colour")]
    assert (err.line, err.field) == (3, "mass_kg")
    assert str(err).splitlines() == [p.one_line() for p in err.problems]
    assert err.problems[0].message == "expected a number greater than 0.0, got -1"


def test_custom_validator_message_passes_through(tmp_path):
    err = error_of(write(tmp_path, GOOD.replace("name: cubesat", "name: cube sat")))
    assert (err.line, err.field) == (2, "name")
    assert err.message == "name must be one word, got 'cube sat'"


def test_unquoted_non_text_gets_a_hint(tmp_path):
    err = error_of(write(tmp_path, GOOD.replace("name: cubesat", "name: no")))
    assert err.message == "expected a string, got false (put it in quotes to keep it as text)"


# --- property: every leaf's mark points at the text of its key and value -------------------------

names = st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8)  # includes yes/no/null/on: quoted
scalars = st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | names
documents = st.dictionaries(
    names,
    st.recursive(scalars, lambda kids: st.lists(kids, max_size=3) | st.dictionaries(names, kids, max_size=3)),
    max_size=5,
)


def leaves(data, path=()):
    """(path, value) of every scalar, empty list and empty mapping in ``data``."""
    items = data.items() if isinstance(data, dict) else enumerate(data)
    for key, value in items:
        if isinstance(value, (dict, list)) and value:
            yield from leaves(value, (*path, key))
        else:
            yield (*path, key), value


def rendered(value) -> str:
    """How yaml.safe_dump spells a scalar (or an empty collection)."""
    return yaml.safe_dump(value).splitlines()[0]


@settings(max_examples=150, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(documents)
def test_leaf_marks_point_at_their_text(tmp_path, document):
    path = write(tmp_path, yaml.safe_dump(document), "doc.yaml")
    lines = path.read_text().splitlines()
    data, marks = load_yaml(path)
    assert data == document
    for leaf, value in leaves(document):
        line, column = marks.values[leaf]
        assert lines[line - 1][column - 1 :].startswith(rendered(value))
        if isinstance(leaf[-1], str):
            line, column = marks.keys[leaf]
            assert lines[line - 1][column - 1 :].startswith(rendered(leaf[-1]) + ":")
