"""Disabilities: each component does what its name says, they compose in order, and the catalogue is diverse."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from lad.agents.disabilities import DISABILITIES, component_summary, get_character, get_disability, list_disabilities
from lad.agents.disability import Composite, Disability, distortion_map, joystick_axis
from lad.agents.disability_components import (
    PerlinDistortion,
    RightTurnWeakness,
    Tremor,
    WhiteNoise,
    fused_chain,
    lookup_bilinear,
)
from lad.agents.perlin import pnoise2
from lad.core.errors import ConfigError, InputError, NotFoundError


def random_commands(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, 2))  # (n, 2)


def run(disability: Composite, commands: np.ndarray, times: np.ndarray, seed: int) -> np.ndarray:
    """Executed commands (T, B, 2) for the same intended commands (B, 2) at each time."""
    rng = np.random.default_rng(seed)
    state = disability.initial_state(len(commands), rng)
    out = []
    for t in times:
        executed, state = disability.apply(commands, state, time=t, rng=rng)
        out.append(executed)
    return np.stack(out)


# The calibrated catalogue's driver-1 and driver-2 at their scales (about 0.6 of the characters' 0.31 and -0.29).
FL_ONE, FS_TWO = 0.15, -0.1

MIXED = Composite(components=(Tremor(frequency_hz=5.5, amplitude=0.1), PerlinDistortion(base=3, amplitude=0.5),
                              WhiteNoise(linear_std=0.05, angular_std=0.1)))


def test_same_seed_same_commands_other_seed_other_commands():
    commands = random_commands(8)
    times = np.arange(30) * 0.1
    first = run(MIXED, commands, times, seed=4)
    assert np.array_equal(first, run(MIXED, commands, times, seed=4))
    assert not np.allclose(first, run(MIXED, commands, times, seed=5))


def test_outputs_stay_in_the_joystick_square():
    wild = Composite(components=(WhiteNoise(linear_std=3.0, angular_std=3.0), PerlinDistortion(amplitude=5.0)))
    executed = run(wild, random_commands(500) * 1.5, np.zeros(3), seed=0)
    assert np.all(np.abs(executed) <= 1.0) and np.any(np.abs(executed) == 1.0)


def test_right_turn_weakness_shrinks_only_right_turns():
    commands = random_commands(1000)
    executed = run(Composite(components=(RightTurnWeakness(strength=0.6),)), commands, np.zeros(1), seed=0)[0]
    right = commands[:, 1] < 0
    np.testing.assert_array_equal(executed[:, 0], commands[:, 0])
    np.testing.assert_array_equal(executed[~right, 1], commands[~right, 1])
    np.testing.assert_allclose(executed[right, 1], 0.4 * commands[right, 1])


def test_white_noise_has_its_std_and_no_bias():
    noise = Composite(components=(WhiteNoise(linear_std=0.03, angular_std=0.08),))
    executed = run(noise, np.zeros((20_000, 2)), np.zeros(1), seed=1)[0]
    np.testing.assert_allclose(executed.std(axis=0), [0.03, 0.08], rtol=0.03)
    assert np.all(np.abs(executed.mean(axis=0)) < 0.002)
    assert abs(np.corrcoef(executed.T)[0, 1]) < 0.03


@pytest.mark.parametrize("frequency", [4.0, 6.0, 7.5])
def test_tremor_oscillates_at_its_frequency(frequency):
    tremor = Composite(components=(Tremor(frequency_hz=frequency, amplitude=0.1, rest_gain=2.0),))
    rate, seconds = 100.0, 10.0  # sampled well above the tremor's Nyquist rate
    times = np.arange(int(rate * seconds)) / rate
    angular = run(tremor, np.array([[0.3, 0.2]]), times, seed=2)[:, 0, 1]
    spectrum = np.abs(np.fft.rfft(angular - angular.mean()))
    peak = np.fft.rfftfreq(len(times), 1.0 / rate)[np.argmax(spectrum)]
    assert peak == pytest.approx(frequency, abs=1.0 / seconds)


def test_tremor_is_strongest_at_rest_and_each_chair_has_its_own_phase():
    tremor = Tremor(frequency_hz=5.0, amplitude=0.1, rest_gain=3.0, linear_fraction=0.5)
    times = np.arange(400) / 100.0
    at_rest = run(Composite(components=(tremor,)), np.zeros((4, 2)), times, seed=3)  # (T, 4, 2)
    full = run(Composite(components=(tremor,)), np.tile([[0.9, 0.0]], (4, 1)), times, seed=3)  # unclipped
    rest_size = np.ptp(at_rest[:, 0, 1]) / 2.0
    full_size = np.ptp(full[:, 0, 1]) / 2.0
    assert rest_size == pytest.approx(0.3, rel=0.02)  # amplitude × rest_gain
    assert full_size == pytest.approx(0.1 * (3.0 - 2.0 * 0.9), rel=0.02)
    assert rest_size > 2.0 * full_size
    assert np.ptp(at_rest[:, 0, 0]) / 2.0 == pytest.approx(0.15, rel=0.02)  # linear_fraction of the circle
    assert len({round(float(v), 6) for v in at_rest[0, :, 1]}) == 4  # four chairs, four phases


def test_composition_applies_components_in_order():
    weak, perlin = RightTurnWeakness(strength=0.8), PerlinDistortion(base=4, amplitude=0.6)
    commands = random_commands(2000, seed=5)
    levels = np.ones(len(commands))
    by_hand = np.clip(perlin.apply_mean(np.clip(weak.apply_mean(commands, levels), -1, 1), levels), -1, 1)
    weak_first = Composite(components=(weak, perlin)).mean_command(commands)
    perlin_first = Composite(components=(perlin, weak)).mean_command(commands)
    np.testing.assert_allclose(weak_first, by_hand)
    assert np.max(np.abs(weak_first - perlin_first)) > 0.1


def test_levels_change_while_driving_without_touching_the_config():
    perlin = PerlinDistortion(base=5, amplitude=0.5)
    disability = Composite(components=(perlin, WhiteNoise(angular_std=0.1)))
    rng = np.random.default_rng(0)
    state = disability.initial_state(2, rng)
    commands = np.array([[0.6, 0.3], [0.4, -0.5]])
    offset = perlin.angular_offset(commands)
    assert np.all(np.abs(offset) > 0.05)
    noisy, state = disability.apply(commands, state, time=0.0, rng=rng)
    assert not np.allclose(noisy[:, 1], commands[:, 1] + offset)
    quiet = state.with_levels(white_noise=0.0)  # mid-run: the random part off
    assert np.array_equal(state.level("white_noise"), [1.0, 1.0]) and quiet is not state
    executed, quiet = disability.apply(commands, quiet, time=0.1, rng=rng)
    np.testing.assert_allclose(executed[:, 1], commands[:, 1] + offset)
    per_chair = quiet.with_levels(perlin=np.array([0.0, 2.0]))
    executed, _ = disability.apply(commands, per_chair, time=0.2, rng=rng)
    np.testing.assert_allclose(executed[:, 1], commands[:, 1] + [0.0, 2.0 * offset[1]])
    with pytest.raises(ConfigError, match="tremor"):
        state.with_levels(tremor=1.0)
    with pytest.raises(ConfigError):
        state.with_levels(perlin=-1.0)
    with pytest.raises(ValueError):
        state.levels[0, 0] = 3.0  # the state is read-only: changes go through with_levels


@pytest.mark.parametrize("component", [
    PerlinDistortion(base=3, amplitude=2.0), PerlinDistortion(base=3, amplitude=2.0, table_size=0),
    WhiteNoise(linear_std=0.5, angular_std=1.0), RightTurnWeakness(strength=0.6), Tremor(amplitude=0.4)],
    ids=lambda c: f"{type(c).__name__}-{getattr(c, 'table_size', '')}")
def test_apply_to_stick_is_apply_clipped_in_place_with_the_same_draws(component):
    """The in-place path Composite takes equals clipping what ``apply`` returns, bit for bit."""
    commands = random_commands(64, seed=8) * 1.2
    levels = np.random.default_rng(9).uniform(0.0, 2.0, 64)
    params = component.initial_state(64, np.random.default_rng(10))
    times = np.linspace(0.0, 3.0, 64)
    rng_apply, rng = np.random.default_rng(11), np.random.default_rng(11)
    expected = np.clip(component.apply(commands, levels, params, times, rng_apply), -1.0, 1.0)
    in_place = commands.copy()
    assert component.apply_to_stick(in_place, levels, params, times, rng) is None
    assert np.array_equal(in_place, expected) and np.any(np.abs(expected) == 1.0)
    assert rng.random() == rng_apply.random()  # the same draws
    at_once = commands.copy()  # one time for all, as Composite passes it
    component.apply_to_stick(at_once, levels, params, 1.3, np.random.default_rng(11))
    once = component.apply(commands, levels, params, np.full(64, 1.3), np.random.default_rng(11))
    assert np.array_equal(at_once, np.clip(once, -1.0, 1.0))


def test_tremor_adds_its_intensity_along_the_circle():
    """``apply`` is the documented formula, computed with numpy as written (bit for bit)."""
    tremor = Tremor(frequency_hz=6.0, amplitude=0.3, rest_gain=2.5, linear_fraction=0.4)
    commands = random_commands(64, seed=12)
    levels = np.random.default_rng(13).uniform(0.0, 2.0, 64)
    params = tremor.initial_state(64, np.random.default_rng(14))
    times = np.linspace(0.0, 2.0, 64)
    theta = 2.0 * np.pi * tremor.frequency_hz * times + params[:, 0]
    size = tremor.intensity(commands, levels)
    expected = commands.copy()
    expected[:, 0] += size * tremor.linear_fraction * np.cos(theta)
    expected[:, 1] += size * np.sin(theta)
    np.testing.assert_array_equal(tremor.apply(commands, levels, params, times, None), expected)


class _Triple:
    """A component from elsewhere, without ``apply_to_stick``: Composite clips what it returns."""

    def __init__(self, name: str):
        self.name = name

    def initial_state(self, batch_size, rng):
        return np.zeros((batch_size, 0))

    def apply(self, commands, levels, params, time, rng):
        return commands * 3.0 * levels[:, None]

    def apply_mean(self, commands, levels):
        return self.apply(commands, levels, None, None, None)


def test_components_without_apply_to_stick_chain_with_the_built_in_ones():
    commands = random_commands(32, seed=12)
    chain = (PerlinDistortion(base=3), _Triple("a"), WhiteNoise(angular_std=0.3), _Triple("b"))
    rng = np.random.default_rng(13)
    state = Composite(components=chain).initial_state(32, rng)
    executed, _ = Composite(components=chain).apply(commands, state, time=0.0, rng=rng)
    expected, levels, rng = commands, np.ones(32), np.random.default_rng(13)
    Composite(components=chain).initial_state(32, rng)
    for component in chain:
        expected = np.clip(component.apply(expected, levels, np.zeros((32, 0)), np.zeros(32), rng), -1.0, 1.0)
    assert np.array_equal(executed, expected)


_FUSABLE = (RightTurnWeakness(strength=0.7), WhiteNoise(linear_std=0.3, angular_std=0.6),
            PerlinDistortion(base=4, amplitude=1.5))


@pytest.mark.parametrize("order", list(itertools.permutations(range(3), 2)) + list(itertools.permutations(range(3))),
                         ids=str)
def test_a_fused_chain_is_the_components_one_after_the_other_bit_for_bit(order):
    """Composite's one-kernel path equals each component's ``apply_to_stick`` in turn, with the same draws."""
    chain = tuple(_FUSABLE[k] for k in order)
    disability = Composite(components=chain)
    assert disability._fused is not None
    commands = random_commands(64, seed=15) * 1.3
    state = disability.initial_state(64, np.random.default_rng(16))
    state = state.with_levels(**{c.name: np.random.default_rng(17).uniform(0.0, 2.0, 64) for c in chain})
    rng_fused, rng = np.random.default_rng(18), np.random.default_rng(18)
    executed, _ = disability.apply(commands, state, time=0.5, rng=rng_fused)
    expected = np.clip(commands, -1.0, 1.0)
    for component, levels, params in zip(chain, state.columns, state.params, strict=True):
        component.apply_to_stick(expected, levels, params, 0.5, rng)
    assert np.array_equal(executed, expected) and np.any(np.abs(expected) == 1.0)
    assert rng.random() == rng_fused.random()  # the same draws


def test_chains_a_kernel_cannot_fuse_take_the_components_path():
    assert fused_chain((Tremor(), WhiteNoise())) is None  # numpy's trigonometry, not the kernel's
    assert fused_chain((WhiteNoise(), WhiteNoise(name="more"))) is None  # one white noise at most
    assert fused_chain((PerlinDistortion(table_size=0),)) is None  # evaluated directly
    assert fused_chain((_GentleWeakness(),)) is None  # a subclass may change the map
    assert [get_disability(name)._fused is None for name in list_disabilities()] == [False, False, False, True, False]


class _GentleWeakness(RightTurnWeakness):
    """A subclass that changes the map but not ``apply_to_stick``: Composite must call its ``apply``."""

    def apply_mean(self, commands, levels):
        return super().apply_mean(commands, levels) * 0.5


def test_a_subclass_changing_apply_is_not_bypassed():
    commands = random_commands(16, seed=14)
    gentle = Composite(components=(_GentleWeakness(strength=0.5),))
    executed, _ = gentle.apply(commands, gentle.initial_state(16, np.random.default_rng(0)), time=0.0, rng=None)
    np.testing.assert_array_equal(executed, RightTurnWeakness(strength=0.5).apply_mean(commands, np.ones(16)) * 0.5)


def test_perlin_table_agrees_with_direct_evaluation():
    commands = random_commands(5000, seed=6)
    for base, scale in ((1, 1.0), (9, 2.0)):
        tabled = PerlinDistortion(base=base, amplitude=0.7, input_scale=scale)
        direct = PerlinDistortion(base=base, amplitude=0.7, input_scale=scale, table_size=0)
        assert tabled.table.shape == (201, 201) and direct.table is None
        exact = 0.7 * pnoise2(commands[:, 0] * scale, commands[:, 1] * scale, base=base)
        np.testing.assert_allclose(direct.angular_offset(commands), exact, atol=1e-12)
        np.testing.assert_allclose(tabled.angular_offset(commands), exact, atol=2e-3 * scale**2)


def test_bilinear_lookup_is_exact_on_the_samples_and_on_planes():
    axis = joystick_axis(11)
    linear, angular = np.meshgrid(axis, axis)
    plane = 0.3 * linear - 0.7 * angular + 0.1  # (11, 11), rows angular
    points = random_commands(300, seed=7)
    np.testing.assert_allclose(lookup_bilinear(plane, points[:, 0].copy(), points[:, 1].copy()),
                               0.3 * points[:, 0] - 0.7 * points[:, 1] + 0.1, atol=1e-12)
    np.testing.assert_allclose(lookup_bilinear(plane, linear.ravel(), angular.ravel()), plane.ravel(), atol=1e-12)


def test_distortion_map_rows_are_angular_and_columns_linear():
    weak = Composite(components=(RightTurnWeakness(strength=0.5), WhiteNoise(angular_std=0.3)))
    offsets = distortion_map(weak, 21)
    axis = joystick_axis(21)
    assert offsets.shape == (21, 21)
    np.testing.assert_allclose(offsets, np.where(axis < 0, -0.5 * axis, 0.0)[:, None] * np.ones((1, 21)))
    np.testing.assert_allclose(distortion_map(weak, 21, levels={"right_turn": 0.0}), 0.0)


def test_the_catalogue_has_five_clearly_different_drivers():
    names = list_disabilities()
    assert names == ["driver-1", "driver-2", "driver-3", "driver-4", "driver-5"]
    characters, maps = {}, {}
    for name in names:
        disability = get_disability(name)
        assert isinstance(disability, Disability) and disability.name == name and disability.description
        characters[name] = distortion_map(get_character(name), 61)
        maps[name] = distortion_map(disability, 61)
        assert 0.2 <= np.max(np.abs(characters[name])) <= 0.75, name  # a marked but drivable distortion at scale 1
        assert 0.1 <= np.max(np.abs(maps[name])) <= 0.75, name  # and still a marked one as calibrated
        assert all(component_summary(c).startswith(type(c).__name__) for c in disability.components)
    for a, b in itertools.combinations(names, 2):
        assert np.sqrt(np.mean((characters[a] - characters[b]) ** 2)) > 0.1, (a, b)
        assert np.sqrt(np.mean((maps[a] - maps[b]) ** 2)) > 0.1, (a, b)
    with pytest.raises(NotFoundError, match="driver-1"):
        get_disability("driver-9")
    assert len(DISABILITIES) == 5


def test_the_catalogue_drivers_do_what_their_descriptions_say():
    axis = joystick_axis(61)
    forward, left = axis[None, :] > 0.2, axis[:, None] > 0.2  # columns linear, rows angular
    straight = np.abs(axis[:, None]) < 0.05
    for make, (fl_one, fs_two) in ((get_character, (0.25, -0.2)), (get_disability, (FL_ONE, FS_TWO))):
        one, two, three = (distortion_map(make(f"driver-{k}"), 61) for k in (1, 2, 3))
        assert one[forward & left].mean() > fl_one  # overshoots forward-left turns
        assert two[forward & straight].mean() < fs_two  # pulls right when driving straight
        assert np.all(three[axis < 0] > -1e-12) and np.all(three[axis >= 0] == 0.0)  # right turns only, weakened
    kinds = {name: {type(c) for c in get_disability(name).components} for name in list_disabilities()}
    assert Tremor in kinds["driver-4"] and RightTurnWeakness in kinds["driver-3"]
    assert WhiteNoise in kinds["driver-5"] and PerlinDistortion in kinds["driver-5"]


@pytest.mark.parametrize("make, value", [
    (lambda: Tremor(frequency_hz=3.0), "3.0"),
    (lambda: Tremor(rest_gain=0.5), "0.5"),
    (lambda: RightTurnWeakness(strength=1.5), "1.5"),
    (lambda: WhiteNoise(angular_std=-0.1), "-0.1"),
    (lambda: PerlinDistortion(input_scale=0.0), "0.0"),
    (lambda: PerlinDistortion(base=1.5), "1.5"),
    (lambda: PerlinDistortion(table_size=1), "1"),
    (lambda: Composite(components=(WhiteNoise(), WhiteNoise())), "white_noise"),
])
def test_bad_configs_are_rejected_quoting_the_value(make, value):
    with pytest.raises(ConfigError, match=value):
        make()


def test_bad_commands_and_states_are_typed_errors():
    rng = np.random.default_rng(0)
    disability = get_disability("driver-1")
    state = disability.initial_state(2, rng)
    with pytest.raises(InputError, match="nan"):
        disability.apply(np.array([[np.nan, 0.0], [0.0, 0.0]]), state, time=0.0, rng=rng)
    with pytest.raises(InputError, match="shape"):
        disability.apply(np.zeros((2, 3)), state, time=0.0, rng=rng)
    with pytest.raises(ConfigError, match="state"):
        disability.apply(np.zeros((3, 2)), state, time=0.0, rng=rng)


# -- the components' kernels are their plain-numpy formulas, bit for bit -------------------------------------

def test_component_kernels_equal_their_numpy_formulas():
    commands = random_commands(500, seed=3) * 1.3  # some outside the square, as a component's output may be
    levels = np.random.default_rng(4).uniform(0.0, 2.0, 500)
    weak = RightTurnWeakness(strength=0.7)
    keep = 1.0 - np.clip(weak.strength * levels, 0.0, 1.0)
    expected = commands.copy()
    expected[:, 1] = np.where(commands[:, 1] < 0.0, commands[:, 1] * keep, commands[:, 1])
    np.testing.assert_array_equal(weak.apply_mean(commands, levels), expected)

    noise = WhiteNoise(linear_std=0.05, angular_std=0.15)
    draws = np.random.default_rng(5).standard_normal(commands.shape)
    expected = commands + draws * np.array([0.05, 0.15]) * levels[:, None]
    np.testing.assert_array_equal(noise.apply(commands, levels, None, None, np.random.default_rng(5)), expected)

    perlin = PerlinDistortion(base=2, amplitude=0.9)
    expected = commands.copy()
    expected[:, 1] += levels * perlin.angular_offset(commands)
    np.testing.assert_array_equal(perlin.apply_mean(commands, levels), expected)


def test_composite_clips_like_numpy():
    commands = np.array([[1.5, -2.0], [-0.0, 0.3], [0.999, -1.0], [-7.0, 1.0000001]])
    disability = Composite(components=(RightTurnWeakness(strength=0.0),))
    state = disability.initial_state(len(commands), np.random.default_rng(0))
    executed, _ = disability.apply(commands, state, time=0.0, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(executed, commands.clip(-1.0, 1.0))
    assert np.signbit(executed[1, 0])


def test_scaled_multiplies_every_amplitude_and_keeps_the_character():
    character = Composite(name="mix", description="d", components=(
        Tremor(frequency_hz=6.0, amplitude=0.1, rest_gain=2.0, linear_fraction=0.3),
        PerlinDistortion(base=4, amplitude=0.5, input_scale=1.5), WhiteNoise(linear_std=0.02, angular_std=0.1),
        RightTurnWeakness(strength=0.4)))
    half = character.scaled(0.5)
    tremor, perlin, noise, weak = half.components
    assert (tremor.amplitude, tremor.frequency_hz, tremor.rest_gain, tremor.linear_fraction) == (0.05, 6.0, 2.0, 0.3)
    assert (perlin.amplitude, perlin.base, perlin.input_scale) == (0.25, 4, 1.5)
    assert (noise.linear_std, noise.angular_std, weak.strength) == (0.01, 0.05, 0.2)
    assert (half.name, half.description, half.level_names) == ("mix", "d", character.level_names)
    # the deterministic map scales with it (Perlin's offset is linear in its amplitude)
    map_of = Composite(components=(PerlinDistortion(base=4, amplitude=0.3),))
    np.testing.assert_allclose(distortion_map(map_of.scaled(0.5), 41), 0.5 * distortion_map(map_of, 41), atol=1e-12)
    # scale 0 leaves the stick alone, noise and tremor included
    commands = random_commands(8)
    np.testing.assert_array_equal(run(character.scaled(0.0), commands, np.arange(5) * 0.1, seed=3)[-1], commands)
    assert character.scaled(1.0) == character


def test_scaled_right_turn_weakness_stops_at_no_right_turn_and_bad_factors_are_refused():
    assert RightTurnWeakness(strength=0.7).scaled(2.0).strength == 1.0
    with pytest.raises(ConfigError, match="-1"):
        WhiteNoise().scaled(-1.0)

    class Plain:
        name = "plain"

        def initial_state(self, batch_size, rng):
            return np.zeros((batch_size, 0))

        def apply(self, commands, levels, params, time, rng):
            return commands

        def apply_mean(self, commands, levels):
            return commands

    with pytest.raises(ConfigError, match="Plain"):
        Composite(components=(Plain(),)).scaled(0.5)


def test_the_catalogue_is_each_character_at_its_calibrated_scale():
    from lad.agents.disabilities import CATALOGUE_SCALES, catalogue_scale

    for name in list_disabilities():
        scale = catalogue_scale(name)
        assert scale == CATALOGUE_SCALES[name] and 0.0 < scale
        assert get_disability(name) == get_character(name).scaled(scale)
    with pytest.raises(NotFoundError, match="driver-1"):
        get_character("driver-9")
