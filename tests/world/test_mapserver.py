"""map_server maps: nav2's threshold semantics cell by cell, every image format alike, lossless save/load,
and malformed input always reported as a MapError."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from PIL import Image

from lad.core.errors import MapError
from lad.core.types import Pose2D
from lad.world.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from lad.world.mapserver import (
    MapMetadata,
    load_map,
    occupancy_from_pixels,
    read_map_yaml,
    read_pgm,
    save_map,
)

U = UNKNOWN


def write_yaml(path: Path, image: str = "map.pgm", **fields) -> Path:
    doc = {"image": image, "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0,
           "occupied_thresh": 0.65, "free_thresh": 0.196}
    doc.update(fields)
    doc = {k: v for k, v in doc.items() if v is not None}
    path.write_text(yaml.safe_dump(doc))
    return path


def write_p5(path: Path, samples: np.ndarray, maxval: int = 255, header: bytes | None = None) -> Path:
    """A binary PGM of ``samples (H, W)``, image row 0 at the top."""
    h, w = samples.shape
    header = header or f"P5\n{w} {h}\n{maxval}\n".encode()
    body = samples.astype(">u2" if maxval > 255 else np.uint8).tobytes()
    path.write_bytes(header + body)
    return path


def write_p2(path: Path, samples: np.ndarray, maxval: int = 255) -> Path:
    h, w = samples.shape
    rows = "\n".join(" ".join(str(v) for v in row) + "  # row" for row in samples)
    path.write_text(f"P2\n# written by a test\n{w} # width\n{h}\n{maxval}\n{rows}\n")
    return path


def load_pixels(tmp_path: Path, samples: np.ndarray, **fields) -> np.ndarray:
    """Load one image row of grey ``samples`` through a map YAML; returns the grid's occupancy row."""
    write_p5(tmp_path / "map.pgm", np.atleast_2d(samples))
    return load_map(write_yaml(tmp_path / "map.yaml", **fields)).occupancy[0]


# -- semantics, cell by cell ------------------------------------------------------------------------------
def test_trinary_thresholds_on_hand_computed_pixels(tmp_path):
    # p = (255 - v) / 255:   1.0  0.651  0.647  0.2  0.19608  0.192  0.0039  0.0
    pixels = np.array([0, 89, 90, 204, 205, 206, 254, 255])
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels), [100, 100, U, U, U, 0, 0, 0])


def test_trinary_negate_reads_white_as_occupied(tmp_path):
    # p = v / 255:           0.0  0.192  0.19608  0.647  0.651  1.0
    pixels = np.array([0, 49, 50, 165, 166, 255])
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels, negate=1), [0, 0, U, U, 100, 100])
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels, negate=True), [0, 0, U, U, 100, 100])


def test_scale_mode_interpolates_between_thresholds_like_nav2(tmp_path):
    # free 0.2, occupied 0.8; p = (255 - v) / 255:  1.0  0.8  0.6  0.498  0.4  0.2  0.0
    pixels = np.array([0, 51, 102, 128, 153, 204, 255])
    row = load_pixels(tmp_path, pixels, mode="scale", free_thresh=0.2, occupied_thresh=0.8)
    np.testing.assert_array_equal(row, [100, 100, 67, 50, 33, 0, 0])
    negated = load_pixels(tmp_path, 255 - pixels, mode="scale", free_thresh=0.2, occupied_thresh=0.8,
                          negate=1)
    np.testing.assert_array_equal(negated, row)


def test_raw_mode_keeps_values_up_to_100_and_ignores_negate(tmp_path):
    pixels = np.array([0, 57, 100, 101, 205, 255])
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels, mode="raw"), [0, 57, 100, U, U, U])
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels, mode="raw", negate=1), [0, 57, 100, U, U, U])


