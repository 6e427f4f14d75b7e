"""One episode's MCAP file, written as the episode happens.

Why a ``.partial`` name until the end: MCAP's summary and footer are written when the file is
finished; a file of a killed run has none. The messages are written in zstd chunks of at most
``chunk_size`` bytes as they come, and :meth:`EpisodeFile.close` finishes the file, syncs it
and renames it to its final name, so every ``*.mcap`` in ``episodes/`` is complete and a run
killed mid-garment leaves only that garment's ``*.mcap.partial`` (readable up to its last
whole chunk by a streaming reader).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from mcap.writer import CompressionType, Writer

from skeleton.errors import InputError
from trees.episodes.topics import Topic, ros_type, schema_text

#: The QoS a latched topic was offered with, as ``ros2 bag`` records it (transient local,
#: reliable, keep last 1), so that ``ros2 bag play`` latches it again.
_LATCHED_QOS = (
    "- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n"
    "  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n"
    "  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
    "  avoid_ros_namespace_conventions: false\n"
)


class EpisodeFile:
    """Writes messages (already CDR-serialized) to ``path`` (see the module docstring)."""

    def __init__(self, path: Path, *, chunk_size: int = 512 * 1024) -> None:
        self.path = path
        self.partial = path.with_name(path.name + ".partial")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.partial, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise InputError(f"cannot write the episode file {path}: {exc.strerror}") from None
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="foldtree")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence = 0
        self.messages = 0
        self.first_ns: int | None = None
        self.last_ns = 0

    def _channel(self, topic: Topic) -> int:
        channel = self._channels.get(topic.name)
        if channel is None:
            schema = self._schemas.get(topic.type)
            if schema is None:
                schema = self._writer.register_schema(
                    ros_type(topic.type), "ros2msg", schema_text(topic.type).encode()
                )
                self._schemas[topic.type] = schema
            metadata = {"offered_qos_profiles": _LATCHED_QOS} if topic.latched else {}
            channel = self._writer.register_channel(topic.name, "cdr", schema, metadata)
            self._channels[topic.name] = channel
        return channel

    def write(self, topic: Topic, log_time_ns: int, payload: bytes) -> None:
        """One message; ``log_time_ns`` [ns on the run's clock] must not decrease."""
        self._sequence += 1
        self._writer.add_message(
            self._channel(topic),
            log_time=log_time_ns,
            data=payload,
            publish_time=log_time_ns,
            sequence=self._sequence,
        )
        self.messages += 1
        if self.first_ns is None:
            self.first_ns = log_time_ns
        self.last_ns = log_time_ns

    def close(self, metadata: Mapping[str, str]) -> int:
        """Finish, sync and rename the file; returns its size [bytes]."""
        self._writer.add_metadata("foldtree_episode", dict(metadata))
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.replace(self.partial, self.path)
        return self.path.stat().st_size
