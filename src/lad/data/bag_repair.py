"""Repairing a bag: every whole record of every MCAP file of an interrupted or unindexed recording, rewritten as
one new, complete bag.

Two things need a repair. A recording killed before it closed leaves an MCAP file without its summary and footer,
and no ``metadata.yaml``; a bag split by size whose ``metadata.yaml`` was lost (rosbag2's ``multiple_files``) has
whole MCAP files but no index. :func:`repair_bag` reads every MCAP file of the bag in split order
(:mod:`lad.data.mcap_reader`), keeps every whole chunk, and writes the messages into a new bag with
:class:`~lad.data.mcap_writer.McapBagWriter`. Schemas travel as they are (service-event types included), so no
type is parsed.

Nothing is lost on the way: the new bag is written into a staging directory beside its destination, read back
with rosbags and its message counts compared with what was recovered; only then does it take the old bag's
place (in place) or appear at ``out``; the old files are deleted last. A bag that is complete already
(``metadata.yaml`` and whole MCAP files) is refused, so its lad metadata stays as it is.
"""

from __future__ import annotations

import errno
import os
import shutil
import struct
import uuid
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from lad.core.errors import BagError
from lad.data.bag_diagnosis import bag_files, diagnose, is_lfs_pointer
from lad.data.bag_writer import SIDECAR
from lad.data.mcap_reader import McapContent, scan_mcap
from lad.data.mcap_writer import McapBagWriter

CHUNK_BYTES = 4 << 20  # [bytes] messages per chunk of the repaired bag


@dataclass(frozen=True)
class RepairReport:
    """What a repair recovered."""

    path: Path  # the repaired bag
    messages: int
    topics: dict[str, int]  # messages per topic
    files: int  # MCAP files read
    dropped_bytes: int  # bytes at the ends of truncated files that were not a whole chunk


def _rihs01(schema) -> str:
    """The type hash rosbags computes for a schema, or ``""`` where it cannot (rosbags skips the check then)."""
    if schema.encoding != "ros2msg":
        return ""
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(schema.text, schema.name))
        return store.hash_rihs01(schema.name)
    except Exception:  # service events and other types rosbags cannot name: keep the bag readable without
        return ""


def _qos(metadata: dict[str, str]) -> list:
    try:
        value = yaml.safe_load(metadata.get("offered_qos_profiles", "") or "[]")
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


def _custom_data(directory: Path | None, contents: list[McapContent]) -> dict[str, str]:
    """What was run: the sidecar lad writes at the start, the files' rosbag2 metadata, then ``metadata.yaml``."""
    custom: dict[str, str] = {}
    sources = [directory / SIDECAR] if directory is not None else []
    for source in sources:
        if source.is_file():
            try:
                custom.update({str(k): str(v) for k, v in (yaml.safe_load(source.read_text("utf-8")) or {}).items()})
            except (yaml.YAMLError, AttributeError, OSError):
                pass
    for content in contents:
        custom.update(content.custom_data)
    if directory is not None and (directory / "metadata.yaml").is_file():
        try:
            info = yaml.safe_load((directory / "metadata.yaml").read_text("utf-8"))["rosbag2_bagfile_information"]
            custom.update({str(k): str(v) for k, v in (info.get("custom_data") or {}).items()})
        except (yaml.YAMLError, KeyError, TypeError, AttributeError, OSError):
            pass
    return custom


def _disk_error(path: Path, error: OSError) -> BagError:
    cause = os.strerror(error.errno) if error.errno else str(error)
    fix = ("free space on that disk, or write the repaired bag elsewhere with --out; the original bag is untouched"
           if error.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG) else "the original bag is untouched")
    return BagError(path, f"cannot write the repaired bag ({cause})", fix)


def _write(target: Path, contents: list[McapContent], custom: dict[str, str]) -> dict[str, int]:
    """The recovered messages as a new bag at ``target``; returns the messages per topic."""
    writer = McapBagWriter(target)
    ids: dict[tuple[str, str, str], int] = {}
    counts: Counter[str] = Counter()
    try:
        for content in contents:
            local: dict[int, int] = {}
            for cid, channel in sorted(content.channels.items()):
                schema = content.schemas.get(channel.schema)
                if schema is None:
                    continue
                key = (channel.topic, schema.name, channel.encoding)
                if key not in ids:
                    ids[key] = writer.add_connection(channel.topic, schema.name, schema.text, _rihs01(schema),
                                                     _qos(channel.metadata), encoding=channel.encoding,
                                                     schema_encoding=schema.encoding)
                local[cid] = ids[key]
            kept = [(local[c], t, d) for c, t, d in content.messages if c in local]
            start = 0
            while start < len(kept):
                size, stop = 0, start
                while stop < len(kept) and (size < CHUNK_BYTES or stop == start):
                    size += len(kept[stop][2])
                    stop += 1
                block = kept[start:stop]
                writer.write_block(np.array([c for c, _, _ in block]), np.array([t for _, t, _ in block]),
                                   b"".join(d for _, _, d in block), np.array([len(d) for _, _, d in block]))
                writer.close_chunk()
                start = stop
            for c, _, _ in kept:
                counts[writer.topics[c - 1]["name"]] += 1
        for topic, _, _ in ids:
            counts[topic] += 0  # a topic without messages is listed too
        writer.custom_data = custom
        writer.close()
    except BaseException:
        writer.abort()
        raise
    return dict(counts)


