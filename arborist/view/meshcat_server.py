"""meshcat's server, with its web side bound to one address (default 127.0.0.1).

meshcat's own `meshcat-server` listens on every interface while printing a 127.0.0.1 URL, so
anyone on the network could watch the cell. This runs the same server (meshcat's
ZMQWebSocketBridge) with the HTTP/WebSocket side on `--web-host` and the ZeroMQ side always on
loopback, dies with its parent (arborist.view.lifetime) and prints, like meshcat's:

    zmq_url=tcp://127.0.0.1:6000
    web_url=http://127.0.0.1:7000/static/

`python -m arborist.view.meshcat_server --web-host 0.0.0.0` shows the scene to the network.
"""

from __future__ import annotations

import argparse
import socket
import sys

from arborist.view.lifetime import PARENT_ARG, die_with_parent

LOOPBACK = "127.0.0.1"
WILDCARDS = ("0.0.0.0", "::", "")


def shown_host(web_host: str) -> str:
    """The host to print in the URL: the machine's name for a wildcard address."""
    if web_host in WILDCARDS:
        return socket.gethostname()
    return f"[{web_host}]" if ":" in web_host else web_host


def serve(web_host: str) -> int:
    """Start the bridge (ZeroMQ on loopback, web on web_host), print its URLs, serve for ever."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # meshcat's zmq.eventloop import
        from meshcat.servers import zmqserver

    class Bridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen

            def listen_on_host(port, **kwargs):
                return listen(port, address=web_host, **kwargs)

            app.listen = listen_on_host
            return app

        def wait_for_websockets(self):
            if self.websocket_pool:
                self.zmq_stream.send(b"ok")
            else:
                self.ioloop.call_later(0.1, self.wait_for_websockets)

    bridge = Bridge(host=LOOPBACK)
    bridge.web_url = f"http://{shown_host(web_host)}:{bridge.fileserver_port}/static/"
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    bridge.run()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point (`python -m arborist.view.meshcat_server`), started by MeshcatSink."""
    parser = argparse.ArgumentParser(description="meshcat server for arborist (internal)")
    parser.add_argument("--web-host", default=LOOPBACK)
    parser.add_argument(PARENT_ARG, type=int, default=None)
    args = parser.parse_args(argv)
    die_with_parent(args.parent_pid)
    return serve(args.web_host)


if __name__ == "__main__":
    sys.exit(main())
