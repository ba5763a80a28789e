"""ROS map_server maps: a YAML file of metadata next to an image of the occupancy, loaded and saved.

Loading follows Navigation2's ``map_server`` (``nav2_map_server/src/map_io.cpp``) cell for cell:

- ``image`` is a path relative to the YAML file's directory (or absolute); ``resolution`` is in m / pixel;
  ``origin`` ``[x, y, yaw]`` is the pose of the lower-left corner of the lower-left pixel in the map frame;
  ``negate``, ``occupied_thresh`` and ``free_thresh`` are required; ``mode`` defaults to ``trinary``.
- A pixel's *shade* in [0, 1] is the mean of its red, green and blue samples (equal in a grey pixel) over the
  largest sample value. In ``trinary`` mode the alpha channel, where there is one, is averaged in as a fourth
  channel (255 = opaque), as map_server does.
- The occupancy probability is ``p = 1 - shade`` (``p = shade`` when ``negate``). ``trinary``: ``p >
  occupied_thresh`` -> 100, ``p < free_thresh`` -> 0, otherwise -1. ``scale``: a pixel that is not fully
  opaque -> -1, then the same two thresholds, and in between ``rint(100 (p - free) / (occupied - free))``.
  ``raw``: ``round(255 shade)`` when it lies in [0, 100], else -1 (``negate`` is ignored, as in nav2).
- Image row 0 is the top of the map; grid row 0 is the bottom.

Saving writes a binary PGM (free 254, occupied 0, unknown 205) and a trinary YAML with ``free_thresh: 0.196``
(0.25, map_saver's default, would reload the unknown grey 205 as free) and ``occupied_thresh: 0.65``.

PGM (P2 plain and P5 binary, 8 or 16 bit) is parsed here; every other format goes through Pillow.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from lad.core.errors import MapError
from lad.core.types import Pose2D
from lad.world.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

MODES = ("trinary", "scale", "raw")
FREE_PIXEL = 254  # grey written for free cells
OCCUPIED_PIXEL = 0  # grey written for occupied cells
UNKNOWN_PIXEL = 205  # grey written for unknown cells
SAVE_FREE_THRESH = 0.196  # (255 - 205) / 255 = 0.19608 must not count as free
SAVE_OCCUPIED_THRESH = 0.65

# The fields map_server requires, and what a valid value of each looks like.
_EXPECTED = {
    "image": "the image file's path, relative to the YAML file or absolute",
    "resolution": "a positive cell size in metres per pixel",
    "origin": "[x, y, yaw] in metres and radians (the lower-left pixel's pose)",
    "negate": "0 or 1",
    "occupied_thresh": "a probability in [0, 1]",
    "free_thresh": "a probability in [0, 1]",
}


@dataclass(frozen=True, kw_only=True)
class MapMetadata:
    """The contents of a map_server YAML file, validated.

    Attributes:
        image: path of the occupancy image, resolved against the YAML file's directory.
        resolution: [m / pixel].
        origin: pose of the lower-left corner of the lower-left pixel, map frame.
        negate: True when white means occupied.
        occupied_thresh: occupancy probability above which a pixel is occupied, in [0, 1].
        free_thresh: occupancy probability below which a pixel is free, in [0, 1], below occupied_thresh.
        mode: ``trinary``, ``scale`` or ``raw``.
        source: the YAML file (or component) the metadata came from, quoted in errors.
    """

    image: Path
    resolution: float  # [m / pixel]
    origin: Pose2D
    negate: bool = False
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    mode: str = "trinary"
    source: str = "MapMetadata"

    def __post_init__(self) -> None:
        src = self.source
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise MapError(src, "resolution", self.resolution, "a positive cell size in metres per pixel")
        for name in ("occupied_thresh", "free_thresh"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise MapError(src, name, value, "a probability in [0, 1]")
        if self.free_thresh >= self.occupied_thresh:
            raise MapError(src, "free_thresh", self.free_thresh,
                           f"a value below occupied_thresh = {self.occupied_thresh}")
        if self.mode not in MODES:
            raise MapError(src, "mode", self.mode, "one of " + ", ".join(MODES))


def read_map_yaml(yaml_path) -> MapMetadata:
    """Read and validate a map_server YAML file; the image is not opened.

    Raises:
        MapError: the file is unreadable, not a YAML mapping, or a field is missing or invalid.
    """
    path = Path(yaml_path)
    src = str(path)
    try:
        text = path.read_bytes()
    except (OSError, ValueError) as e:
        raise MapError(src, "", problem=f"cannot read the map YAML ({e})",
                       expected="a readable map_server YAML file") from None
    try:
        doc = yaml.safe_load(text)
    except Exception as e:  # noqa: BLE001 - PyYAML raises ValueError, AttributeError, ... on odd input
        detail = " ".join(str(e).split())[:120]
        raise MapError(src, "", problem=f"not valid YAML ({type(e).__name__}: {detail})",
                       expected="a YAML mapping with image, resolution, origin, negate, thresholds") from None
    if not isinstance(doc, dict):
        raise MapError(src, "", type(doc).__name__, "a YAML mapping with image, resolution, origin, negate, "
                       "occupied_thresh and free_thresh", "the document is not a mapping")
    for key in _EXPECTED:
        if key not in doc:
            raise MapError(src, key, expected=_EXPECTED[key])

    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise MapError(src, "image", image, _EXPECTED["image"])
    origin = doc["origin"]
    if not isinstance(origin, list | tuple) or len(origin) != 3:
        raise MapError(src, "origin", origin, _EXPECTED["origin"])
    origin_xyz = [_number(src, f"origin[{i}]", v, _EXPECTED["origin"]) for i, v in enumerate(origin)]
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise MapError(src, "mode", mode, "one of " + ", ".join(MODES))
    return MapMetadata(
        image=(path.parent / image) if not Path(image).is_absolute() else Path(image),
        resolution=_number(src, "resolution", doc["resolution"], _EXPECTED["resolution"]),
        origin=Pose2D(*origin_xyz),
        negate=_negate(src, doc["negate"]),
        occupied_thresh=_number(src, "occupied_thresh", doc["occupied_thresh"], _EXPECTED["occupied_thresh"]),
        free_thresh=_number(src, "free_thresh", doc["free_thresh"], _EXPECTED["free_thresh"]),
        mode=mode,
        source=src,
    )


def _number(src: str, field: str, value, expected: str) -> float:
    """A finite float from a YAML scalar; numeric strings count, as yaml-cpp converts them too."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise MapError(src, field, value, expected)
    try:
        number = float(value)
    except (ValueError, OverflowError):
        raise MapError(src, field, value, expected) from None
    if not math.isfinite(number):
        raise MapError(src, field, value, expected, "not a finite number")
    return number


