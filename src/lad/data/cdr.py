"""Fast CDR serialisation of the fixed-layout messages of a recording, many messages at once.

A lad recording's frequent messages (``LaserScan``, ``Odometry``, ``TFMessage``, ``Joy``, ``Twist``, ``Gaze``) have
the same byte layout in every tick of a bag: the frame ids are constant per topic and the arrays have constant
lengths. So each topic's messages are rows of one numpy structured array whose dtype places every field at its
CDR offset (little endian, fields aligned to their size from the start of the payload, after the 4-byte
encapsulation header); constants (frame ids, sequence lengths) are filled in once from a template row, and a
whole block of messages serialises with one ``tobytes()``. The bytes equal rosbags' ``serialize_cdr``
(``tests/data/test_cdr.py`` compares every type on random values); rarer messages (``/map``, ``/plan``,
``/goal``, ``/tf_static``) still go through rosbags.

Example:
    >>> layout = twist_layout()
    >>> rows = layout.rows(3)  # (3,) structured, template bytes
    >>> rows["linear_x"] = [0.1, 0.2, 0.3]
    >>> len(rows.tobytes()) == 3 * 52
    True
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little endian, no options


class _Builder:
    """Accumulates fields at CDR offsets; offsets here count from the start of the payload."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.formats: list[object] = []
        self.offsets: list[int] = []
        self.constants: list[tuple[int, bytes]] = []
        self.offset = 0  # [bytes] past the encapsulation header

    def _align(self, size: int) -> None:
        self.offset += -self.offset % size

    def field(self, name: str, dtype: str, count: int | None = None) -> None:
        """A scalar (``count`` None) or a ``(count,)`` array field of ``dtype`` (little endian)."""
        dt = np.dtype(dtype).newbyteorder("<")
        self._align(dt.itemsize)
        self.names.append(name)
        self.formats.append(dt if count is None else (dt, (count,)))
        self.offsets.append(4 + self.offset)
        self.offset += dt.itemsize * (1 if count is None else count)

    def constant(self, value: bytes, align: int) -> None:
        self._align(align)
        self.constants.append((4 + self.offset, value))
        self.offset += len(value)

    def uint32(self, value: int) -> None:
        """A constant ``uint32`` (a sequence length)."""
        self.constant(int(value).to_bytes(4, "little"), 4)

    def string(self, text: str) -> None:
        """A constant string: ``uint32`` length with the NUL, the bytes, the NUL."""
        data = text.encode() + b"\x00"
        self.uint32(len(data))
        self.constants.append((4 + self.offset, data))
        self.offset += len(data)

    def header(self, prefix: str, frame: str) -> None:
        """``std_msgs/Header``: the stamp as fields ``{prefix}sec``, ``{prefix}nanosec``, a constant frame id."""
        self.field(f"{prefix}sec", "i4")
        self.field(f"{prefix}nanosec", "u4")
        self.string(frame)

    def build(self) -> CdrLayout:
        itemsize = 4 + self.offset
        dtype = np.dtype({"names": self.names, "formats": self.formats, "offsets": self.offsets,
                          "itemsize": itemsize})
        template = bytearray(itemsize)
        template[:4] = ENCAPSULATION
        for offset, value in self.constants:
            template[offset:offset + len(value)] = value
        return CdrLayout(dtype, bytes(template))


@dataclass(frozen=True)
class CdrLayout:
    """The byte layout of one topic's messages: a structured dtype (one row = one message) and a template row."""

    dtype: np.dtype
    template: bytes  # one message: constants set, every field zero

    @property
    def size(self) -> int:
        """[bytes] of one serialised message, encapsulation header included."""
        return self.dtype.itemsize

    def rows(self, n: int) -> np.ndarray:
        """``(n,)`` messages holding the template (constants set, every field zero); fill fields, then
        ``tobytes()`` gives the ``n`` messages back to back."""
        # Through bytes: assigning a structured value would copy the named fields only, not the constants.
        return np.tile(np.frombuffer(self.template, dtype=np.uint8), n).view(self.dtype)


def stamp_fields(rows: np.ndarray, stamps_ns: np.ndarray, prefix: str = "") -> None:
    """Set the ``{prefix}sec`` / ``{prefix}nanosec`` fields of ``rows`` from ``stamps_ns (n,)`` [ns]."""
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    rows[f"{prefix}sec"] = stamps // 1_000_000_000
    rows[f"{prefix}nanosec"] = stamps % 1_000_000_000