def test_colour_pixels_are_averaged_and_alpha_follows_the_mode(tmp_path):
    # Trinary averages alpha in as a fourth channel even when opaque (nav2 map_io); scale averages RGB only.
    rgba = np.array([[[255, 0, 0, 255],  # trinary (255 + 255) / 4: p = 0.5 -> unknown; RGB p = 0.667
                      [255, 255, 0, 255],  # trinary p = 0.25 -> unknown; RGB p = 0.333
                      [200, 210, 220, 255],  # trinary p = 0.132 -> free; RGB p = 0.176
                      [255, 255, 255, 0],  # trinary p = 0.25 -> unknown; transparent
                      [0, 0, 0, 0],  # trinary p = 1 -> occupied; transparent
                      [255, 255, 255, 254]]], dtype=np.uint8)  # trinary p = 0.001 -> free; not opaque
    Image.fromarray(rgba, "RGBA").save(tmp_path / "map.png")
    Image.fromarray(rgba[..., :3], "RGB").save(tmp_path / "rgb.png")
    trinary = load_map(write_yaml(tmp_path / "map.yaml", image="map.png")).occupancy[0]
    np.testing.assert_array_equal(trinary, [U, U, 0, U, 100, 0])
    scale = load_map(write_yaml(tmp_path / "s.yaml", image="map.png", mode="scale")).occupancy[0]
    np.testing.assert_array_equal(scale, [100, 30, 0, U, U, U])  # rint((0.333 - 0.196) / 0.454 * 100) = 30
    rgb = load_map(write_yaml(tmp_path / "rgb.yaml", image="rgb.png")).occupancy[0]
    np.testing.assert_array_equal(rgb, [100, U, 0, 0, 100, 0])
    la = np.array([[[255, 0], [255, 255], [0, 255]]], dtype=np.uint8)
    Image.fromarray(la, "LA").save(tmp_path / "la.png")
    grey_alpha = load_map(write_yaml(tmp_path / "la.yaml", image="la.png")).occupancy[0]
    np.testing.assert_array_equal(grey_alpha, [U, 0, 100])


@pytest.mark.parametrize("maxval", [255, 65535])
@pytest.mark.parametrize(("mode", "negate"),
                         [("trinary", False), ("trinary", True), ("scale", True), ("raw", False)])