def _verify(target: Path, counts: dict[str, int]) -> None:
    """Read the new bag back with rosbags: it must hold exactly the messages written."""
    from rosbags.highlevel import AnyReader

    from lad.data.messages import typestore

    try:
        with AnyReader([target], default_typestore=typestore()) as reader:
            found = {topic: 0 for topic in counts}
            for connection in reader.connections:
                found[connection.topic] = found.get(connection.topic, 0) + int(connection.msgcount)
            read = sum(1 for _ in reader.messages())
    except Exception as error:  # noqa: BLE001 - any failure means the copy is not to be trusted
        raise BagError(target, f"the repaired bag does not read back ({error})",
                       "the original bag is untouched; report this with the bag") from None
    if found != counts or read != sum(counts.values()):
        raise BagError(target, f"the repaired bag reads back {read} messages ({found}), not the {counts} written",
                       "the original bag is untouched; report this with the bag")


def repair_bag(path: str | Path, *, out: str | Path | None = None) -> RepairReport:
    """Recover an interrupted or unindexed MCAP recording as a complete bag.

    Args:
        path: the bag directory (every ``.mcap`` file in it, in split order), or one bare ``.mcap`` file.
        out: where to write the repaired bag (a new directory). ``None`` repairs a bag directory in place (its
            files are replaced only once the new bag is written and read back) and writes a bare file's repair
            beside it, in a directory named after it without ``.mcap``.

    Returns:
        What was recovered. The bag's ``custom_data`` keeps what the recording said (lad's sidecar, the files'
        and ``metadata.yaml``'s custom data), with ``lad.repaired`` saying what was read and, when a recording
        was cut short, ``lad.complete: 'false'``.

    Raises:
        BagError: no MCAP file, a Git LFS pointer, nothing to repair (the bag is complete), not even the first
            chunk survived, ``out`` exists, or the disk is full (the original is untouched).
    """
    path = Path(path)
    if not path.exists():
        raise BagError(path, "no such bag", "give the directory of an interrupted recording")
    in_place = out is None and path.is_dir()
    directory = path if path.is_dir() else None
    files = [f for f in bag_files(path) if f.suffix == ".mcap"]
    if not files:
        kinds = sorted({f.suffix for f in bag_files(path)})
        raise BagError(path, "has no .mcap file to repair" + (f" (it has {', '.join(kinds)} files)" if kinds else ""),
                       "lad bag repair recovers MCAP recordings; give the directory of one")
    for file in files:
        if is_lfs_pointer(file) or file.stat().st_size == 0:
            raise diagnose(path)
    contents: list[McapContent] = []
    for file in files:
        try:
            contents.append(scan_mcap(file.read_bytes()))
        except (ValueError, struct.error, UnicodeDecodeError) as error:
            raise BagError(file, f"cannot be repaired ({error})", "it is not an MCAP recording") from None
        except OSError as error:
            raise BagError(file, f"cannot be read ({os.strerror(error.errno or 0) or error})",
                           "check the file's permissions and disk") from None
    if directory is not None and (directory / "metadata.yaml").exists() and all(c.complete for c in contents):
        raise BagError(path, f"is complete (metadata.yaml and {len(files)} whole MCAP file(s)): nothing to repair",
                       f"read it with `lad bag info {path}`")
    if not any(c.channels for c in contents):
        raise BagError(files[0], "no complete chunk survived (nothing was flushed before the recording stopped)",
                       "record again; nothing can be recovered")
    dropped = sum(c.size - c.used for c in contents if not c.complete)
    messages = sum(len(c.messages) for c in contents)
    custom = _custom_data(directory, contents)
    was_lad = any(k.startswith("lad.") for k in custom)
    if dropped or (was_lad and directory is not None and not (directory / "metadata.yaml").exists()):
        custom["lad.complete"] = "false"
    custom["lad.repaired"] = (f"{messages} messages from {len(files)} MCAP file(s)"
                              + (f"; {dropped} bytes at the end dropped" if dropped else ""))
    destination = path if in_place else Path(out) if out is not None else path.with_suffix("")
    if not in_place and destination.exists():
        raise BagError(destination, "exists already", "delete it or choose another --out")
    staging = destination.parent / f".{destination.name}.repair-{os.getpid()}-{uuid.uuid4().hex[:6]}"
    target = staging / destination.name  # the data file is named after the bag, as rosbag2 names it
    try:
        staging.mkdir(parents=True)
        counts = _write(target, contents, custom)
        if directory is not None:  # what else the bag directory holds (lad's sidecar, a lab's notes) comes along
            for item in directory.iterdir():
                if item.suffix in (".mcap", ".db3") or item.name == "metadata.yaml":
                    continue
                if item.is_dir():
                    shutil.copytree(item, target / item.name, symlinks=True)
                else:
                    shutil.copy2(item, target / item.name, follow_symlinks=False)
        _verify(target, counts)
        if in_place:
            old = destination.parent / f".{destination.name}.original-{uuid.uuid4().hex[:6]}"
            destination.rename(old)
            try:
                target.rename(destination)
            except BaseException:
                old.rename(destination)
                raise
            shutil.rmtree(old)
        else:
            target.rename(destination)
    except OSError as error:
        raise _disk_error(destination, error) from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return RepairReport(path=destination, messages=messages, topics=counts, files=len(files), dropped_bytes=dropped)
