"""Write MCAP bags in the ROS 2 profile (``ros2msg`` schemas, ``cdr`` messages, zstd chunks)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Mapping

from mcap.writer import CompressionType, Writer

from lingp_mpc_ros.bag.errors import BagError
from lingp_mpc_ros.bag.msgdefs import message_definition

#: Chunk size in bytes before a chunk is closed on its own; recorders also close the
#: open chunk on a timer (``flush``) so that a killed process loses at most one period.
DEFAULT_CHUNK_SIZE_BYTES = 1024 * 1024


class BagWriter:
    """An MCAP writer for ROS 2 messages; a context manager whose :meth:`close` is idempotent.

    Parameters
    ----------
    path
        Output file; its directory is created if needed.
    chunk_size_bytes
        Uncompressed size at which a chunk is compressed and written.

    Examples
    --------
    >>> with BagWriter("run.mcap") as bag:                       # doctest: +SKIP
    ...     bag.write("/cf1/cmd_motors", "lingp_mpc_msgs/msg/MotorCommand", cdr_bytes, t_ns)
    """

    def __init__(self, path: str | os.PathLike, chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = self.path.open("wb")
        self._writer = Writer(self._stream, chunk_size=chunk_size_bytes, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="lingp_mpc_ros")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._encoders: dict[str, Callable[[Any], bytes]] = {}
        self.message_count = 0
        self.closed = False

    def add_channel(self, topic: str, type_name: str, metadata: Mapping[str, str] | None = None) -> int:
        """Register ``topic`` with message type ``pkg/msg/Name``; returns the channel id.

        Registering the same topic again with the same type returns the existing id.
        """
        if topic in self._channels:
            channel_id, known_type = self._channels[topic]
            if known_type != type_name:
                raise BagError(f"topic {topic}: already registered with type {known_type}, got {type_name}")
            return channel_id
        if type_name not in self._schemas:
            text = message_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=text.encode("utf-8")
            )
        channel_id = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[type_name],
            metadata=dict(metadata or {}),
        )
        self._channels[topic] = (channel_id, type_name)
        return channel_id

    def add_metadata(self, name: str, values: Mapping[str, str]) -> None:
        """A named string -> string map stored in the file (an MCAP Metadata record), e.g. the
        vehicle type of every drone (``"vehicles"``); read back with
        :func:`~lingp_mpc_ros.bag.reader.read_metadata`."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})

    def write(self, topic: str, type_name: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message; registers the channel on first use."""
        if self.closed:
            raise BagError(f"{self.path}: write after close")
        channel_id = self.add_channel(topic, type_name)
        self._writer.add_message(
            channel_id=channel_id,
            log_time=int(log_time_ns),
            publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns),
            data=data,
        )
        self.message_count += 1

    def write_object(self, topic: str, type_name: str, message: Any, log_time_ns: int) -> None:
        """Serialize a message given as nested dicts/objects (no rclpy) and append it.

        Field names are those of the ``.msg`` definition; missing fields take their
        defaults. Used by the in-process experiments so their logs match the ROS graph's.
        """
        encoder = self._encoders.get(type_name)
        if encoder is None:
            # mcap_ros2 builds CDR encoders from the schema text; it has no public factory.
            from mcap_ros2._dynamic import serialize_dynamic

            encoder = serialize_dynamic(type_name, message_definition(type_name))[type_name]
            self._encoders[type_name] = encoder
        self.write(topic, type_name, encoder(message), log_time_ns)

    def flush(self) -> None:
        """Close the open chunk and hand every byte to the OS (survives a killed process)."""
        if not self.closed:
            self._writer.flush()

    def close(self) -> None:
        """Write the summary and close the file; safe to call more than once."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
        finally:
            self._stream.close()

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