def laser_scan_layout(frame: str, n_ranges: int, n_intensities: int = 0) -> CdrLayout:
    """``sensor_msgs/LaserScan`` with ``n_ranges`` ranges; fields ``angle_min ... range_max``, ``ranges``."""
    b = _Builder()
    b.header("", frame)
    for name in ("angle_min", "angle_max", "angle_increment", "time_increment", "scan_time", "range_min",
                 "range_max"):
        b.field(name, "f4")
    b.uint32(n_ranges)
    b.field("ranges", "f4", n_ranges)
    b.uint32(n_intensities)
    if n_intensities:
        b.field("intensities", "f4", n_intensities)
    return b.build()


def _vector3(b: _Builder, prefix: str) -> None:
    for axis in "xyz":
        b.field(f"{prefix}{axis}", "f8")


def _quaternion(b: _Builder, prefix: str) -> None:
    for axis in "xyzw":
        b.field(f"{prefix}{axis}", "f8")


def odometry_layout(frame: str, child_frame: str) -> CdrLayout:
    """``nav_msgs/Odometry``: ``position_{x,y,z}``, ``orientation_{x,y,z,w}``, ``pose_covariance`` (36,),
    ``linear_{x,y,z}``, ``angular_{x,y,z}``, ``twist_covariance`` (36,)."""
    b = _Builder()
    b.header("", frame)
    b.string(child_frame)
    _vector3(b, "position_")
    _quaternion(b, "orientation_")
    b.field("pose_covariance", "f8", 36)
    _vector3(b, "linear_")
    _vector3(b, "angular_")
    b.field("twist_covariance", "f8", 36)
    return b.build()


def tf_layout(frames: list[tuple[str, str]]) -> CdrLayout:
    """``tf2_msgs/TFMessage`` of ``len(frames)`` ``(parent, child)`` transforms; transform ``i`` has fields
    ``t{i}_sec``, ``t{i}_nanosec``, ``t{i}_translation_{x,y,z}``, ``t{i}_rotation_{x,y,z,w}``."""
    b = _Builder()
    b.uint32(len(frames))
    for i, (parent, child) in enumerate(frames):
        b.header(f"t{i}_", parent)
        b.string(child)
        _vector3(b, f"t{i}_translation_")
        _quaternion(b, f"t{i}_rotation_")
    return b.build()


def joy_layout(frame: str, n_axes: int, n_buttons: int) -> CdrLayout:
    """``sensor_msgs/Joy``: ``axes`` (n_axes,) float32, ``buttons`` (n_buttons,) int32."""
    b = _Builder()
    b.header("", frame)
    b.uint32(n_axes)
    b.field("axes", "f4", n_axes)
    b.uint32(n_buttons)
    if n_buttons:
        b.field("buttons", "i4", n_buttons)
    return b.build()


def twist_layout() -> CdrLayout:
    """``geometry_msgs/Twist``: ``linear_{x,y,z}``, ``angular_{x,y,z}``."""
    b = _Builder()
    _vector3(b, "linear_")
    _vector3(b, "angular_")
    return b.build()


def gaze_layout(frame: str) -> CdrLayout:
    """``lad_msgs/msg/Gaze``: ``yaw``."""
    b = _Builder()
    b.header("", frame)
    b.field("yaw", "f8")
    return b.build()


def path_message(stamp_ns: int, frame: str, xy: np.ndarray) -> bytes:
    """``nav_msgs/Path`` of planar points ``xy (K, 2)`` [m]: every pose stamped ``stamp_ns`` in ``frame``, z = 0,
    identity orientation (what :meth:`lad.data.bag_writer.BagRecorder.write_plan` records)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    name = frame.encode() + b"\x00"
    header = struct.pack("<iII", sec, nanosec, len(name)) + name
    points = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    out = bytearray(ENCAPSULATION)
    out += header
    out += b"\x00" * (-len(out) % 4) + struct.pack("<I", len(points))
    if len(points):
        # Offsets count from after the encapsulation header: (4 - len(out)) % k pads to a multiple of k.
        out += b"\x00" * ((4 - len(out)) % 4) + header
        out += b"\x00" * ((4 - len(out)) % 8) + struct.pack("<7d", *points[0], 0.0, 0.0, 0.0, 0.0, 1.0)
    if len(points) > 1:
        # A pose ends 8-aligned (its 7 doubles are), so every later pose has the same layout: one template row
        # per pose, x and y filled in by numpy.
        gap = b"\x00" * (-len(header) % 8)
        row = np.frombuffer(header + gap + struct.pack("<7d", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0), dtype=np.uint8)
        rows = np.tile(row, (len(points) - 1, 1))
        at = len(header) + len(gap)
        rows[:, at:at + 16] = np.ascontiguousarray(points[1:], dtype="<f8").view(np.uint8).reshape(-1, 16)
        out += rows.tobytes()
    return bytes(out)
