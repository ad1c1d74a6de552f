"""Reading the rig's rosbag2 bags with ``rosbags`` (no ROS), salvaging what a damaged bag holds.

The recorder writes a bag as complete MCAP split files plus a ``metadata.yaml`` listing them
(docs/interfaces.md). A bag can still be damaged afterwards: a split truncated or emptied on a
full disk, a file deleted, a copy cut short. rosbags refuses such a bag as a whole; :func:`open_bag`
then reads every intact split on its own, names the damaged ones with the recording time they
covered (from ``metadata.yaml``), and goes on with the rest.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from rosbags.interfaces import Connection, ConnectionExtRosbag2
from rosbags.rosbag2 import Reader

__all__ = ["BagError", "DamagedFile", "RigBag", "TopicInfo", "open_bag"]


def _qos_parsed_once() -> None:
    """Make rosbags' MCAP reader parse each channel's recorded QoS once per distinct text.

    rosbags parses the ``offered_qos_profiles`` YAML of every channel of every split file when
    it opens a bag, with ruamel.yaml's pure-Python loader: 10-15 ms of CPU each here, 2-3 s for
    a 4 s scenario's bag of 20 one-second splits, opened twice by its report (the analysis, the
    recording; docs/performance.md, "Scenario catalogue"). The texts are the same in every split
    (one recorder, one set of QoS per topic), and the parsed ``Qos`` are immutable named tuples:
    so the parse is cached by the text's bytes. The values are rosbags' own (its parse, called
    once per text).
    """
    from rosbags.rosbag2 import storage_mcap

    parse = storage_mcap.get_qos
    if getattr(parse, "cached_by_seal_rig", False):
        return

    @functools.lru_cache(maxsize=512)
    def parsed(metadata: bytes) -> tuple[Any, ...]:
        return tuple(parse(metadata))

    def get_qos(metadata: bytes) -> list[Any]:
        return list(parsed(bytes(metadata)))

    get_qos.cached_by_seal_rig = True  # type: ignore[attr-defined]
    storage_mcap.get_qos = get_qos


_qos_parsed_once()


class BagError(ValueError):
    """A bag that cannot be read at all (names the bag and what is wrong)."""


@dataclass(frozen=True)
class DamagedFile:
    """A split file of the bag that could not be read."""

    name: str
    reason: str
    #: recording time the file covered according to metadata.yaml: start (s after the bag's
    #: start) and duration (s); None where metadata.yaml does not list the file
    start_s: float | None
    duration_s: float | None

    def describe(self) -> str:
        """``bag_3.mcap (1.00 s from 12.50 s): <reason>``: what was lost and why."""
        span = (
            f" ({self.duration_s:.2f} s of recording from {self.start_s:.2f} s)"
            if self.start_s is not None and self.duration_s is not None
            else ""
        )
        return f"{self.name}{span}: {self.reason}"


@dataclass
class TopicInfo:
    """A topic of the bag: type, messages in the readable files, recorded QoS, definition."""

    msgtype: str
    count: int = 0
    qos: list[Any] = field(default_factory=list)
    msgdef: str = ""
    digest: str = ""


class RigBag:
    """An open bag: its topics and messages over every readable split, in recording order."""

    def __init__(
        self,
        path: Path,
        readers: list[Reader],
        damaged: list[DamagedFile],
        storage: str,
        version: int,
    ) -> None:
        self.path = path
        self._readers = readers
        self.damaged = damaged
        self.storage = storage
        self.version = version
        self.topics: dict[str, TopicInfo] = {}
        for reader in readers:
            for c in reader.connections:
                info = self.topics.setdefault(c.topic, TopicInfo(c.msgtype))
                info.count += c.msgcount
                if not info.qos and isinstance(c.ext, ConnectionExtRosbag2):
                    info.qos = list(c.ext.offered_qos_profiles)
                info.msgdef = info.msgdef or c.msgdef.data
                info.digest = info.digest or c.digest

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start: int | None = None,
        stop: int | None = None,
    ) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, message type, timestamp ns, serialized message) of ``topics`` (default all).

        ``start``, ``stop``: only messages with start <= timestamp < stop (ns); the storage
        reads only the chunks that hold such messages.
        """
        wanted = None if topics is None else set(topics)
        for reader in self._readers:
            conns: list[Connection] = [
                c for c in reader.connections if wanted is None or c.topic in wanted
            ]
            if not conns:
                continue
            for conn, ts, raw in reader.messages(connections=conns, start=start, stop=stop):
                yield conn.topic, conn.msgtype, ts, bytes(raw)

    @property
    def end_time_ns(self) -> int:
        """Timestamp (ns) just after the last message of the readable splits."""
        return max(int(r.end_time) for r in self._readers)

    def damage_report(self) -> str:
        """One line per damaged split ('' for an intact bag)."""
        return "; ".join(d.describe() for d in self.damaged)

    def close(self) -> None:
        """Close every split."""
        for reader in self._readers:
            reader.close()
        self._readers = []

    def __enter__(self) -> RigBag:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _metadata(path: Path) -> dict[str, Any]:
    meta = path / "metadata.yaml"
    if not path.is_dir():
        raise BagError(f"'{path}' is not a bag folder")
    if not meta.is_file():
        raise BagError(f"'{path}' is not a rosbag2 bag folder (no metadata.yaml)")
    try:
        doc = yaml.safe_load(meta.read_text())
        info = doc["rosbag2_bagfile_information"]
        if not isinstance(info, dict):
            raise TypeError("rosbag2_bagfile_information is not a mapping")
        return info
    except (yaml.YAMLError, KeyError, TypeError, UnicodeDecodeError) as exc:
        raise BagError(f"'{meta}' is not a rosbag2 metadata file: {exc}") from None


