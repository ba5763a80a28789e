"""What is actually wrong with a bag that rosbags cannot open: a Git LFS pointer, an empty file, a split bag whose
``metadata.yaml`` was lost, a truncated recording, a serialisation format other than CDR, or service-event
channels.

:func:`diagnose` looks at the files themselves (the first and last bytes of each data file, ``metadata.yaml``'s
topics, the MCAP channels) and returns a :class:`~lad.core.errors.BagError` whose message names the problem and
the fix; only a truncated or unindexed MCAP recording is sent to ``lad bag repair``. :func:`bag_files` lists a
bag's data files in the order rosbag2 splits them (``name_0.mcap``, ``name_1.mcap``, ..., ``name_10.mcap``).
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

import yaml

from lad.core.errors import BagError
from lad.data.mcap_reader import MAGIC, McapContent, scan_mcap

LFS_PREFIX = b"version https://git-lfs.github.com/spec/"
_SERVICE_EVENT_TYPE = re.compile(r"^[^/]+/srv/[^/]+_Event$")


def _natural_key(path: Path) -> list:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def bag_files(path: str | Path) -> list[Path]:
    """The data files of a bag: the file itself, or a directory's ``.mcap``/``.db3`` files in split order."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        return []
    return sorted((p for p in path.iterdir() if p.suffix in (".mcap", ".db3") and p.is_file()), key=_natural_key)


def _head(path: Path, n: int = 64) -> bytes:
    with open(path, "rb") as handle:
        return handle.read(n)


def is_lfs_pointer(path: Path) -> bool:
    """Whether ``path`` is a Git LFS pointer text file (a checkout without ``git lfs pull``)."""
    try:
        return path.is_file() and _head(path, len(LFS_PREFIX)) == LFS_PREFIX
    except OSError:
        return False


def _scan(path: Path) -> McapContent | None:
    try:
        return scan_mcap(path.read_bytes())
    except (ValueError, struct.error, UnicodeDecodeError):
        return None


def _metadata_topics(directory: Path) -> list[dict]:
    try:
        info = yaml.safe_load((directory / "metadata.yaml").read_text(encoding="utf-8"))
        return [t["topic_metadata"] for t in info["rosbag2_bagfile_information"]["topics_with_message_count"]]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return []


def _service_events(topics: dict[str, str]) -> list[str]:
    return [f"{t} ({m})" for t, m in topics.items() if t.endswith("/_service_event") or _SERVICE_EVENT_TYPE.match(m)]


def diagnose(path: str | Path, reason: str = "") -> BagError:
    """The error that says what is wrong with the bag at ``path`` (``reason``: what the reader said)."""
    path = Path(path)
    files = bag_files(path)
    directory = path if path.is_dir() else path.parent
    for file in files:
        if is_lfs_pointer(file):
            return BagError(file, "is a Git LFS pointer, not the recording (the repository was cloned without its "
                            "LFS files)", "run `git lfs pull` in that repository, then read the bag again")
    for file in files:
        if file.stat().st_size == 0:
            return BagError(file, "is empty (0 bytes): nothing was ever written to it",
                            "record again, or give the bag's other files")
    topics_meta = _metadata_topics(directory) if path.is_dir() else []
    other = [f"{t.get('name')} ({t.get('serialization_format')!r})" for t in topics_meta
             if t.get("serialization_format", "cdr") != "cdr"]
    mcaps = [f for f in files if f.suffix == ".mcap"]
    shapes: dict[Path, McapContent | None] = {}
    for file in mcaps:
        if _head(file, len(MAGIC)) != MAGIC:
            return BagError(file, "is not an MCAP file (its first bytes are not the MCAP magic)",
                            "give a ROS 2 bag directory, a .mcap/.db3 file or a ROS 1 .bag file")
        shapes[file] = _scan(file)
    channels = {c.topic: (s.schemas[c.schema].name if c.schema in s.schemas else "?", c.encoding)
                for s in shapes.values() if s is not None for c in s.channels.values()}
    other += [f"{t} ({encoding!r})" for t, (_, encoding) in channels.items() if encoding not in ("cdr", "ros1")]
    if other:
        return BagError(path, f"uses a serialization format lad cannot read: {', '.join(dict.fromkeys(other))}",
                        "lad reads CDR (ROS 2) and ROS 1 messages; record with a CDR middleware (every standard "
                        "ROS 2 RMW) or convert the bag")
    events = _service_events({**{t.get("name", ""): t.get("type", "") for t in topics_meta},
                              **{t: schema for t, (schema, _) in channels.items()}})
    truncated = [f for f, s in shapes.items() if s is None or not s.complete]
    if truncated:
        first = truncated[0]
        return BagError(first, f"is truncated: it ends after {first.stat().st_size} bytes without the MCAP footer "
                        "(the recording was interrupted)",
                        f"run `lad bag repair {directory if path.is_dir() else path}` to recover its whole chunks")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        if mcaps:
            return BagError(path, f"has no metadata.yaml, but its {len(mcaps)} MCAP file(s) are complete (a bag "
                            "whose index was lost, e.g. split by size)",
                            f"run `lad bag repair {path}` to index all of them (or `ros2 bag reindex {path}`)")
        return BagError(path, "has no metadata.yaml and no .mcap file", "a ROS 2 bag directory has both")
    if events:
        return BagError(path, "has service-event channels whose types rosbags (lad's bag reader) cannot load: "
                        + ", ".join(events),
                        "lad reads topics only: drop the service events, e.g. `mcap filter --exclude-topic-regex "
                        "'.*/_service_event'`, or record without --services")
    return BagError(path, f"cannot be opened ({reason or 'unknown reason'})",
                    "the files are damaged; check them with `mcap doctor` (MCAP) or `ros2 bag info`")