def _negate(src: str, value) -> bool:
    """map_server reads ``negate`` as an int (non-zero is true) and falls back to a YAML bool."""
    if isinstance(value, bool | int):
        return bool(value)
    if isinstance(value, str):
        word = value.strip().lower()
        if re.fullmatch(r"[+-]?[0-9]+", word):
            return int(word) != 0
        if word in ("true", "yes", "on", "false", "no", "off"):
            return word in ("true", "yes", "on")
    raise MapError(src, "negate", value, _EXPECTED["negate"])


# -- images ---------------------------------------------------------------------------------------------
_PNM_SPACE = b" \t\r\n\v\f"


def read_pgm(path, data: bytes | None = None) -> tuple[np.ndarray, int]:
    """Parse a PGM image, plain (P2) or binary (P5), 8 or 16 bits per sample.

    Comments (``#`` to the end of the line) may stand anywhere in the header, and in a P2 raster.

    Args:
        path: the file (read unless ``data`` is given; quoted in errors).
        data: the file's bytes, when already read.

    Returns:
        ``(samples, maxval)``: ``samples (H, W)`` uint16 with row 0 at the *top* of the image, and the maximum
        sample value (1..65535).

    Raises:
        MapError: wrong magic number, malformed or truncated header or raster, bad maxval, samples > maxval.
    """
    src = str(path)
    if data is None:
        try:
            data = Path(path).read_bytes()
        except (OSError, ValueError) as e:
            raise MapError(src, "", problem=f"cannot read the image ({e})", expected="a readable PGM file") \
                from None
    magic = data[:2]
    if magic not in (b"P2", b"P5"):
        raise MapError(src, "magic number", magic, "P2 (plain) or P5 (binary) PGM")
    pos = 2
    header = []
    for name in ("width", "height", "maxval"):
        pos = _skip_space_and_comments(data, pos)
        start = pos
        while pos < len(data) and 48 <= data[pos] <= 57:
            pos += 1
        token = data[start:pos]
        if not token or (pos < len(data) and data[pos] not in _PNM_SPACE and data[pos] != ord("#")):
            shown = data[start:start + 12]
            problem = "the header ends early" if start >= len(data) else "not a decimal number"
            raise MapError(src, f"header {name}", shown, "a positive decimal integer", problem)
        header.append(int(token))
    width, height, maxval = header
    if width < 1 or height < 1:
        raise MapError(src, "header width x height", f"{width} x {height}", "at least 1 x 1 pixels")
    if not 1 <= maxval <= 65535:
        raise MapError(src, "header maxval", maxval, "an integer in 1..65535")
    n = width * height
    if magic == b"P5":
        if pos < len(data) and data[pos] == ord("#"):  # a comment right after maxval: its newline delimits
            while pos < len(data) and data[pos] not in b"\r\n":
                pos += 1
        pos += 1  # the single whitespace character before the raster
        bytes_per_sample = 1 if maxval < 256 else 2
        need = n * bytes_per_sample
        if len(data) - pos < need:
            raise MapError(src, "raster", f"{max(len(data) - pos, 0)} bytes",
                           f"{need} bytes for {width} x {height} samples", "the file is truncated")
        dtype = np.uint8 if bytes_per_sample == 1 else np.dtype(">u2")
        samples = np.frombuffer(data, dtype=dtype, count=n, offset=pos).astype(np.uint16)
    else:
        text = re.sub(rb"#[^\r\n]*", b" ", data[pos:])
        tokens = text.split(None, n)[:n]
        if len(tokens) < n:
            raise MapError(src, "raster", f"{len(tokens)} samples", f"{n} samples for {width} x {height}",
                           "the file is truncated")
        bad = next((t for t in tokens if not t.isdigit() or len(t.lstrip(b"0")) > 5), None)
        if bad is not None:
            raise MapError(src, "raster sample", bad[:12], f"a decimal integer in 0..{maxval}")
        samples = np.array([int(t) for t in tokens], dtype=np.int64)
    if int(samples.max()) > maxval:
        raise MapError(src, "raster sample", int(samples.max()), f"a value in 0..maxval = {maxval}")
    return samples.reshape(height, width).astype(np.uint16), maxval