def open_bag(path: str | Path) -> RigBag:
    """Open a bag folder; a damaged bag is salvaged split by split (see :attr:`RigBag.damaged`).

    Raises :class:`BagError` when nothing can be read (no bag, no intact split).
    """
    path = Path(path)
    info = _metadata(path)
    storage = str(info.get("storage_identifier", ""))
    version = int(info.get("version", 0))
    whole = Reader(path)
    try:
        whole.open()
    except Exception:  # rosbags raises several kinds for a damaged split
        pass
    else:
        return RigBag(path, [whole], [], storage, version)
    # salvage: every split on its own
    listed = {str(f.get("path")): f for f in info.get("files", []) if isinstance(f, dict)}
    try:
        bag_start = float(info["starting_time"]["nanoseconds_since_epoch"]) * 1e-9
    except (KeyError, TypeError, ValueError):
        bag_start = 0.0
    names = [str(n) for n in info.get("relative_file_paths", [])] or sorted(listed)
    readers: list[Reader] = []
    damaged: list[DamagedFile] = []
    for name in names:
        meta = listed.get(name, {})
        start: float | None
        duration: float | None
        try:
            start = float(meta["starting_time"]["nanoseconds_since_epoch"]) * 1e-9 - bag_start
            duration = float(meta["duration"]["nanoseconds"]) * 1e-9
        except (KeyError, TypeError, ValueError):
            start = duration = None
        file = path / name
        if not file.is_file():
            damaged.append(DamagedFile(name, "missing", start, duration))
            continue
        reader = Reader(file)
        try:
            reader.open()
        except Exception as exc:  # rosbags raises several kinds for a damaged file
            damaged.append(DamagedFile(name, str(exc) or type(exc).__name__, start, duration))
            continue
        readers.append(reader)
    if not readers:
        report = "; ".join(d.describe() for d in damaged) or "it lists no split files"
        raise BagError(f"no split of the bag '{path}' can be read: {report}")
    return RigBag(path, readers, damaged, storage, version)
