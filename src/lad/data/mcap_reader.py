"""Reading MCAP files record by record, whole or cut short: what :mod:`lad.data.bag_repair` recovers and
:mod:`lad.data.bag_diagnosis` inspects.

The records of an MCAP file follow each other as ``opcode (u8), length (u64), content`` after the magic bytes;
schemas, channels and messages sit at the top level or inside chunk records (compressed or not). A file that a
kill cut short ends in the middle of a record: :func:`scan_mcap` keeps every record that is whole and says how
many bytes that was. It reads rosbags', lad's and rosbag2's own MCAP files alike.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field

import yaml

MAGIC = b"\x89MCAP0\r\n"
SCHEMA, CHANNEL, MESSAGE, CHUNK, FOOTER, METADATA = 0x03, 0x04, 0x05, 0x06, 0x02, 0x0C


@dataclass(frozen=True)
class Schema:
    """A schema record: the message type, its definition's encoding (``ros2msg``, ``ros2idl``) and text."""

    name: str
    encoding: str
    text: str


@dataclass(frozen=True)
class Channel:
    """A channel record: topic, schema id, message encoding (``cdr``) and metadata (``offered_qos_profiles``)."""

    topic: str
    schema: int
    encoding: str
    metadata: dict[str, str]


@dataclass
class McapContent:
    """Everything whole in one MCAP file."""

    size: int  # [bytes] of the file
    used: int  # [bytes] up to the end of the last whole top-level record
    complete: bool  # the file ends with the footer and the magic bytes
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # (channel id, log time [ns], data)
    custom_data: dict[str, str] = field(default_factory=dict)  # from the rosbag2 metadata record, if any


def read_string(data: bytes, pos: int) -> tuple[str, int]:
    """A ``u32`` length-prefixed UTF-8 string at ``pos``, and the position after it."""
    (n,) = struct.unpack_from("<I", data, pos)
    if pos + 4 + n > len(data):
        raise ValueError("string runs past its record")
    return data[pos + 4:pos + 4 + n].decode("utf-8"), pos + 4 + n


def read_map(data: bytes, pos: int) -> tuple[dict[str, str], int]:
    """A ``u32`` byte-length-prefixed map of strings to strings."""
    (n,) = struct.unpack_from("<I", data, pos)
    end, pos, out = pos + 4 + n, pos + 4, {}
    while pos < end:
        key, pos = read_string(data, pos)
        out[key], pos = read_string(data, pos)
    return out, end


def mcap_records(data: bytes, pos: int) -> Iterator[tuple[int, bytes, int]]:
    """``(opcode, content, end)`` of each whole record from ``pos``; stops at the first incomplete one."""
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        end = pos + 9 + length
        if end > len(data):
            return
        yield opcode, data[pos + 9:end], end
        pos = end


def decompress(compression: str, payload: bytes) -> bytes:
    """A chunk's records: ``""`` (none), ``zstd`` or ``lz4``."""
    if compression == "":
        return payload
    if compression == "zstd":
        try:
            from compression import zstd  # type: ignore[import-not-found]
        except ImportError:
            from backports import zstd  # type: ignore[import-not-found,no-redef]
        return zstd.decompress(payload)
    if compression == "lz4":
        from lz4.frame import decompress as lz4_decompress

        return lz4_decompress(payload)
    raise ValueError(f"unknown chunk compression {compression!r}")


def scan_mcap(data: bytes) -> McapContent:
    """The schemas, channels and messages of every whole record of an MCAP file (a cut-off chunk is dropped).

    Raises:
        ValueError: not an MCAP file (no magic bytes) or an unknown chunk compression; ``struct.error`` or
            ``UnicodeDecodeError`` for a record that is whole but malformed.
    """
    if not data.startswith(MAGIC):
        raise ValueError("not an MCAP file (no magic bytes)")
    content = McapContent(size=len(data), used=len(MAGIC),
                          complete=len(data) >= 2 * len(MAGIC) + 9 and data.endswith(MAGIC))

    def take(opcode: int, body: bytes) -> None:
        if opcode == SCHEMA:
            (sid,) = struct.unpack_from("<H", body, 0)
            name, pos = read_string(body, 2)
            encoding, pos = read_string(body, pos)
            (n,) = struct.unpack_from("<I", body, pos)
            content.schemas[sid] = Schema(name, encoding, body[pos + 4:pos + 4 + n].decode("utf-8"))
        elif opcode == CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, pos = read_string(body, 4)
            encoding, pos = read_string(body, pos)
            metadata = read_map(body, pos)[0] if pos < len(body) else {}
            content.channels[cid] = Channel(topic, sid, encoding, metadata)
        elif opcode == MESSAGE:
            cid, _seq, log_time, _publish = struct.unpack_from("<HIQQ", body, 0)
            content.messages.append((cid, log_time, body[22:]))
        elif opcode == METADATA:
            name, pos = read_string(body, 0)
            if name == "rosbag2":
                values = read_map(body, pos)[0]
                try:
                    info = yaml.safe_load(values.get("serialized_metadata", "")) or {}
                    custom = info.get("custom_data") or {}
                    content.custom_data.update({str(k): str(v) for k, v in custom.items()})
                except (yaml.YAMLError, AttributeError):
                    pass

    for opcode, body, end in mcap_records(data, len(MAGIC)):
        if opcode == CHUNK:
            _start, _end, _size, _crc = struct.unpack_from("<QQQI", body, 0)
            compression, pos = read_string(body, 28)
            (n,) = struct.unpack_from("<Q", body, pos)
            payload = body[pos + 8:pos + 8 + n]
            if len(payload) != n:
                break
            for inner_opcode, inner, _ in mcap_records(decompress(compression, payload), 0):
                take(inner_opcode, inner)
        elif opcode == FOOTER:
            content.used = end
            break
        else:
            take(opcode, body)
        content.used = end
    return content