def _skip_space_and_comments(data: bytes, pos: int) -> int:
    while pos < len(data):
        if data[pos] in _PNM_SPACE:
            pos += 1
        elif data[pos] == ord("#"):
            while pos < len(data) and data[pos] not in b"\r\n":
                pos += 1
        else:
            break
    return pos


def _read_image(path: Path) -> tuple[np.ndarray, np.ndarray | None, int]:
    """``(rgb (H, W, 3) or grey (H, W), alpha (H, W) or None, maxval)``, row 0 at the top."""
    src = str(path)
    try:
        data = path.read_bytes()
    except (OSError, ValueError) as e:
        raise MapError(src, "", problem=f"cannot read the map image ({e})",
                       expected="an existing, readable image file (PGM, PNG, ...)") from None
    if data[:2] in (b"P2", b"P5"):
        samples, maxval = read_pgm(path, data)
        return samples, None, maxval
    from PIL import Image  # Pillow is only needed for formats other than P2/P5 PGM

    try:
        with Image.open(io.BytesIO(data)) as im:  # the format is sniffed from the content, as map_server does
            im.load()
            return _pillow_pixels(im, src)
    except MapError:
        raise
    except Exception as e:  # noqa: BLE001 - Pillow's decoders raise many kinds of error on bad data
        if path.suffix.lower() in (".pgm", ".pnm"):
            read_pgm(path, data)  # raises the PGM parser's more precise error (e.g. the magic number)
        detail = " ".join(str(e).split())[:120]
        raise MapError(src, "image", data[:8], "an image Pillow can read (PGM, PNG, BMP, ...)",
                       f"cannot decode ({type(e).__name__}: {detail})") from None


