"""Live plots: the run's recording channels served over the Foxglove WebSocket protocol.

    server = LiveServer(port=8765)      # binds 127.0.0.1; server.url is ws://127.0.0.1:8765
    run_mission(..., record=True, observers=[server])   # the run's recorder logs into it

The server is foxglove-sdk's: its WebSocket server runs in the SDK's own native threads, and
logging a message hands the bytes to it and returns (each client has a bounded queue; a slow
client loses its oldest messages, the run never waits). It shares its foxglove `Context` with
the run's recorder: one log call puts a message in the MCAP file and on the wire, the same
bytes on the same topics and schemas, so a Foxglove layout made for a recording works
live and the other way round (docs/recording.md).
"""

from __future__ import annotations

from typing import Any

DEFAULT_PORT = 8765
BATCH_S = 0.02
"""Robot time (s) between joint-state batches when live: 50 batches a second of robot time."""


class LiveServerError(RuntimeError):
    """The live-plot server could not start (e.g. the port is taken)."""


class LiveServer:
    """A Foxglove WebSocket server for the recording's channels; close() stops it.

    Passed among a run's observers (`is_live_plot`), the run's RunRecorder logs into its
    `context`; as an observer itself it does nothing per tick.
    """

    is_live_plot = True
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
        self._closed = False

    @property
    def context(self) -> Any:
        """The foxglove Context whose channels the server carries."""
        return self._context

    @property
    def url(self) -> str:
        """The WebSocket URL to open in Foxglove (Open connection -> Foxglove WebSocket)."""
        return f"ws://{self.host}:{self.port}"

    def __call__(self, snapshot: Any) -> None:
        """A tick observer that does nothing: the recorder feeds the server."""

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if not self._closed:
            self._closed = True
            self._server.stop()
