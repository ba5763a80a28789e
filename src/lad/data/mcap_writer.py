"""A minimal rosbag2 MCAP writer that takes messages in blocks: the storage layer of :mod:`lad.data.bag_writer`.

It writes the same records as rosbags' MCAP storage (header; schemas and channels in the first chunk; message
records in uncompressed chunks, each followed by its message indexes; then the summary: metadata, schemas,
channels, chunk indexes, statistics, summary offsets, footer) and the same ``metadata.yaml``, so rosbags'
readers (and ``ros2 bag``) read its bags like rosbags' own. What differs is the cost: a block of ``n`` messages
arrives as one ``bytes`` object with their sizes, and the record framing, the message index and the statistics
are computed with numpy — no Python call per message — and ``metadata.yaml`` is dumped with PyYAML's C dumper.

Example:
    >>> with McapBagWriter(path) as bag:  # doctest: +SKIP
    ...     cid = bag.add_connection("/cmd_vel", "geometry_msgs/msg/Twist", msgdef, rihs01)
    ...     bag.write_block(np.full(n, cid), stamps, payloads, sizes)
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import yaml

from lad import __version__

MAGIC = b"\x89MCAP\x30\r\n"
MESSAGE_HEADER = 31  # [bytes] opcode, record length, channel id, sequence, log time, publish time
_MESSAGE_HEADER = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                            ("log_time", "<u8"), ("publish_time", "<u8")])
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _u16(v: int) -> bytes:
    return int(v).to_bytes(2, "little")


def _u32(v: int) -> bytes:
    return int(v).to_bytes(4, "little")


def _u64(v: int) -> bytes:
    return int(v).to_bytes(8, "little")


def _string(text: str) -> bytes:
    data = text.encode()
    return _u32(len(data)) + data


def _record(op: int, body: bytes) -> bytes:
    return bytes((op,)) + _u64(len(body)) + body


def dump_yaml(data) -> str:
    """YAML as rosbags writes it (block style, sorted keys)."""
    return yaml.dump(data, Dumper=_Dumper, default_flow_style=False, sort_keys=True, allow_unicode=True, width=2**16)


class McapBagWriter:
    """One rosbag2 bag directory with a single MCAP file, written in blocks of messages.

    Args:
        path: the bag directory (created; it must not exist).
        version: rosbag2 metadata version (8 or 9).
    """

    def __init__(self, path: str | Path, *, version: int = 9):
        self.path = Path(path)
        self.version = int(version)
        self.path.mkdir(parents=True, exist_ok=False)
        self.mcap_path = self.path / f"{self.path.name}.mcap"
        self._file = self.mcap_path.open("xb")
        self._file.write(MAGIC + _record(0x01, _string("ros2") + _string(f"lad-{__version__}")))
        self._schemas: list[bytes] = []  # schema records
        self._schema_ids: dict[str, int] = {}
        self._channels: list[bytes] = []  # channel records
        self.topics: list[dict] = []  # per channel: name, type, qos (metadata.yaml)
        self.counts = np.zeros(0, dtype=np.int64)  # (channels,) messages per channel
        self._chunk = io.BytesIO()
        self._chunk_index: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # channel, stamp, offset
        self._chunk_records: list[bytes] = []  # chunk index records, for the summary
        self.start = 2**63 - 1  # [ns]
        self.end = 0  # [ns]
        self.custom_data: dict[str, str] = {}

    # -- topics -----------------------------------------------------------------------------------------
    def add_connection(self, topic: str, msgtype: str, msgdef: str, rihs01: str,
                       qos: Sequence[Mapping] = (), *, encoding: str = "cdr", schema_encoding: str = "ros2msg") -> int:
        """Register ``topic`` of ``msgtype`` (``msgdef`` in ``schema_encoding``, messages in ``encoding``);
        returns its channel id."""
        if msgtype not in self._schema_ids:
            sid = len(self._schemas) + 1
            self._schema_ids[msgtype] = sid
            record = _record(0x03, _u16(sid) + _string(msgtype) + _string(schema_encoding) + _string(msgdef))
            self._schemas.append(record)
            self._chunk.write(record)
        cid = len(self._channels) + 1
        qos_text = dump_yaml(list(qos)).strip() if qos else ""
        if self.version < 9:
            qos_value: object = qos_text
        else:
            qos_value = list(qos)
        meta = _string("offered_qos_profiles") + _string(qos_text)
        record = _record(0x04, _u16(cid) + _u16(self._schema_ids[msgtype]) + _string(topic) + _string(encoding)
                         + _u32(len(meta)) + meta)
        self._channels.append(record)
        self._chunk.write(record)
        self.topics.append({"name": topic, "type": msgtype, "serialization_format": encoding,
                            "offered_qos_profiles": qos_value, "type_description_hash": rihs01})
        self.counts = np.append(self.counts, 0)
        return cid

    # -- messages ---------------------------------------------------------------------------------------
    def write_block(self, channels: np.ndarray, stamps: np.ndarray, payloads: bytes | memoryview,
                    sizes: np.ndarray) -> None:
        """Append ``n`` messages in this order: ``channels (n,)`` ids, ``stamps (n,)`` [ns] (log and publish
        time), ``payloads`` the CDR bytes back to back, ``sizes (n,)`` [bytes] of each."""
        channels = np.asarray(channels, dtype=np.uint16)
        stamps = np.asarray(stamps, dtype=np.uint64)
        sizes = np.asarray(sizes, dtype=np.int64)
        n = len(sizes)
        if n == 0:
            return
        headers = np.zeros(n, dtype=_MESSAGE_HEADER)
        headers["op"] = 0x05
        headers["length"] = sizes + (MESSAGE_HEADER - 9)
        headers["channel"] = channels
        headers["log_time"] = headers["publish_time"] = stamps
        # Interleave header i and payload i: one output buffer, header and payload slices by numpy indexing.
        record_sizes = sizes + MESSAGE_HEADER
        ends = np.cumsum(record_sizes)
        starts = ends - record_sizes
        out = np.empty(int(ends[-1]), dtype=np.uint8)
        header_bytes = headers.view(np.uint8).reshape(n, MESSAGE_HEADER)
        payload = np.frombuffer(payloads, dtype=np.uint8)
        if np.all(sizes == sizes[0]):
            rows = out.reshape(n, MESSAGE_HEADER + int(sizes[0]))
            rows[:, :MESSAGE_HEADER] = header_bytes
            rows[:, MESSAGE_HEADER:] = payload.reshape(n, -1)
        else:
            is_payload = np.ones(len(out), dtype=bool)
            is_payload[(starts[:, None] + np.arange(MESSAGE_HEADER)).ravel()] = False
            out[~is_payload] = header_bytes.ravel()
            out[is_payload] = payload
        base = self._chunk.tell()
        self._chunk.write(out.data)
        self._chunk_index.append((channels, stamps, (base + starts).astype(np.uint64)))
        self.counts += np.bincount(channels.astype(np.int64) - 1, minlength=len(self.counts))
        self.start = min(self.start, int(stamps.min()))
        self.end = max(self.end, int(stamps.max()))

    def write_rows(self, channels: np.ndarray, stamps: np.ndarray, payloads: np.ndarray, sizes: np.ndarray) -> None:
        """``n`` rows of ``m`` messages each, row after row: message ``j`` of every row goes to ``channels[j]``
        and has ``sizes[j]`` bytes; ``stamps (n,)`` [ns] stamps a whole row; ``payloads (n, sizes.sum())``
        uint8 holds each row's messages back to back. The fast path of :meth:`write_block` for ticks."""
        channels = np.asarray(channels, dtype=np.uint16)
        sizes = np.asarray(sizes, dtype=np.int64)
        stamps = np.asarray(stamps, dtype=np.uint64)
        n, m = len(stamps), len(sizes)
        if n == 0:
            return
        record_sizes = sizes + MESSAGE_HEADER
        row_size = int(record_sizes.sum())
        starts = np.cumsum(record_sizes) - record_sizes  # (m,) offsets of the records in a row
        payload_starts = np.cumsum(sizes) - sizes
        rows = np.empty((n, row_size), dtype=np.uint8)
        headers = np.zeros(n, dtype=_MESSAGE_HEADER)
        headers["op"] = 0x05
        headers["log_time"] = headers["publish_time"] = stamps
        for j in range(m):
            headers["length"] = sizes[j] + (MESSAGE_HEADER - 9)
            headers["channel"] = channels[j]
            at = int(starts[j])
            rows[:, at:at + MESSAGE_HEADER] = headers.view(np.uint8).reshape(n, MESSAGE_HEADER)
            rows[:, at + MESSAGE_HEADER:at + int(record_sizes[j])] = \
                payloads[:, int(payload_starts[j]):int(payload_starts[j] + sizes[j])]
        base = self._chunk.tell()
        self._chunk.write(rows.data)
        offsets = base + np.arange(n, dtype=np.int64)[:, None] * row_size + starts[None, :]  # (n, m)
        self._chunk_index.append((np.tile(channels, n), np.repeat(stamps, m), offsets.ravel().astype(np.uint64)))
        self.counts += n * np.bincount(channels.astype(np.int64) - 1, minlength=len(self.counts))
        self.start = min(self.start, int(stamps.min()))
        self.end = max(self.end, int(stamps.max()))

    def write(self, channel: int, stamp: int, data: bytes | memoryview) -> None:
        """One message."""
        self.write_block(np.array([channel]), np.array([stamp]), data, np.array([len(data)]))

    def close_chunk(self) -> None:
        """Write the pending chunk and its message indexes to the file, and push them to disk."""
        data = self._chunk.getbuffer()
        if not len(data):
            return
        if self._chunk_index:
            channels = np.concatenate([c for c, _, _ in self._chunk_index])
            stamps = np.concatenate([s for _, s, _ in self._chunk_index])
            offsets = np.concatenate([o for _, _, o in self._chunk_index])
            start, end = int(stamps.min()), int(stamps.max())
        else:
            channels = stamps = offsets = np.zeros(0, np.uint64)
            start, end = 2**63 - 1, 0
        body = _u64(start) + _u64(end) + _u64(len(data)) + _u32(0) + _string("") + _u64(len(data))
        chunk_start = self._file.tell()
        self._file.write(bytes((0x06,)) + _u64(len(body) + len(data)) + body)
        self._file.write(data)
        chunk_end = self._file.tell()
        index_offsets = []
        for cid in dict.fromkeys(channels.tolist()):  # channels in order of first message, as rosbags
            mine = channels == cid
            pairs = np.stack([stamps[mine], offsets[mine]], axis=1).astype("<u8")
            index_offsets.append((cid, self._file.tell()))
            self._file.write(_record(0x07, _u16(cid) + _u32(pairs.nbytes) + pairs.tobytes()))
        entries = b"".join(_u16(cid) + _u64(offset) for cid, offset in index_offsets)
        self._chunk_records.append(
            _u64(start) + _u64(end) + _u64(chunk_start) + _u64(chunk_end - chunk_start) + _u32(len(entries))
            + entries + _u64(self._file.tell() - chunk_end) + _string("") + _u64(len(data)) + _u64(len(data)))
        self._chunk = io.BytesIO()
        self._chunk_index = []
        self._file.flush()

    # -- closing ----------------------------------------------------------------------------------------
    def metadata(self) -> dict:
        """``rosbag2_bagfile_information`` as rosbags writes it."""
        count = int(self.counts.sum())
        start = self.start if count else 2**63 - 1
        duration = max(0, self.end - start) if count else 0
        return {
            "version": self.version, "storage_identifier": "mcap", "relative_file_paths": [self.mcap_path.name],
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [{"topic_metadata": topic, "message_count": int(n)}
                                          for topic, n in zip(self.topics, self.counts, strict=True)],
            "compression_format": "", "compression_mode": "",
            "files": [{"path": self.mcap_path.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": dict(self.custom_data) or None, "ros_distro": "rosbags",
        }

    def close(self) -> None:
        """Write the last chunk, the summary and ``metadata.yaml`` (atomically)."""
        self.close_chunk()
        info = self.metadata()
        f = self._file
        metadata_start = f.tell()
        serialized = _string("serialized_metadata") + _string(dump_yaml(info).strip())
        f.write(_record(0x0C, _string("rosbag2") + _u32(len(serialized)) + serialized))
        metadata_end = f.tell()
        f.write(_record(0x0F, _u32(0)))  # data end
        schema_start = f.tell()
        f.write(b"".join(self._schemas))
        channel_start = f.tell()
        f.write(b"".join(self._channels))
        chunk_start = f.tell()
        f.write(b"".join(_record(0x08, r) for r in self._chunk_records))
        metadata_index_start = f.tell()
        f.write(_record(0x0D, _u64(metadata_start) + _u64(metadata_end - metadata_start) + _string("rosbag2")))
        statistics_start = f.tell()
        stats = b"".join(_u16(cid) + _u64(n) for cid, n in enumerate(self.counts.tolist(), start=1))
        f.write(_record(0x0B, _u64(int(self.counts.sum())) + _u16(len(self._schemas)) + _u32(len(self._channels))
                        + _u32(0) + _u32(1) + _u32(len(self._chunk_records)) + _u64(self.start) + _u64(self.end)
                        + _u32(len(stats)) + stats))
        summary_start = f.tell()
        for op, begin, end in ((0x03, schema_start, channel_start), (0x04, channel_start, chunk_start),
                               (0x08, chunk_start, metadata_index_start)):
            if begin != end:
                f.write(_record(0x0E, bytes((op,)) + _u64(begin) + _u64(end - begin)))
        f.write(_record(0x0E, b"\x0d" + _u64(metadata_index_start) + _u64(statistics_start - metadata_index_start)))
        f.write(_record(0x0E, b"\x0b" + _u64(statistics_start) + _u64(summary_start - statistics_start)))
        f.write(_record(0x02, _u64(schema_start) + _u64(summary_start) + _u32(0)) + MAGIC)
        f.close()
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(dump_yaml({"rosbag2_bagfile_information": info}), encoding="utf-8")
        tmp.replace(self.path / "metadata.yaml")

    def abort(self) -> None:
        """Close the file as it is, without the summary or ``metadata.yaml`` (after a write failed, e.g. on a
        full disk): the chunks that reached the disk stay recoverable with ``lad bag repair``."""
        try:
            self._file.close()
        except OSError:
            pass

    def __enter__(self) -> McapBagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