def _pillow_pixels(im, src: str) -> tuple[np.ndarray, np.ndarray | None, int]:
    """Samples of a decoded Pillow image, as for :func:`_read_image`."""
    mode = im.mode
    if mode in ("I;16", "I;16L", "I;16B", "I;16N"):
        return np.asarray(im).astype(np.uint16), None, 65535
    if mode == "I":
        grey = np.asarray(im)
        if grey.size and (grey.min() < 0 or grey.max() > 65535):
            raise MapError(src, "pixel values", (int(grey.min()), int(grey.max())),
                           "integer samples in 0..65535")
        return grey.astype(np.uint16), None, 65535
    if mode in ("1", "L"):
        return np.asarray(im.convert("L")), None, 255
    if mode in ("LA", "La", "PA", "RGBA", "RGBa") or (mode == "P" and "transparency" in im.info):
        if mode in ("LA", "La"):
            la = np.asarray(im.convert("LA"))
            return la[..., 0], la[..., 1], 255
        rgba = np.asarray(im.convert("RGBA"))
        return rgba[..., :3], rgba[..., 3], 255
    return np.asarray(im.convert("RGB")), None, 255


def occupancy_from_pixels(pixels: np.ndarray, alpha: np.ndarray | None, maxval: int,
                          meta: MapMetadata) -> np.ndarray:
    """map_server's per-pixel rule: image samples to occupancy values, with the same row order.

    Args:
        pixels: grey ``(H, W)`` or colour ``(H, W, 3)`` samples in 0..maxval.
        alpha: opacity ``(H, W)`` in 0..maxval (maxval = opaque), or None for an opaque image.
        maxval: the largest possible sample value.
        meta: thresholds, ``negate`` and ``mode``.

    Returns:
        ``(H, W)`` int8: 0 free, 100 occupied, -1 unknown, 1..99 in ``scale`` mode, 0..100 in ``raw`` mode.
    """
    if alpha is None and np.ndim(pixels) == 2 and np.size(pixels) > 2 * (maxval + 1):
        # A grey image: apply the same rule once per possible sample value, then look every pixel up.
        table = occupancy_from_pixels(np.arange(maxval + 1)[None, :], None, maxval, meta)[0]
        return table[np.asarray(pixels, dtype=np.intp)]
    px = np.asarray(pixels, dtype=np.float64)
    rgb_sum = px.sum(axis=2) if px.ndim == 3 else 3.0 * px  # (H, W)
    if meta.mode == "raw":
        value = np.floor(rgb_sum / (3.0 * maxval) * 255.0 + 0.5)
        return np.where((value >= 0) & (value <= 100), value, UNKNOWN).astype(np.int8)
    total, channels = rgb_sum, 3
    if meta.mode == "trinary" and alpha is not None:
        total, channels = rgb_sum + alpha, 4  # map_server averages opacity in as a fourth channel
    full = float(channels * maxval)
    occ = total / full if meta.negate else (full - total) / full  # (H, W) occupancy probability
    occupied = occ > meta.occupied_thresh
    free = ~occupied & (occ < meta.free_thresh)
    if meta.mode == "trinary":
        between = np.full(occ.shape, UNKNOWN, dtype=np.float64)
    else:  # scale: linear from free_thresh (0) to occupied_thresh (100)
        span = meta.occupied_thresh - meta.free_thresh
        between = np.clip(np.rint((occ - meta.free_thresh) / span * 100.0), 0, 100)
    out = np.where(occupied, OCCUPIED, np.where(free, FREE, between)).astype(np.int8)
    if meta.mode == "scale" and alpha is not None:
        out[np.asarray(alpha) != maxval] = UNKNOWN
    return out


def load_map(yaml_path) -> OccupancyGrid:
    """Load a map_server map (YAML + image) as an :class:`OccupancyGrid`, exactly as map_server reads it.

    Example:
        >>> grid = load_map("maps/office.yaml")  # doctest: +SKIP
        >>> grid.occupancy[0, 0]  # the lower-left pixel
        100

    Raises:
        MapError: naming the file, the field, the value and what would be valid, for any malformed input.
    """
    meta = read_map_yaml(yaml_path)
    pixels, alpha, maxval = _read_image(meta.image)
    occupancy = occupancy_from_pixels(pixels, alpha, maxval, meta)[::-1]  # image top row -> grid top row
    return OccupancyGrid(occupancy, meta.resolution, meta.origin)


