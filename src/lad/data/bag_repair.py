"""Repairing an interrupted recording: every complete chunk of a truncated MCAP file, rewritten as a new bag.

A recording killed before it closed leaves an MCAP file without its summary and footer, and no
``metadata.yaml``. The records of an MCAP file follow each other as ``opcode (u8), length (u64), content``;
rosbags' writer puts the schemas, channels and messages inside chunk records. :func:`repair_bag` reads the
records in order, keeps every chunk that is whole, and writes their messages through rosbags' writer into a
new bag next to the old one, then swaps the two, so a failed repair leaves the original untouched.
"""

from __future__ import annotations

import shutil
import struct
from dataclasses import dataclass
from pathlib import Path

import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from lad.core.errors import BagError
from lad.data.bag_writer import SIDECAR

MAGIC = b"\x89MCAP0\r\n"
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x03, 0x04, 0x05, 0x06


@dataclass(frozen=True)
class RepairReport:
    """What a repair recovered."""

    path: Path
    messages: int
    topics: dict[str, int]
    dropped_bytes: int  # bytes at the end that were not a whole chunk


def _string(data: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", data, pos)
    return data[pos + 4:pos + 4 + n].decode("utf-8"), pos + 4 + n


def _records(data: bytes, pos: int):
    """``(opcode, content, end)`` of each whole record from ``pos``; stops at the first incomplete one."""
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        end = pos + 9 + length
        if end > len(data):
            return
        yield opcode, data[pos + 9:end], end
        pos = end


def _decompress(compression: str, payload: bytes, size: int) -> bytes:
    if compression == "":
        return payload
    if compression == "zstd":
        try:
            from compression import zstd  # type: ignore[import-not-found]
        except ImportError:
            from backports import zstd  # type: ignore[import-not-found,no-redef]
        return zstd.decompress(payload)
    if compression == "lz4":
        from lz4.frame import decompress

        return decompress(payload)
    raise ValueError(f"unknown chunk compression {compression!r}")


def scan_mcap(data: bytes) -> tuple[dict, dict, list, int]:
    """Schemas, channels, messages ``(channel, log_time, data)`` of the whole chunks, and the bytes used."""
    if not data.startswith(MAGIC):
        raise ValueError("not an MCAP file (no magic bytes)")
    schemas: dict[int, tuple[str, str, str]] = {}
    channels: dict[int, tuple[str, int, str]] = {}
    messages: list[tuple[int, int, bytes]] = []
    used = len(MAGIC)

    def take(opcode: int, content: bytes) -> None:
        if opcode == _SCHEMA:
            (sid,) = struct.unpack_from("<H", content, 0)
            name, pos = _string(content, 2)
            encoding, pos = _string(content, pos)
            (n,) = struct.unpack_from("<I", content, pos)
            schemas[sid] = (name, encoding, content[pos + 4:pos + 4 + n].decode("utf-8"))
        elif opcode == _CHANNEL:
            cid, sid = struct.unpack_from("<HH", content, 0)
            topic, pos = _string(content, 4)
            encoding, pos = _string(content, pos)
            channels[cid] = (topic, sid, encoding)
        elif opcode == _MESSAGE:
            cid, _seq, log_time, _publish = struct.unpack_from("<HIQQ", content, 0)
            messages.append((cid, log_time, content[22:]))

    for opcode, content, end in _records(data, len(MAGIC)):
        if opcode == _CHUNK:
            _start, _end, size, _crc = struct.unpack_from("<QQQI", content, 0)
            compression, pos = _string(content, 28)
            (n,) = struct.unpack_from("<Q", content, pos)
            payload = content[pos + 8:pos + 8 + n]
            if len(payload) != n:
                break
            for inner_opcode, inner, _ in _records(_decompress(compression, payload, size), 0):
                take(inner_opcode, inner)
        else:
            take(opcode, content)
        used = end
    return schemas, channels, messages, used


def repair_bag(path: str | Path, *, out: str | Path | None = None) -> RepairReport:
    """Recover an interrupted MCAP recording.

    Args:
        path: the bag directory (or its ``.mcap`` file).
        out: where to write the repaired bag; ``None`` repairs in place (the old files are replaced only once
            the new bag is complete).

    Raises:
        BagError: no MCAP file, or not even the first chunk survived.
    """
    path = Path(path)
    directory = path.parent if path.suffix == ".mcap" else path
    files = sorted(directory.glob("*.mcap")) if directory.is_dir() else []
    if not files:
        raise BagError(path, "has no .mcap file to repair", "give the directory of an interrupted lad recording")
    data = b"".join(f.read_bytes() for f in files[:1])
    try:
        schemas, channels, messages, used = scan_mcap(data)
    except (ValueError, struct.error, UnicodeDecodeError) as error:
        raise BagError(files[0], f"cannot be repaired ({error})", "the file is not an MCAP recording") from None
    if not channels:
        raise BagError(files[0], "no complete chunk survived (nothing was flushed before the recording stopped)",
                       "record again; nothing can be recovered")
    target = Path(out) if out is not None else directory.with_name(directory.name + ".repairing")
    if target.exists():
        raise BagError(target, "exists already", "delete it or choose another --out")
    store = get_typestore(Stores.EMPTY)
    for name, encoding, text in schemas.values():
        if encoding == "ros2msg":
            store.register(get_types_from_msg(text, name))
    counts: dict[str, int] = {}
    try:
        with Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            sidecar = directory / SIDECAR
            if sidecar.exists():
                for key, value in (yaml.safe_load(sidecar.read_text(encoding="utf-8")) or {}).items():
                    writer.set_custom_data(str(key), str(value))
            writer.set_custom_data("lad.complete", "false")
            writer.set_custom_data("lad.repaired", f"{len(messages)} messages from {used} of {len(data)} bytes")
            connections = {}
            for cid, (topic, sid, _encoding) in sorted(channels.items()):
                name, _enc, text = schemas[sid]
                connections[cid] = writer.add_connection(topic, name, msgdef=text, rihs01=store.hash_rihs01(name))
                counts[topic] = 0
            for cid, log_time, payload in messages:
                writer.write(connections[cid], log_time, payload)
                counts[channels[cid][0]] += 1
    except Exception as error:
        shutil.rmtree(target, ignore_errors=True)
        raise BagError(path, f"repair failed ({error})", "the recording cannot be recovered") from None
    if (directory / SIDECAR).exists():
        shutil.copy2(directory / SIDECAR, target / SIDECAR)
    if out is None:
        backup = directory.with_name(directory.name + ".broken")
        directory.rename(backup)
        target.rename(directory)
        shutil.rmtree(backup)
        target = directory
    return RepairReport(path=target, messages=len(messages), topics=counts, dropped_bytes=len(data) - used)
