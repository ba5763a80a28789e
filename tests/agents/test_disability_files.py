"""Disability files: the format's checks, the catalogue as files (unchanged), and generated disabilities."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from lad.agents.disabilities import CHARACTERS, get_disability, list_disabilities
from lad.agents.disability import Composite
from lad.agents.disability_components import PerlinDistortion, RightTurnWeakness, Tremor, WhiteNoise
from lad.agents.disability_generator import generate_character
from lad.agents.disability_yaml import (
    DisabilityFileError,
    load_disability,
    parse_disability,
    read_disability_file,
    save_disability,
)
from lad.core.errors import NotFoundError

# The catalogue as it was defined in Python before its drivers became files: (character, scale).
_BEFORE = {
    "driver-1": ((PerlinDistortion(base=1, amplitude=0.8), WhiteNoise(linear_std=0.02, angular_std=0.05)), 0.5893),
    "driver-2": ((PerlinDistortion(base=2, amplitude=0.9), WhiteNoise(linear_std=0.02, angular_std=0.05)), 0.5555),
    "driver-3": ((RightTurnWeakness(strength=0.7), WhiteNoise(linear_std=0.05, angular_std=0.15)), 0.9355),
    "driver-4": ((Tremor(frequency_hz=6.0, amplitude=0.12, rest_gain=3.0, linear_fraction=0.5),
                  PerlinDistortion(base=13, amplitude=0.4)), 0.54),
    "driver-5": ((PerlinDistortion(base=6, amplitude=0.9, input_scale=1.5),
                  WhiteNoise(linear_std=0.05, angular_std=0.2)), 0.5),
}


def _run(disability: Composite, seed: int = 3, ticks: int = 40) -> np.ndarray:
    rng = np.random.default_rng(seed)
    commands = rng.uniform(-1, 1, size=(ticks, 4, 2))
    state = disability.initial_state(4, rng)
    out = []
    for t in range(ticks):
        executed, state = disability.apply(commands[t], state, time=0.1 * t, rng=rng)
        out.append(executed)
    return np.array(out)


@pytest.mark.parametrize("name", list(_BEFORE))
def test_catalogue_files_drive_bit_for_bit_as_the_python_definitions(name):
    components, scale = _BEFORE[name]
    before = Composite(components=components, name=name).scaled(scale)
    after = get_disability(name)
    assert after.components == before.components
    assert np.array_equal(_run(after), _run(before))


def test_catalogue_is_the_five_files():
    assert list_disabilities() == list(_BEFORE)
    assert CHARACTERS["driver-4"].components[0] == _BEFORE["driver-4"][0][0]


def test_a_file_round_trips_and_is_named_by_path(tmp_path):
    character = Composite(components=(RightTurnWeakness(strength=0.5), Tremor(frequency_hz=6.5, amplitude=0.1)),
                          name="mine", description="weak right turns and a tremor")
    path = save_disability(tmp_path / "mine.yaml", character, scale=0.75, origin={"by": "test"})
    loaded = read_disability_file(path)
    assert loaded.character.components == character.components and loaded.scale == 0.75
    assert loaded.origin == {"by": "test"}
    assert get_disability(str(path)).components == character.scaled(0.75).components
    assert np.array_equal(_run(load_disability(path)), _run(character.scaled(0.75)))


@pytest.mark.parametrize(("document", "field", "expected"), [
    ({"components": [{"kind": "noise"}]}, "name", "a short name"),
    ({"name": "x", "components": []}, "components", "non-empty list"),
    ({"name": "x", "components": [{"kind": "wobble"}]}, "components[0].kind", "right-turn, perlin, tremor, noise"),
    ({"name": "x", "components": [{"kind": "noise", "sigma": 1}]}, "components[0].sigma", "linear_std"),
    ({"name": "x", "components": [{"kind": "tremor", "frequency_hz": 12}]}, "components[0].frequency_hz", "[4, 8]"),
    ({"name": "x", "scale": -1, "components": [{"kind": "noise"}]}, "scale", "≥ 0"),
    ({"name": "x", "colour": "red", "components": [{"kind": "noise"}]}, "colour", "one of the fields"),
    ({"name": "x", "components": [{"kind": "noise"}, {"kind": "noise"}]}, "components[1].name", "unique"),
    ({"name": "x", "components": [{"kind": ["noise"]}]}, "components[0].kind", "one of"),
    ({"name": "x", "components": [{"kind": "noise", "name": 3}]}, "components[0].name", "non-empty string"),
    ({"name": "x", "components": [{"kind": "perlin", "base": 1.5}]}, "components[0].base", "integer"),
])
def test_errors_name_the_field_the_value_and_what_is_valid(document, field, expected):
    with pytest.raises(DisabilityFileError) as error:
        parse_disability(document, source="d.yaml")
    assert error.value.field == field
    assert expected in str(error.value) and str(error.value).startswith("d.yaml: ")


def test_missing_file_and_unknown_name(tmp_path):
    with pytest.raises(DisabilityFileError, match="file not found"):
        get_disability(str(tmp_path / "nobody.yaml"))
    with pytest.raises(NotFoundError, match="or a disability file"):
        get_disability("driver-9")


def test_generated_characters_are_valid_seeded_and_vary(tmp_path):
    first = [generate_character(s) for s in range(30)]
    assert [c.components for c in first] == [generate_character(s).components for s in range(30)]
    assert len({tuple(type(x).__name__ for x in c.components) for c in first}) >= 5  # many different mixes
    for c in first[:10]:
        path = save_disability(tmp_path / f"{c.name}.yaml", c)
        assert load_disability(path).components == c.components  # rounded parameters read back exactly
    only = generate_character(4, kinds=("perlin",))
    assert [type(x) for x in only.components] == [PerlinDistortion]


def test_yaml_in_the_package_is_plain(tmp_path):
    from lad.agents.disabilities import DRIVERS_DIR

    for path in sorted(DRIVERS_DIR.glob("*.yaml")):
        assert set(yaml.safe_load(path.read_text())) <= {"name", "description", "scale", "components"}


def test_the_order_kinds_are_listed_in_does_not_change_the_driver():
    for seed in range(10):
        a = generate_character(seed, kinds=("perlin", "noise", "right-turn", "tremor"))
        b = generate_character(seed, kinds=("tremor", "right-turn", "noise", "perlin"))
        assert a.components == b.components == generate_character(seed).components