def save_map(grid: OccupancyGrid, yaml_path, image_name: str | None = None) -> Path:
    """Write ``grid`` as a map_server map: a binary PGM and a trinary YAML beside it.

    Free cells are written 254, occupied 0 and unknown 205; other values follow map_saver's trinary rule
    (values up to 20 free, from 65 occupied, in between unknown), so only trinary grids reload unchanged.

    Args:
        grid: the grid to save.
        yaml_path: the YAML file to write; its directory must exist.
        image_name: the image's file name, relative to the YAML's directory; defaults to ``<yaml stem>.pgm``.

    Returns:
        The YAML file's path (what :func:`load_map` takes).
    """
    yaml_path = Path(yaml_path)
    image_name = image_name or yaml_path.with_suffix(".pgm").name
    occ = grid.occupancy.astype(np.int16)
    known = (occ >= 0) & (occ <= 100)
    pixels = np.full(occ.shape, UNKNOWN_PIXEL, dtype=np.uint8)
    pixels[known & (occ <= round(SAVE_FREE_THRESH * 100))] = FREE_PIXEL
    pixels[known & (occ >= round(SAVE_OCCUPIED_THRESH * 100))] = OCCUPIED_PIXEL
    h, w = occ.shape
    header = f"P5\n# lad map, {grid.resolution} m/pixel\n{w} {h}\n255\n".encode("ascii")
    (yaml_path.parent / image_name).write_bytes(header + pixels[::-1].tobytes())
    o = grid.origin
    yaml_path.write_text(
        f"image: {_yaml_str(image_name)}\n"
        f"mode: trinary\n"
        f"resolution: {_yaml_float(grid.resolution)}\n"
        f"origin: [{_yaml_float(o.x)}, {_yaml_float(o.y)}, {_yaml_float(o.yaw)}]\n"
        f"negate: 0\n"
        f"occupied_thresh: {SAVE_OCCUPIED_THRESH}\n"
        f"free_thresh: {SAVE_FREE_THRESH}\n",
        encoding="utf-8")
    return yaml_path


def _yaml_float(x: float) -> str:
    """Shortest round-tripping text of ``x`` that YAML 1.1 (PyYAML) reads as a float, e.g. ``1.0e-05``."""
    text = repr(float(x))
    mantissa, e, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    if e and exponent[0] not in "+-":
        exponent = "+" + exponent
    return mantissa + (("e" + exponent) if e else "")


def _yaml_str(text: str) -> str:
    return yaml.safe_dump(text, default_style='"').strip()


def grey_free_cells(yaml_path) -> np.ndarray:
    """``(H, W)`` bool in grid orientation: cells the map's own thresholds count as free whose pixels are as
    grey as map_saver's unknown (occupancy probability ≥ :data:`SAVE_FREE_THRESH`, the 205 grey).

    nav2_bringup's maps carry ``free_thresh: 0.25``, under which map_server reads the unknown grey 205 as free
    (exactly as lad does): the unknown outside of a building becomes free space. These are those cells, for
    drawings to show and goal placement to avoid. All False for ``raw`` maps and thresholds at or below
    :data:`SAVE_FREE_THRESH`.

    Raises:
        MapError: as :func:`load_map`.
    """
    import dataclasses

    meta = read_map_yaml(yaml_path)
    pixels, alpha, maxval = _read_image(meta.image)
    as_given = occupancy_from_pixels(pixels, alpha, maxval, meta)
    if meta.mode == "raw" or meta.free_thresh <= SAVE_FREE_THRESH:
        return np.zeros(as_given.shape, dtype=bool)[::-1]
    strict = occupancy_from_pixels(pixels, alpha, maxval, dataclasses.replace(meta, free_thresh=SAVE_FREE_THRESH))
    return ((as_given == FREE) & (strict != FREE))[::-1]
