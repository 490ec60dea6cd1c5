"""The MCAP file of a run, written chunk by chunk so a killed run leaves a readable file.

`McapLog` registers every channel of arborist.recording.channels up front and adds messages
(already-encoded JSON) under one lock, so the telemetry hook's thread and the run's thread may
both write. `end_chunk()` closes the chunk in progress and hands it to the operating system:
the recorder calls it every `chunk_s` of robot time, so a SIGKILL loses at most that much (the
file then lacks its summary; arborist.recording.reader reads it up to its last whole chunk).
`tee` (e.g. the Foxglove live server) receives every message too, as it is added.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Protocol

from arborist.recording.channels import CHANNELS, FORMAT, ChannelSpec

NS_PER_S = 1_000_000_000


class Tee(Protocol):
    """A second destination of every message (the live server)."""

    def log(self, spec: ChannelSpec, time_ns: int, data: bytes) -> None: ...

    def close(self) -> None: ...


def time_ns(time_s: float) -> int:
    """Robot time (s) as MCAP log time (ns, >= 0)."""
    return max(0, round(time_s * NS_PER_S))


class McapLog:
    """One MCAP file with the run channels; add() messages, end_chunk() often, close() once."""

    def __init__(self, path: str | Path, *, tee: Tee | None = None):
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tee = tee
        self._file = self.path.open("wb")
        # chunk_size is a ceiling only: end_chunk() closes chunks by robot time well before it.
        self._writer = Writer(self._file, chunk_size=4 << 20, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"{FORMAT} (mcap python)")
        self._ids: dict[str, int] = {}
        for spec in CHANNELS:
            schema_id = self._writer.register_schema(
                spec.schema_name, "jsonschema", spec.schema_bytes()
            )
            self._ids[spec.topic] = self._writer.register_channel(spec.topic, "json", schema_id)
        self._lock = threading.Lock()
        self.counts: dict[str, int] = dict.fromkeys(self._ids, 0)
        self.closed = False
        self._writer.flush()  # schemas and channels reach the disk before any message

    def add(self, spec: ChannelSpec, time_ns: int, data: bytes) -> None:
        """Add one encoded message on a channel at a log time (ns)."""
        with self._lock:
            if self.closed:
                return
            self._writer.add_message(self._ids[spec.topic], time_ns, data, time_ns)
            self.counts[spec.topic] += 1
        if self.tee is not None:
            self.tee.log(spec, time_ns, data)

    def add_many(self, spec: ChannelSpec, messages: list[tuple[int, bytes]]) -> None:
        """Add (time_ns, data) messages on one channel, in order."""
        with self._lock:
            if self.closed:
                return
            channel = self._ids[spec.topic]
            add = self._writer.add_message
            for stamp, data in messages:
                add(channel, stamp, data, stamp)
            self.counts[spec.topic] += len(messages)
        if self.tee is not None:
            for stamp, data in messages:
                self.tee.log(spec, stamp, data)

    def end_chunk(self) -> None:
        """Close the chunk in progress and push it to the operating system."""
        with self._lock:
            if not self.closed:
                self._writer.flush()

    def close(self) -> None:
        """Write the indexes and summary and close the file (idempotent)."""
        with self._lock:
            if self.closed:
                return
            self.closed = True
            try:
                self._writer.finish()
            finally:
                self._file.close()
        if self.tee is not None:
            self.tee.close()
