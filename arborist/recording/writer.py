"""The MCAP file of a run, written chunk by chunk so a killed run leaves a readable file.

`McapLog` registers every channel of arborist.recording.channels in a foxglove-sdk `Context`
and hands each message (already encoded: JSON, or CDR for joint states) to it: the SDK's
native MCAP writer puts it in the file, and a live-plot server sharing that context
(arborist.recording.live) sends it to its clients, from the same call. Logging is thread-safe
and costs about a microsecond (the Python `mcap` writer took three to eight per message, which
alone cost the sort run ~10 %).
Chunks close every CHUNK_BYTES of messages, compressed with LZ4 (cheaper than zstd at this
size), and each goes to the file as it closes (the SDK keeps no buffer beyond the chunk in
progress: checked by a SIGKILL test), so a killed run loses at most that chunk; the file then
lacks its summary, and arborist.recording.reader reads it up to its last whole chunk. The
`mcap` library reads it.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from arborist.recording.channels import CHANNELS, FORMAT, ChannelSpec

NS_PER_S = 1_000_000_000
CHUNK_BYTES = 32 * 1024
"""Uncompressed bytes per chunk (about 0.45 s of a sim run): what a SIGKILL may lose at most.
Smaller chunks cost more per message (each chunk is compressed and indexed on its own)."""


def time_ns(time_s: float) -> int:
    """Robot time (s) as MCAP log time (ns, >= 0)."""
    return max(0, round(time_s * NS_PER_S))


class McapLog:
    """One MCAP file with the run channels; add() messages, close() once.

    context: a foxglove-sdk Context to log into (a live server's, so it receives every
    message too); by default one of its own. `counts` counts the messages per topic.
    """

    def __init__(self, path: str | Path, *, context: Any = None):
        import foxglove
        from foxglove.mcap import MCAPCompression, MCAPWriteOptions

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.context = context if context is not None else foxglove.Context()
        options = MCAPWriteOptions(
            compression=MCAPCompression.Lz4,
            compression_threads=0,  # compress on the logging thread: no thread of its own
            chunk_size=CHUNK_BYTES,
        )
        self._writer = foxglove.open_mcap(
            str(self.path), allow_overwrite=True, context=self.context, writer_options=options
        )
        self._channels: dict[str, Any] = {}
        self._registered: list[Any] = []
        for spec in CHANNELS:
            encoding, data = spec.mcap_schema()
            schema = foxglove.Schema(name=spec.schema_name, encoding=encoding, data=data)
            channel = foxglove.Channel(
                spec.topic,
                schema=schema,
                message_encoding=spec.encoding,
                context=self.context,
                metadata={"format": FORMAT},
            )
            self._registered.append(channel)
            self._channels[spec.topic] = channel.base
        self._lock = threading.Lock()
        self.counts: dict[str, int] = dict.fromkeys(self._channels, 0)
        self.closed = False
        self.failure = ""
        """Why writing stopped early ('' while it works): the file holds what came before."""

    def add(self, spec: ChannelSpec, time_ns: int, data: bytes) -> None:
        """Log one encoded message on a channel at a log time (ns)."""
        if self.closed:
            return
        try:
            self._channels[spec.topic].log(data, time_ns)
        except Exception as error:  # a full disk, a lost file system: stop, never raise
            self._fail(error, time_ns)
            return
        self.counts[spec.topic] += 1

    def add_many(self, spec: ChannelSpec, messages: list[tuple[int, bytes]]) -> None:
        """Log (time_ns, data) messages on one channel, in order."""
        if self.closed:
            return
        log = self._channels[spec.topic].log
        for done, (stamp, data) in enumerate(messages):
            try:
                log(data, stamp)
            except Exception as error:
                self.counts[spec.topic] += done
                self._fail(error, stamp)
                return
        self.counts[spec.topic] += len(messages)

    def _fail(self, error: Exception, time_ns: int) -> None:
        """Stop writing after a failed write; the failure says when and why."""
        self.failure = (
            f"writing {self.path} failed at {time_ns / NS_PER_S:.3f} s of robot time "
            f"({type(error).__name__}: {error}); what came after is not recorded"
        )
        try:
            self.close()
        except Exception:  # the same disk: the file ends at its last whole chunk
            pass

    def close(self) -> None:
        """Write the last chunk, the indexes and the summary; close the file (idempotent)."""
        with self._lock:
            if self.closed:
                return
            self.closed = True
        try:
            self._writer.close()
        except Exception as error:
            if not self.failure:
                self.failure = (
                    f"finishing {self.path} failed ({type(error).__name__}: {error}); it "
                    "reads up to its last whole chunk"
                )
        finally:
            for channel in self._registered:
                channel.close()
            _forget(self._registered)


def _forget(channels: list[Any]) -> None:
    """Drop closed channels from foxglove's module-level registry, which keeps every channel
    ever made (a campaign worker records many runs in one process)."""
    from foxglove import channel as module

    registry = getattr(module, "_channels_by_id", None)
    if isinstance(registry, dict):
        for channel in channels:
            registry.pop(channel.id(), None)
