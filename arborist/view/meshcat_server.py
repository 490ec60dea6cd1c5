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
from pathlib import Path
from typing import Any

from arborist.view.lifetime import PARENT_ARG, die_with_parent

LOOPBACK = "127.0.0.1"
WILDCARDS = ("0.0.0.0", "::", "")


def shown_host(web_host: str) -> str:
    """The host to print in the URL: the machine's name for a wildcard address."""
    if web_host in WILDCARDS:
        return socket.gethostname()
    return f"[{web_host}]" if ":" in web_host else web_host


READY_PATH = "/arborist_ready"
"""Set last when the scene is built (arborist.view.scene): the server replays its scene tree to a
new browser in the order paths were first made, so this comes after every other path."""

#: meshcat's page, with its scene hidden until READY_PATH arrives (the whole scene drawn before):
#: no default grid, camera or empty panel is painted first. It shows after 5 s anyway.
_REVEAL = """
<style>#meshcat-pane { visibility: hidden; }</style>
<script>
(function () {
    var pane = document.getElementById("meshcat-pane");
    function show() { pane.style.visibility = "visible"; }
    var handle = viewer.handle_command.bind(viewer);
    viewer.handle_command = function (cmd) {
        handle(cmd);
        if (cmd.path === "READY_PATH") { show(); }
    };
    setTimeout(show, 5000);
})();
</script>
""".replace("READY_PATH", READY_PATH)


def first_paint_page(index: Path) -> str:
    """meshcat's viewer page (`index`), changed to show the scene only once it is drawn: the
    reveal script goes between the viewer's creation and its `connect()` (another meshcat's
    page without that shape is served as it is)."""
    html = index.read_text(encoding="utf-8")
    connect = html.find("viewer.connect();")
    start = html.rfind("try {", 0, connect)
    if connect < 0 or start < 0:
        return html
    return html[:start] + "</script>" + _REVEAL + "<script>\n" + html[start:]


def _path_of(frame: bytes) -> list[str]:
    return [part for part in frame.decode("utf-8", "replace").split("/") if part]


def forget_property(node: Any, command: bytes) -> None:
    """Drop the node's earlier values of the property this set_property command sets.

    meshcat's server appends every set_property to the node and replays them all to a browser
    that connects: a tree card recoloured at each status change grew the server's memory for as
    long as the run lasted. Only the newest value of each property is kept (the browser shows
    nothing else).
    """
    key = _property_of(command)
    if key is not None:
        node.properties = [p for p in node.properties if _property_of(p) != key]


def _property_of(command: bytes) -> Any:
    """The property a set_property command sets, or None if it cannot be read as one."""
    import umsgpack  # meshcat's packer (u-msgpack-python); the server process has it loaded

    try:
        decoded = umsgpack.unpackb(command)
    except Exception:  # not meshcat's: left for meshcat's server to keep or refuse
        return None
    return decoded.get("property") if isinstance(decoded, dict) else None


def serve(web_host: str) -> int:
    """Start the bridge (ZeroMQ on loopback, web on web_host), print its URLs, serve for ever."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # meshcat's zmq.eventloop import
        from meshcat.servers import zmqserver

    import tornado.web

    page = first_paint_page(Path(zmqserver.VIEWER_ROOT) / zmqserver.VIEWER_HTML)

    class Index(tornado.web.RequestHandler):
        def get(self):
            self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
            self.write(page)

    class Bridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            app.wildcard_router.rules.insert(0, tornado.web.url(r"/static/", Index))
            listen = app.listen

            def listen_on_host(port, **kwargs):
                return listen(port, address=web_host, **kwargs)

            app.listen = listen_on_host
            return app

        def handle_zmq(self, frames):
            if len(frames) == 3 and frames[0] == b"set_property":
                forget_property(zmqserver.find_node(self.tree, _path_of(frames[1])), frames[2])
            super().handle_zmq(frames)

        def wait_for_websockets(self):
            # meshcat sends on the bare socket, which can leave the next request unseen by the
            # stream (an edge-triggered ZeroMQ event consumed): the client then times out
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
