"""Read MCAP bags record by record, recovering what precedes a truncation.

A bag whose recorder was killed has no summary or footer; everything up to its last
complete chunk is still readable sequentially. :func:`read_messages` yields those
messages and :func:`bag_info` says whether the file was complete.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from lingp_mpc_ros.bag.errors import BagError

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class BagMessage:
    """One message of a bag: raw CDR ``data`` plus where and when it was logged."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    schema_text: str


@dataclass
class TopicInfo:
    type_name: str
    count: int = 0


@dataclass
class BagInfo:
    """Summary of a bag, built by reading it through (so it also works on truncated files)."""

    path: Path
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    message_count: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    complete: bool = False
    problem: str = ""
    #: Metadata records, name -> string map (a later record of a name wins).
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) * 1e-9


def _check_header(path: Path) -> None:
    if not path.exists():
        raise BagError(f"{path}: no such file")
    if path.is_dir():
        raise BagError(f"{path}: is a directory, expected an .mcap file")
    size = path.stat().st_size
    if size == 0:
        raise BagError(f"{path}: empty file (0 bytes), not an MCAP bag")
    with path.open("rb") as stream:
        head = stream.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise BagError(f"{path}: not an MCAP file (bad magic bytes {head[:8]!r})")


def _iter_records(path: Path, status: BagInfo) -> Iterator[object]:
    """Yield records; on a truncated or corrupt tail, stop and note it in ``status``."""
    with path.open("rb") as stream:
        reader = StreamReader(stream, validate_crcs=True)
        try:
            for record in reader.records:
                yield record
                if isinstance(record, Footer):
                    status.complete = True
        except (McapError, EOFError, struct.error, ValueError) as exc:
            status.problem = f"truncated or corrupt after {status.message_count} messages ({type(exc).__name__})"


def read_messages(path: str | os.PathLike, topics: Iterable[str] | None = None, info: BagInfo | None = None) -> Iterator[BagMessage]:
    """Yield the messages of a bag in file order (log-time order for our writers).

    Parameters
    ----------
    path
        The ``.mcap`` file.
    topics
        Only these topics (all if ``None``).
    info
        If given, filled in while reading (counts, times, completeness).
    """
    path = Path(path)
    _check_header(path)
    wanted = None if topics is None else set(topics)
    status = info if info is not None else BagInfo(path=path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in _iter_records(path, status):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Metadata):
            status.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Channel):
            channels[record.id] = record
            schema = schemas.get(record.schema_id)
            if record.topic not in status.topics and schema is not None:
                status.topics[record.topic] = TopicInfo(type_name=schema.name)
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise BagError(f"{path}: message on unknown channel id {record.channel_id}")
            schema = schemas[channel.schema_id]
            status.message_count += 1
            status.topics.setdefault(channel.topic, TopicInfo(type_name=schema.name)).count += 1
            status.start_ns = record.log_time if status.start_ns is None else min(status.start_ns, record.log_time)
            status.end_ns = record.log_time if status.end_ns is None else max(status.end_ns, record.log_time)
            if wanted is None or channel.topic in wanted:
                yield BagMessage(
                    topic=channel.topic,
                    type_name=schema.name,
                    log_time_ns=record.log_time,
                    publish_time_ns=record.publish_time,
                    data=record.data,
                    schema_text=schema.data.decode("utf-8"),
                )


def read_metadata(path: str | os.PathLike) -> dict[str, dict[str, str]]:
    """The bag's Metadata records, name -> string map (:attr:`BagInfo.metadata`)."""
    return bag_info(path).metadata


def bag_info(path: str | os.PathLike) -> BagInfo:
    """Read a bag through and summarize it; raises :class:`BagError` if it is not an MCAP file."""
    info = BagInfo(path=Path(path))
    for _ in read_messages(path, info=info):
        pass
    if not info.complete and not info.problem:
        info.problem = f"truncated: no footer after {info.message_count} messages"
    return info


def decode_messages(messages: Iterable[BagMessage]) -> Iterator[tuple[BagMessage, object]]:
    """Pair each message with its decoded form (attribute access by field name), no rclpy."""
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    decoders: dict[str, object] = {}
    for message in messages:
        decoder = decoders.get(message.type_name)
        if decoder is None:
            # The factory caches decoders by schema id: every type needs an id of its own.
            schema = Schema(id=len(decoders) + 1, name=message.type_name, encoding="ros2msg",
                            data=message.schema_text.encode())
            decoder = factory.decoder_for("cdr", schema)
            decoders[message.type_name] = decoder
        yield message, decoder(message.data)
