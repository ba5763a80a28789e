"""A corpus of odd bags, generated: the shapes of rosbag2's and foxglove's test resources that lad must read or
reject with a message saying what is actually wrong (no real third-party bag is needed on the machine).

Each builder writes into ``root`` and returns the path to give to ``lad bag info`` / ``lad bag repair``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from lad.data.mcap_writer import McapBagWriter

STRING_MSG = "string data\n"
STRING_TYPE = "std_msgs/msg/String"
SERVICE_EVENT_TYPE = "example_interfaces/srv/AddTwoInts_Event"
# The definition rosbag2 stores for a service event (service introspection): the event info and at most one
# request and one response, with the types they use appended.
SERVICE_EVENT_MSG = """\
service_msgs/ServiceEventInfo info
example_interfaces/srv/AddTwoInts_Request[<=1] request
example_interfaces/srv/AddTwoInts_Response[<=1] response
================================================================================
MSG: service_msgs/ServiceEventInfo
uint8 REQUEST_SENT = 0
uint8 REQUEST_RECEIVED = 1
uint8 RESPONSE_SENT = 2
uint8 RESPONSE_RECEIVED = 3
uint8 event_type
builtin_interfaces/Time stamp
char[16] client_gid
int64 sequence_number
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: example_interfaces/srv/AddTwoInts_Request
int64 a
int64 b
================================================================================
MSG: example_interfaces/srv/AddTwoInts_Response
int64 sum
"""
SERVICE_EVENT_HASH = "RIHS01_" + "5d" * 32
LFS_POINTER = ("version https://git-lfs.github.com/spec/v1\n"
               "oid sha256:4d7a214614ab2935c943f9e0ff69d22eadbb8f32b1258daaa5e2ca24d17e2393\nsize 180225\n")


def string_cdr(text: str) -> bytes:
    """A ``std_msgs/msg/String`` in CDR (little endian)."""
    data = text.encode() + b"\0"
    return b"\x00\x01\x00\x00" + len(data).to_bytes(4, "little") + data


def service_event_cdr(sequence: int, a: int, b: int) -> bytes:
    """An ``AddTwoInts_Event`` carrying a request (event type REQUEST_SENT)."""
    body = bytes([0]) + b"\0\0\0"  # event_type, then align the Time to 4
    body += (100 + sequence).to_bytes(4, "little", signed=True) + (0).to_bytes(4, "little")  # stamp
    body += bytes(16)  # client_gid
    body += bytes(4) + sequence.to_bytes(8, "little", signed=True)  # align to 8, sequence_number
    body += (1).to_bytes(4, "little") + bytes(4) + a.to_bytes(8, "little", signed=True) \
        + b.to_bytes(8, "little", signed=True)  # one request (length, align to 8, a, b)
    body += (0).to_bytes(4, "little")  # no response
    return b"\x00\x01\x00\x00" + body


def _chatter_writer(path: Path) -> tuple[McapBagWriter, int]:
    writer = McapBagWriter(path)
    return writer, writer.add_connection("/chatter", STRING_TYPE, STRING_MSG, "")


def split_bag(root: Path, *, files: int = 3, per_file: int = 40, name: str = "multiple_files") -> Path:
    """rosbag2's ``multiple_files``: ``files`` complete MCAP files of one recording split by size, no
    ``metadata.yaml`` (what ``ros2 bag reindex`` is for). Message ``i`` says ``"hello i"`` at ``i`` ms."""
    bag = root / name
    bag.mkdir(parents=True)
    for f in range(files):
        writer, cid = _chatter_writer(root / f".part-{f}")
        for i in range(f * per_file, (f + 1) * per_file):
            writer.write(cid, i * 1_000_000, string_cdr(f"hello {i}"))
            if i % 10 == 9:
                writer.close_chunk()
        writer.close()
        shutil.move(writer.mcap_path, bag / f"{name}_{f}.mcap")
        shutil.rmtree(root / f".part-{f}")
    return bag


def service_event_bag(root: Path, *, name: str = "bag_with_topics_and_service_events") -> Path:
    """A complete bag with a topic and a service-event channel (service introspection), as rosbag2 records."""
    writer, chatter = _chatter_writer(root / name)
    # rosbag2 stores the type's hash as it does for every topic; the value itself is what ROS computes
    event = writer.add_connection("/add_two_ints/_service_event", SERVICE_EVENT_TYPE, SERVICE_EVENT_MSG,
                                  SERVICE_EVENT_HASH)
    for i in range(10):
        writer.write(chatter, i * 1_000_000, string_cdr(f"hello {i}"))
        writer.write(event, i * 1_000_000 + 1, service_event_cdr(i, i, 2 * i))
    writer.close()
    return root / name


def wrong_serialization_bag(root: Path, *, name: str = "wrong_rmw_test") -> Path:
    """rosbag2's ``wrong_rmw_test``: a sqlite3 bag whose topic says ``serialization_format: wrong_format``."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(root / name, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connection = writer.add_connection("/chatter", STRING_TYPE, typestore=store,
                                           serialization_format="wrong_format")
        for i in range(5):
            writer.write(connection, i * 1_000_000, string_cdr(f"hello {i}"))
    return root / name


def lfs_pointer_bag(root: Path, bag: Path) -> Path:
    """A checkout without ``git lfs pull``: ``bag``'s directory with its MCAP file replaced by an LFS pointer."""
    out = root / f"{bag.name}-lfs"
    shutil.copytree(bag, out)
    for mcap in out.glob("*.mcap"):
        mcap.write_text(LFS_POINTER, encoding="utf-8")
    return out


def lfs_pointer_file(root: Path, name: str = "demo.mcap") -> Path:
    """A bare ``.mcap`` file that is an LFS pointer."""
    path = root / name
    path.write_text(LFS_POINTER, encoding="utf-8")
    return path


def empty_file(root: Path, name: str = "empty.mcap") -> Path:
    """A zero-byte ``.mcap`` file."""
    path = root / name
    path.write_bytes(b"")
    return path


def empty_bag(root: Path, name: str = "empty") -> Path:
    """A complete bag with one topic and no message."""
    writer, _ = _chatter_writer(root / name)
    writer.close()
    return root / name


def truncated_bag(root: Path, bag: Path, fraction: float = 0.5, *, keep_metadata: bool = False) -> Path:
    """``bag`` cut after ``fraction`` of its MCAP file, as a killed recorder leaves it (without metadata.yaml)."""
    out = root / f"{bag.name}-cut"
    shutil.copytree(bag, out)
    mcap = next(out.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(fraction * len(data))])
    if not keep_metadata:
        (out / "metadata.yaml").unlink()
    return out


def chatter_messages(path: Path) -> list[tuple[int, bytes]]:
    """``(log_time, raw)`` of every ``/chatter`` message of a bag, read with rosbags."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)]) as reader:
        connections = [c for c in reader.connections if c.topic == "/chatter"]
        return [(t, bytes(raw)) for _, t, raw in reader.messages(connections=connections)]


__all__ = ["chatter_messages", "empty_bag", "empty_file", "lfs_pointer_bag", "lfs_pointer_file",
           "service_event_bag", "split_bag", "string_cdr", "truncated_bag", "wrong_serialization_bag"]
