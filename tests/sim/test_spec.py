"""Wheelchair specs: presets, YAML round trip, validation errors, joystick mapping, URDF and CLI."""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from lad.core.errors import InputError, NotFoundError, SpecError
from lad.core.geometry import point_segment_distance, points_in_polygon, polygon_segments
from lad.sim.scanner import ScannerSpec
from lad.sim.spec import WheelchairSpec, get_spec, list_specs, load_spec, spec_to_yaml
from lad.sim.urdf import ROOT_LINK, scanner_frame, wheelchair_urdf


def _arta_dict() -> dict:
    return yaml.safe_load(spec_to_yaml(get_spec("arta")))


def _write(tmp_path, data, name="chair.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data), encoding="utf-8")
    return path


# -- presets -------------------------------------------------------------------------------------------------


def test_presets_are_arta_and_arty_with_the_thesis_scanner_layouts():
    assert list_specs() == ["arta", "arty"]
    arta, arty = get_spec("arta"), get_spec("arty")
    assert (arta.name, arty.name) == ("arta", "arty")
    assert arta.length == pytest.approx(1.1, abs=0.1) and arta.width == pytest.approx(0.68, abs=0.05)
    assert arty.length == pytest.approx(0.85, abs=0.1) and arty.width == pytest.approx(0.55, abs=0.05)
    assert arty.max_linear_speed < arta.max_linear_speed
    assert sorted(s.range_max for s in arta.scanners) == [4.0, 4.0, 30.0]
    assert [s.range_max for s in arty.scanners] == [4.0, 4.0, 4.0]
    for spec in (arta, arty):
        for s in spec.scanners:
            assert s.angle_increment == pytest.approx(math.radians(0.5))
            assert 0 < s.noise_std <= 0.05
            # Mounted on the outline, a little proud of it, as real scanners are.
            assert not points_in_polygon(np.array([[s.x, s.y]]), spec.footprint)[0]
            gap = point_segment_distance(np.array([[s.x, s.y]]), polygon_segments(spec.footprint)).min()
            assert gap <= 0.03
    rear = max(arta.scanners, key=lambda s: s.range_max)
    assert rear.x < 0 and abs(abs(rear.yaw) - math.pi) < 1e-9 and math.degrees(rear.fov) == pytest.approx(270)
    front = [s for s in arta.scanners if s.range_max == 4.0]
    assert {np.sign(s.y) for s in front} == {-1.0, 1.0} and all(s.x > 0.5 for s in front)


@pytest.mark.parametrize("name", ["arta", "arty"])
def test_derived_sizes(name):
    spec = get_spec(name)
    lo, hi = spec.footprint.min(axis=0), spec.footprint.max(axis=0)
    assert spec.length == pytest.approx(hi[0] - lo[0]) and spec.width == pytest.approx(hi[1] - lo[1])
    assert spec.inscribed_radius == pytest.approx(min(-lo[0], hi[0], -lo[1], hi[1]))
    assert spec.circumscribed_radius == pytest.approx(np.hypot(np.abs(spec.footprint[:, 0]).max(),
                                                               np.abs(spec.footprint[:, 1]).max()))


@pytest.mark.parametrize("name", ["arta", "arty"])
def test_presets_round_trip_through_yaml(tmp_path, name):
    spec = get_spec(name)
    path = _write(tmp_path, spec_to_yaml(spec))
    again = load_spec(path)
    assert again == spec
    assert get_spec(str(path)) == spec
    assert spec_to_yaml(again) == spec_to_yaml(spec)


def test_round_trip_keeps_an_off_centre_scanner(tmp_path):
    base = get_spec("arty")
    odd = ScannerSpec(name="odd", x=0.1, y=0.0, yaw=0.3, angle_min=-0.2, angle_increment=math.radians(1.0),
                      n_beams=31, range_max=8.0)
    spec = dataclasses.replace(base, scanners=(odd,))
    again = load_spec(_write(tmp_path, spec_to_yaml(spec)))
    (s,) = again.scanners
    assert s.n_beams == 31 and s.angle_min == pytest.approx(-0.2) and s.yaw == pytest.approx(0.3)


def test_spec_is_frozen_and_its_footprint_read_only():
    spec = get_spec("arta")
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.max_linear_speed = 3.0
    with pytest.raises(ValueError):
        spec.footprint[0, 0] = 9.0


def test_preset_names_ignore_case():
    assert get_spec("ARTA") == get_spec("arta")


def test_unknown_preset_suggests_the_closest_name():
    with pytest.raises(NotFoundError, match="did you mean 'arta'"):
        get_spec("artaa")


def test_footprint_is_stored_counter_clockwise():
    d = _arta_dict()
    d["footprint"] = d["footprint"][::-1]
    spec = WheelchairSpec(**{k: v for k, v in d.items() if k != "scanners"})
    x, y = spec.footprint[:, 0], spec.footprint[:, 1]
    assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0


# -- validation ----------------------------------------------------------------------------------------------

BOWTIE = [[-0.3, -0.3], [0.8, 0.3], [0.8, -0.3], [-0.3, 0.3]]


def _set(key, value):
    def edit(d):
        d[key] = value
    return edit


def _drop(key):
    def edit(d):
        del d[key]
    return edit


def _scanner(key, value=None, drop=False):
    def edit(d):
        if drop:
            del d["scanners"][0][key]
        else:
            d["scanners"][0][key] = value
    return edit


def _duplicate_scanner(d):
    d["scanners"][1]["name"] = d["scanners"][0]["name"]


MALFORMED = [
    ("missing field", _drop("wheel_radius"), "wheel_radius", "missing"),
    ("unknown field", _set("max_speed", 1.0), "max_speed", "did you mean"),
    ("negative speed", _set("max_linear_speed", -1.0), "max_linear_speed", "-1.0"),
    ("negative reverse speed", _set("max_reverse_speed", -0.2), "max_reverse_speed", "-0.2"),
    ("zero angular speed", _set("max_angular_speed", 0), "max_angular_speed", "(0, "),
    ("text for a number", _set("max_angular_speed", "fast"), "max_angular_speed", "'fast'"),
    ("bool for a number", _set("max_linear_acceleration", True), "max_linear_acceleration", "True"),
    ("implausible speed", _set("max_linear_speed", 40.0), "max_linear_speed", "40.0"),
    ("negative acceleration", _set("max_angular_acceleration", -1), "max_angular_acceleration", "-1"),
    ("zero wheel radius", _set("wheel_radius", 0.0), "wheel_radius", "0.0"),
    ("wheels wider than body", _set("wheel_separation", 2.0), "wheel_separation", "width"),
    ("deadzone too large", _set("joystick_deadzone", 0.9), "joystick_deadzone", "0.9"),
    ("empty name", _set("name", ""), "name", "non-empty"),
    ("two-point footprint", _set("footprint", [[0, 0], [1, 0]]), "footprint", "at least 3"),
    ("self-intersecting footprint", _set("footprint", BOWTIE), "footprint", "self-intersecting"),
    ("footprint off the origin", _set("footprint", [[1, -0.3], [2, -0.3], [2, 0.3], [1, 0.3]]), "footprint",
     "origin"),
    ("origin on the footprint's edge", _set("footprint", [[0, -0.3], [1, -0.3], [1, 0.3], [0, 0.3]]),
     "footprint", "origin"),
    ("closing vertex repeated", _set("footprint", [[-0.3, -0.3], [0.8, -0.3], [0.8, 0.3], [-0.3, 0.3],
                                                   [-0.3, -0.3]]), "footprint", "do not repeat"),
    ("folded-back footprint", _set("footprint", [[-0.3, -0.3], [0.8, -0.3], [0.4, -0.3], [0.8, 0.3],
                                                 [-0.3, 0.3]]), "footprint", "folds back"),
    ("zero-area footprint", _set("footprint", [[-1, 0], [0, 0], [1, 0]]), "footprint", ""),
    ("footprint not a list", _set("footprint", "big"), "footprint", "'big'"),
    ("three-coordinate vertex", _set("footprint", [[0, 0, 0], [1, 0, 0], [1, 1, 0]]), "footprint", "[x, y]"),
    ("huge footprint", _set("footprint", [[-30, -30], [80, -30], [80, 30], [-30, 30]]), "footprint",
     "metres"),
    ("scanners not a list", _set("scanners", {"name": "x"}), "scanners", "list"),
    ("scanner missing range", _scanner("range_max", drop=True), "scanners[0].range_max", "missing"),
    ("scanner unknown field", _scanner("fov", 4.0), "scanners[0].fov", "fov_deg"),
    ("scanner far outside", _scanner("x", 5.0), "scanners[0].x/y", "footprint"),
    ("scanner range too long", _scanner("range_max", 1000.0), "scanners[0].range_max", "1000.0"),
    ("scanner fov over 360", _scanner("fov_deg", 400.0), "scanners[0].fov_deg", "400.0"),
    ("scanner zero resolution", _scanner("resolution_deg", 0.0), "scanners[0].resolution_deg", "0.0"),
    ("scanner fov not a multiple", _scanner("resolution_deg", 0.7), "scanners[0].fov_deg", "whole multiple"),
    ("scanner min range above max", _scanner("range_min", 5.0), "scanners[0].range_min", "5.0"),
    ("scanner negative noise", _scanner("noise_std", -0.01), "scanners[0].noise_std", "-0.01"),
    ("scanner not a mapping", _set("scanners", ["front"]), "scanners[0]", "mapping"),
    ("duplicate scanner names", _duplicate_scanner, "scanners[1].name", "unique"),
]


@pytest.mark.parametrize(("edit", "field", "text"), [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_malformed_spec_names_file_field_and_value(tmp_path, edit, field, text):
    data = _arta_dict()
    edit(data)
    path = _write(tmp_path, data)
    with pytest.raises(SpecError) as caught:
        load_spec(path)
    error = caught.value
    assert error.field == field
    message = str(error)
    assert str(path) in message and field in message and text in message
    assert "expected" in message


@pytest.mark.parametrize(("text", "field"), [
    ("- just\n- a list\n", "(top level)"),
    ("name: [unclosed\n", "yaml"),
    ("", "(top level)"),
])
def test_file_that_is_not_a_mapping(tmp_path, text, field):
    with pytest.raises(SpecError) as caught:
        load_spec(_write(tmp_path, text))
    assert caught.value.field == field


def test_missing_file_names_the_path(tmp_path):
    with pytest.raises(SpecError, match="nope.yaml"):
        get_spec(tmp_path / "nope.yaml")


def test_exponent_notation_without_a_dot_reads_as_a_number(tmp_path):
    text = spec_to_yaml(get_spec("arty")).replace("noise_std: 0.01", "noise_std: 1e-2", 1)
    assert load_spec(_write(tmp_path, text)).scanners[0].noise_std == pytest.approx(0.01)


def test_direct_construction_is_validated_too():
    kwargs = {k: v for k, v in _arta_dict().items() if k != "scanners"}
    with pytest.raises(SpecError) as caught:
        WheelchairSpec(**{**kwargs, "footprint": BOWTIE})
    assert caught.value.field == "footprint" and "WheelchairSpec 'arta'" in str(caught.value)
    with pytest.raises(SpecError, match="scanners"):
        WheelchairSpec(**kwargs, scanners=("front",))


# -- joystick ------------------------------------------------------------------------------------------------


def test_joystick_extremes_map_to_the_speed_limits():
    spec = get_spec("arta")
    twist = spec.joystick_to_twist([[1, 0], [-1, 0], [0, 1], [0, -1], [0, 0], [2.0, -3.0]])
    assert twist.tolist() == [[spec.max_linear_speed, 0], [-spec.max_reverse_speed, 0],
                              [0, spec.max_angular_speed], [0, -spec.max_angular_speed], [0, 0],
                              [spec.max_linear_speed, -spec.max_angular_speed]]
    assert spec.joystick_to_twist([0.5, 0.0]).shape == (2,)


def test_deadzone_and_exponent_curve():
    base = get_spec("arty")
    spec = dataclasses.replace(base, joystick_deadzone=0.1, joystick_exponent=2.0)
    inside = spec.joystick_to_twist([[0.1, -0.099], [-0.05, 0.0]])
    assert np.all(inside == 0.0)
    half = spec.joystick_to_twist([[0.55, -0.55]])[0]  # halfway between the deadzone and full deflection
    assert half[0] == pytest.approx(0.25 * spec.max_linear_speed)
    assert half[1] == pytest.approx(-0.25 * spec.max_angular_speed)


@pytest.mark.parametrize("bad", [[[np.nan, 0.0]], [[0.0, np.inf]], [[1.0, 0.0, 0.0]], 3.0])
def test_bad_joystick_raises(bad):
    with pytest.raises(InputError):
        get_spec("arta").joystick_to_twist(bad)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=8),
       st.floats(0, 0.3), st.floats(0.5, 3))
def test_joystick_mapping_is_monotone_odd_and_inverted_by_twist_to_joystick(cmds, deadzone, exponent):
    spec = dataclasses.replace(get_spec("arta"), joystick_deadzone=deadzone, joystick_exponent=exponent)
    cmd = np.array(cmds)
    twist = spec.joystick_to_twist(cmd)
    assert np.all(np.abs(twist[:, 1]) <= spec.max_angular_speed)
    assert np.all((twist[:, 0] <= spec.max_linear_speed) & (twist[:, 0] >= -spec.max_reverse_speed))
    assert np.all(np.sign(twist) * np.sign(cmd) >= 0)
    bigger = spec.joystick_to_twist(np.clip(cmd * 1.1, -1, 1))
    assert np.all(np.abs(bigger) >= np.abs(twist) - 1e-12)
    back = spec.joystick_to_twist(spec.twist_to_joystick(twist))
    np.testing.assert_allclose(back, twist, atol=1e-9)


# -- URDF ----------------------------------------------------------------------------------------------------


def _origin(element):
    o = element.find("origin")
    return [float(v) for v in o.get("xyz").split()], [float(v) for v in o.get("rpy").split()]


@pytest.mark.parametrize("name", ["arta", "arty"])
def test_urdf_is_a_valid_tree_with_the_spec_mounts(name):
    spec = get_spec(name)
    robot = ET.fromstring(wheelchair_urdf(spec))
    assert robot.tag == "robot"
    links = [link.get("name") for link in robot.findall("link")]
    assert len(links) == len(set(links))
    joints = robot.findall("joint")
    children = [j.find("child").get("link") for j in joints]
    for joint in joints:
        assert joint.find("parent").get("link") in links and joint.find("child").get("link") in links
    assert len(children) == len(set(children))
    roots = set(links) - set(children)
    assert roots == {ROOT_LINK}
    for link in robot.findall("link"):
        for tag in ("visual", "collision", "inertial"):
            assert link.find(tag) is not None, (link.get("name"), tag)
        assert float(link.find("inertial/mass").get("value")) > 0
    by_child = {j.find("child").get("link"): j for j in joints}
    for scanner in spec.scanners:
        joint = by_child[scanner_frame(scanner)]
        assert joint.get("type") == "fixed"
        xyz, rpy = _origin(joint)
        assert xyz[:2] == pytest.approx([scanner.x, scanner.y], abs=1e-6)
        assert rpy == pytest.approx([0, 0, scanner.yaw], abs=1e-5)
    for side, sign in (("left", 1), ("right", -1)):
        joint = by_child[f"{side}_wheel"]
        assert joint.get("type") == "continuous"
        xyz, _ = _origin(joint)
        assert xyz == pytest.approx([0, sign * spec.wheel_separation / 2, spec.wheel_radius], abs=1e-6)
        radius = float(robot.find(f"link[@name='{side}_wheel']/visual/geometry/cylinder").get("radius"))
        assert radius == pytest.approx(spec.wheel_radius)
    assert len([c for c in children if "caster" in c]) == 2


def test_urdf_sanitises_names_and_rejects_collisions():
    base = get_spec("arty")
    weird = dataclasses.replace(base, name="my chair/v2", scanners=(
        dataclasses.replace(base.scanners[0], name="front laser #1"),))
    robot = ET.fromstring(wheelchair_urdf(weird))
    assert robot.get("name") == "my_chair_v2"
    assert "front_laser_1_laser" in [link.get("name") for link in robot.findall("link")]
    clash = dataclasses.replace(base, scanners=(dataclasses.replace(base.scanners[0], name="a b"),
                                                dataclasses.replace(base.scanners[1], name="a-b")))
    with pytest.raises(SpecError, match="unique"):
        wheelchair_urdf(clash)


# -- CLI -----------------------------------------------------------------------------------------------------


def test_cli_list_show_and_urdf(tmp_path):
    from lad.apps.wheelchair_cli import app

    runner = CliRunner()
    listing = runner.invoke(app, ["list"])
    assert listing.exit_code == 0 and "arta" in listing.output and "arty" in listing.output
    shown = runner.invoke(app, ["show", "arty"])
    assert shown.exit_code == 0
    assert load_spec(_write(tmp_path, shown.output)) == get_spec("arty")
    out = tmp_path / "arta.urdf"
    assert runner.invoke(app, ["urdf", "arta", "--out", str(out)]).exit_code == 0
    assert out.read_text() == wheelchair_urdf(get_spec("arta"))
    assert runner.invoke(app, ["urdf", "arta"]).output == wheelchair_urdf(get_spec("arta"))
    for command in ("list", "show", "urdf"):
        assert "Example: lad wheelchair" in runner.invoke(app, [command, "--help"]).output
    failed = runner.invoke(app, ["show", "nonexistent"])
    assert isinstance(failed.exception, NotFoundError)