def test_large_grey_images_follow_the_same_rule_as_single_pixels(mode, negate, maxval):
    # Large grey images go through a per-value lookup table; it must agree with the per-pixel formula.
    rng = np.random.default_rng(7)
    grey = rng.integers(0, maxval + 1, size=(400, 400))
    grey[0, :3] = [0, maxval, maxval // 2]
    meta = MapMetadata(image=Path("x.pgm"), resolution=0.05, origin=Pose2D(0, 0, 0), mode=mode, negate=negate,
                       free_thresh=0.25, occupied_thresh=0.65)
    colour = np.repeat(grey[..., None], 3, axis=2)  # the same shades, per pixel
    np.testing.assert_array_equal(occupancy_from_pixels(grey, None, maxval, meta),
                                  occupancy_from_pixels(colour, None, maxval, meta))


def test_image_top_row_is_the_grid_top_row_and_metadata_is_applied(tmp_path):
    samples = np.full((3, 4), 254, dtype=np.uint8)
    samples[0, 0] = 0  # top-left pixel of the image
    write_p5(tmp_path / "map.pgm", samples)
    grid = load_map(write_yaml(tmp_path / "map.yaml", resolution=0.1, origin=[-2.0, 3.5, 0.25]))
    assert grid.shape == (3, 4)
    assert grid.occupancy[2, 0] == OCCUPIED and np.count_nonzero(grid.occupancy) == 1
    assert grid.resolution == 0.1 and grid.origin == Pose2D(-2.0, 3.5, 0.25)


def test_image_path_is_relative_to_the_yaml_file_not_the_working_directory(tmp_path, monkeypatch):
    (tmp_path / "maps" / "img").mkdir(parents=True)
    write_p5(tmp_path / "maps" / "img" / "a.pgm", np.zeros((2, 2)))
    yaml_path = write_yaml(tmp_path / "maps" / "a.yaml", image="img/a.pgm")
    monkeypatch.chdir(tmp_path)
    assert np.all(load_map(Path("maps/a.yaml")).occupancy == OCCUPIED)
    absolute = write_yaml(tmp_path / "abs.yaml", image=str(tmp_path / "maps" / "img" / "a.pgm"))
    assert load_map(absolute).equals(load_map(yaml_path))
    assert read_map_yaml(absolute).image == tmp_path / "maps" / "img" / "a.pgm"


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(samples=arrays(np.uint8, st.tuples(st.integers(1, 12), st.integers(1, 12))),
       mode=st.sampled_from(["trinary", "scale", "raw"]), negate=st.booleans())
def test_p2_p5_png_and_16_bit_images_give_the_same_grid(tmp_path, samples, mode, negate):
    write_p5(tmp_path / "a.pgm", samples)
    write_p2(tmp_path / "b.pgm", samples)
    Image.fromarray(samples, "L").save(tmp_path / "c.png")
    wide = samples.astype(np.uint16) * 257  # the same shades at 16 bits
    write_p5(tmp_path / "d.pgm", wide, maxval=65535)
    Image.fromarray(wide).save(tmp_path / "e.png")
    images = ["a.pgm", "b.pgm", "c.png", "d.pgm", "e.png"]
    grids = [load_map(write_yaml(tmp_path / f"{image}.yaml", image=image, mode=mode, negate=int(negate)))
             for image in images]
    for other in grids[1:]:
        np.testing.assert_array_equal(other.occupancy, grids[0].occupancy)


def test_pgm_header_comments_and_line_endings(tmp_path):
    samples = np.arange(6, dtype=np.uint8).reshape(2, 3) * 40
    headers = [b"P5 3 2 255\n", b"P5\r\n#c1\r\n3\t# c2\n  2 #c3\n255\n", b"P5\n3 2\n255#c\n"]
    for i, header in enumerate(headers):
        path = write_p5(tmp_path / f"{i}.pgm", samples, header=header)
        got, maxval = read_pgm(path)
        assert maxval == 255
        np.testing.assert_array_equal(got, samples)
    np.testing.assert_array_equal(read_pgm(write_p2(tmp_path / "p2.pgm", samples, maxval=200))[0], samples)


# -- saving ---------------------------------------------------------------------------------------------
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(occ=arrays(np.int8, st.tuples(st.integers(1, 20), st.integers(1, 20)),
                  elements=st.sampled_from([FREE, OCCUPIED, UNKNOWN])),
       resolution=st.floats(1e-4, 10.0), x=st.floats(-1e4, 1e4), y=st.floats(-1e4, 1e4),
       yaw=st.floats(-np.pi, np.pi))
def test_saved_maps_load_back_identically(tmp_path, occ, resolution, x, y, yaw):
    grid = OccupancyGrid(occ, resolution, Pose2D(x, y, yaw))
    path = save_map(grid, tmp_path / "saved.yaml")
    back = load_map(path)
    assert back.equals(grid)
    assert back.resolution == grid.resolution and back.origin == grid.origin  # bit for bit


def test_saved_files_use_the_documented_greys_and_thresholds(tmp_path):
    occ = np.array([[FREE, OCCUPIED, UNKNOWN], [20, 21, 65]], dtype=np.int8)
    grid = OccupancyGrid(occ, 0.05, Pose2D(1.0, 2.0, 0.5))
    path = save_map(grid, tmp_path / "m.yaml", image_name="img.pgm")
    assert path == tmp_path / "m.yaml"
    doc = yaml.safe_load(path.read_text())
    assert doc == {"image": "img.pgm", "mode": "trinary", "resolution": 0.05, "origin": [1.0, 2.0, 0.5],
                   "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}
    samples, maxval = read_pgm(tmp_path / "img.pgm")
    assert (tmp_path / "img.pgm").read_bytes().startswith(b"P5")
    assert maxval == 255
    # Image row 0 is the grid's top row; scale values follow map_saver: <= 20 free, >= 65 occupied.
    np.testing.assert_array_equal(samples, [[254, 205, 0], [254, 0, 205]])


# -- malformed input --------------------------------------------------------------------------------------
GOOD = {"image": "map.pgm", "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0,
        "occupied_thresh": 0.65, "free_thresh": 0.196}
MISSING = object()

YAML_CASES = [
    ("- just\n- a list\n", "not a mapping"),
    ("image: [unclosed\n", "not valid YAML"),
    ("image: !!float abc\n", "not valid YAML"),
    ("", "not a mapping"),
] + [(yaml.safe_dump({k: v for k, v in GOOD.items() if k != key}), f"{key} is missing") for key in GOOD] + [
    (yaml.safe_dump({**GOOD, key: value}), field) for key, value, field in [
        ("resolution", "abc", "resolution = 'abc'"),
        ("resolution", -0.05, "resolution = -0.05"),
        ("resolution", 0, "resolution = 0"),
        ("resolution", True, "resolution = True"),
        ("resolution", float("nan"), "resolution = nan"),
        ("origin", [1.0, 2.0], r"origin = \[1.0, 2.0\]"),
        ("origin", "0 0 0", "origin = '0 0 0'"),
        ("origin", [0.0, "x", 0.0], r"origin\[1\] = 'x'"),
        ("occupied_thresh", 1.5, "occupied_thresh = 1.5"),
        ("free_thresh", -0.1, "free_thresh = -0.1"),
        ("free_thresh", 0.7, "free_thresh = 0.7.*below occupied_thresh"),
        ("mode", "ternary", "mode = 'ternary'.*trinary, scale, raw"),
        ("negate", "maybe", "negate = 'maybe'"),
        ("image", "", "image = ''"),
        ("image", 12, "image = 12"),
        ("image", "nowhere.pgm", "cannot read the map image"),
        ("image", ".", "cannot read the map image"),
    ]]


@pytest.mark.parametrize(("text", "message"), YAML_CASES)
def test_malformed_yaml_names_the_file_and_the_field(tmp_path, text, message):
    write_p5(tmp_path / "map.pgm", np.zeros((2, 2)))
    (tmp_path / "bad.yaml").write_text(text)
    with pytest.raises(MapError, match=message) as info:
        load_map(tmp_path / "bad.yaml")
    assert "bad.yaml" in str(info.value) or "nowhere.pgm" in str(info.value) or "expected" in str(info.value)


def test_missing_yaml_file(tmp_path):
    with pytest.raises(MapError, match="nothing.yaml: cannot read"):
        load_map(tmp_path / "nothing.yaml")


PGM_CASES = [
    (b"P9\n2 2\n255\n" + bytes(12), "magic number = b'P9'.*P2.*P5"),
    (b"GIF89a" + bytes(20), "magic number = b'GI'"),
    (b"", "magic number"),
    (b"P5\n2 2\n255\n\x00\x00\x00", "raster = '3 bytes'.*truncated"),
    (b"P5\n2 2\n0\n" + bytes(4), "maxval = 0"),
    (b"P5\n2 2\n70000\n" + bytes(8), "maxval = 70000"),
    (b"P5\n2 2", "header maxval.*header ends early"),
    (b"P5\nwide 2\n255\n" + bytes(4), "header width = b'wide"),
    (b"P5\n0 2\n255\n", "width x height = '0 x 2'"),
    (b"P5\n2 1\n100\n\x00\x65", "raster sample = 101.*0..maxval = 100"),
    (b"P2\n2 1\n255\n1 x2\n", "raster sample = b'x2'"),
    (b"P2\n2 2\n255\n1 2 3\n", "raster = '3 samples'.*truncated"),
    (b"P5\n2 1\n65535\n\x00\x01\x00", "raster = '3 bytes'"),
]


@pytest.mark.parametrize(("data", "message"), PGM_CASES)
def test_malformed_pgm_names_the_image_and_the_field(tmp_path, data, message):
    (tmp_path / "map.pgm").write_bytes(data)
    with pytest.raises(MapError, match=message) as info:
        load_map(write_yaml(tmp_path / "map.yaml"))
    assert "map.pgm" in str(info.value)


def test_corrupt_png_is_a_map_error(tmp_path):
    (tmp_path / "map.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(30))
    with pytest.raises(MapError, match="map.png: image.*cannot decode"):
        load_map(write_yaml(tmp_path / "map.yaml", image="map.png"))


# -- fuzzing: a grid or a MapError, nothing else -----------------------------------------------------------
yaml_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10, 10**30) | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=6)


@st.composite
def yaml_documents(draw) -> str:
    """Random text now and then; mostly a valid map YAML with some fields missing or replaced."""
    if draw(st.integers(0, 4)) == 4:
        return draw(st.text(max_size=200))
    doc = {}
    for key, value in GOOD.items():
        choice = draw(st.integers(0, 15))
        if choice == 15:
            continue  # missing
        doc[key] = value if choice < 14 else draw(yaml_values)
    if draw(st.booleans()):
        doc["mode"] = draw(st.sampled_from(["trinary", "scale", "raw"]) | yaml_values)
    return yaml.safe_dump(doc)


@st.composite
def valid_image_bytes(draw) -> bytes:
    """A well-formed P2, P5 (8 or 16 bit) or PNG image of random pixels."""
    kind = draw(st.sampled_from(["P5", "P2", "PNG"]))
    w, h = draw(st.integers(1, 5)), draw(st.integers(1, 5))
    maxval = draw(st.sampled_from([255, 1, 100, 65535]))
    samples = draw(arrays(np.int64, (h, w), elements=st.integers(0, maxval)))
    if kind == "P2":
        return f"P2\n{w} {h}\n{maxval}\n".encode() + " ".join(map(str, samples.ravel())).encode()
    if kind == "P5":
        body = samples.astype(">u2" if maxval > 255 else np.uint8).tobytes()
        return f"P5\n{w} {h}\n{maxval}\n".encode() + body
    buffer = io.BytesIO()
    mode = draw(st.sampled_from(["L", "LA", "RGB", "RGBA", "P"]))
    pixels = np.repeat((samples % 256).astype(np.uint8)[..., None], len(mode) if mode != "P" else 1, axis=2)
    Image.fromarray(pixels.squeeze(axis=2) if pixels.shape[2] == 1 else pixels, mode).save(buffer, "PNG")
    return buffer.getvalue()


@st.composite
def image_bytes(draw) -> bytes:
    """Random bytes, well-formed images, and well-formed images truncated or with a byte changed."""
    kind = draw(st.integers(0, 2))
    if kind == 2:
        return draw(st.binary(max_size=200))
    data = draw(valid_image_bytes())
    if kind == 1:
        i = draw(st.integers(0, len(data) - 1))
        if draw(st.booleans()):
            data = data[:i]
        else:
            data = data[:i] + bytes([draw(st.integers(0, 255))]) + data[i + 1:]
    return data


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.filterwarnings("ignore::PIL.Image.DecompressionBombWarning")  # mutated PNG headers
@settings(max_examples=300, deadline=None)
@given(text=yaml_documents(), image=image_bytes(), image_name=st.sampled_from(["map.pgm", "map.png"]))
def test_loader_returns_a_grid_or_raises_map_error(fuzz_dir, text, image, image_name):
    (fuzz_dir / "map.pgm").write_bytes(image)
    (fuzz_dir / "map.png").write_bytes(image)
    yaml_path = fuzz_dir / "map.yaml"
    yaml_path.write_text(text.replace("map.pgm", image_name), encoding="utf-8", errors="surrogatepass")
    try:
        grid = load_map(yaml_path)
    except MapError as e:
        assert str(e)
        return
    assert isinstance(grid, OccupancyGrid)
    assert grid.occupancy.dtype == np.int8 and np.isin(grid.occupancy, np.arange(-1, 101)).all()
    assert np.isfinite(grid.resolution) and grid.resolution > 0


def test_unreadable_image_permissions(tmp_path):
    if os.name != "posix" or os.geteuid() == 0:
        pytest.skip("file permissions do not apply")
    path = write_p5(tmp_path / "map.pgm", np.zeros((2, 2)))
    path.chmod(0)
    with pytest.raises(MapError, match="map.pgm: cannot read the map image"):
        load_map(write_yaml(tmp_path / "map.yaml"))
