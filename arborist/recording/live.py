"""Live plots: the run's recording channels served over the Foxglove WebSocket protocol.

    server = LiveServer(port=8765)      # binds 127.0.0.1; server.url is ws://127.0.0.1:8765
    run_mission(..., record=True, observers=[server])   # the run's recorder tees into it

The server is foxglove-sdk's: its WebSocket server runs in the SDK's own native threads, and
logging a message hands the bytes to it and returns (each client has a bounded queue; a slow
client loses its oldest messages, the run never waits). The messages are the very bytes the
recorder writes to the MCAP file, on the same topics and JSON schemas, so a Foxglove layout
made for a recording works live and the other way round (docs/recording.md).
"""

from __future__ import annotations

from typing import Any

from arborist.recording.channels import CHANNELS, ChannelSpec

DEFAULT_PORT = 8765
BATCH_S = 0.02
"""Robot time (s) between joint-state batches when live: 50 batches a second of robot time."""


class LiveServerError(RuntimeError):
    """The live-plot server could not start (e.g. the port is taken)."""


class LiveServer:
    """A Foxglove WebSocket server carrying the recording's channels; close() stops it.

    Passed among a run's observers, the run's RunRecorder sends it every message it records
    (`is_tee`); as an observer itself it does nothing per tick.
    """

    is_tee = True
    batch_s = BATCH_S

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", name: str = "arborist"):
        import foxglove

        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name=name, host=host, port=int(port), context=self._context
            )
        except Exception as error:  # the SDK raises its own error types (e.g. address in use)
            raise LiveServerError(f"cannot serve live plots on {host}:{port}: {error}") from None
        self.host = host
        self.port = int(self._server.port)
        self._channels: dict[str, Any] = {}
        for spec in CHANNELS:
            schema = foxglove.Schema(
                name=spec.schema_name, encoding="jsonschema", data=spec.schema_bytes()
            )
            channel = foxglove.Channel(
                spec.topic, schema=schema, message_encoding="json", context=self._context
            )
            self._channels[spec.topic] = channel.base
        self.sent = 0
        self._closed = False

    @property
    def url(self) -> str:
        """The WebSocket URL to open in Foxglove (Open connection -> Foxglove WebSocket)."""
        return f"ws://{self.host}:{self.port}"

    def log(self, spec: ChannelSpec, time_ns: int, data: bytes) -> None:
        """Hand one encoded message to the server (returns at once)."""
        if not self._closed:
            self._channels[spec.topic].log(data, time_ns)
            self.sent += 1

    def __call__(self, snapshot: Any) -> None:
        """A tick observer that does nothing: the recorder feeds the server."""

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if not self._closed:
            self._closed = True
            for channel in self._channels.values():
                channel.close()
            self._server.stop()
