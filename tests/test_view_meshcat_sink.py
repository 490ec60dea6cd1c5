"""MeshcatSink's protocol against a stand-in meshcat server (a ZeroMQ REP socket, as meshcat's):
a frame's commands go out without waiting for each answer, end_frame() collects the answers in
order, at most MAX_IN_FLIGHT go unanswered, and a silent or refusing server is a ViewError."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import zmq

from arborist.view.backend import MAX_IN_FLIGHT, MeshcatSink, ViewError


class StandInServer:
    """Answers "url" with a URL and each scene command with "ok" (or `answer`), once `go` is
    set; records the commands' (type, path) in the order it read them."""

    def __init__(self, answer: bytes = b"ok"):
        self.context = zmq.Context.instance()
        self.socket = self.context.socket(zmq.REP)
        port = self.socket.bind_to_random_port("tcp://127.0.0.1")
        self.url = f"tcp://127.0.0.1:{port}"
        self.answer = answer
        self.go = threading.Event()
        self.go.set()
        self.commands: list[tuple[str, str]] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        poller = zmq.Poller()
        poller.register(self.socket, zmq.POLLIN)
        while not self.stop.is_set():
            if not poller.poll(20):
                continue
            frames = self.socket.recv_multipart()
            if frames[0] == b"url":
                self.socket.send(b"http://127.0.0.1:7000/static/")
                continue
            self.go.wait()
            self.commands.append((frames[0].decode(), frames[1].decode()))
            self.socket.send(self.answer)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.socket.close(linger=0)


@pytest.fixture
def server():
    stand_in = StandInServer()
    yield stand_in
    stand_in.close()


def test_a_frame_is_sent_without_waiting_and_end_frame_collects_every_answer(server):
    sink = MeshcatSink(server.url, timeout_ms=2000)
    try:
        server.go.clear()  # the server answers nothing yet
        for k in range(40):  # with one round trip per command, the second would time out
            sink.set_transform(f"/cell/object_{k}", np.eye(4))
        sink.delete("/cell/old")
        assert server.commands == []
        server.go.set()
        sink.end_frame()
        expected = [("set_transform", f"/cell/object_{k}") for k in range(40)]
        assert server.commands == [*expected, ("delete", "/cell/old")]  # in the order sent
        sink.end_frame()  # nothing outstanding: returns at once
    finally:
        sink.close()


def test_no_more_than_max_in_flight_commands_go_unanswered(server):
    sink = MeshcatSink(server.url, timeout_ms=2000)
    try:
        for k in range(MAX_IN_FLIGHT * 2 + 5):
            sink.set_property(f"/cell/card_{k}", "visible", True)
            assert sink._in_flight <= MAX_IN_FLIGHT
        sink.end_frame()
        assert len(server.commands) == MAX_IN_FLIGHT * 2 + 5
    finally:
        sink.close()


def test_a_server_that_stops_answering_is_a_view_error_naming_what_is_unanswered(server):
    sink = MeshcatSink(server.url, timeout_ms=300)
    try:
        server.go.clear()
        sink.set_transform("/cell/arm", np.eye(4))
        sink.set_transform("/cell/gripper", np.eye(4))
        with pytest.raises(ViewError, match=r"did not answer 2 command\(s\)"):
            sink.end_frame()
    finally:
        server.go.set()
        sink.close()


def test_a_refused_command_is_a_view_error_with_the_servers_answer():
    server = StandInServer(answer=b"error: expected 3 frames")
    sink = MeshcatSink(server.url, timeout_ms=2000)
    try:
        sink.delete("/cell")
        with pytest.raises(ViewError, match="refused a command: error: expected 3 frames"):
            sink.end_frame()
    finally:
        sink.close()
        server.close()


def test_the_meshcat_server_keeps_only_the_newest_value_of_each_property():
    """A tree card recoloured at every status change: the server (arborist's, started by the
    sink) keeps one colour per card for a browser that connects later, not every colour."""
    sink = MeshcatSink(timeout_ms=5000)
    try:
        empty = sink._window.get_scene().count("handle_command_bytearray")  # the page's own
        sink.set_object("/cell/card", _box())
        for k in range(300):
            sink.set_property("/cell/card", "color", [k / 300, 0.5, 0.5, 1.0])
        sink.set_property("/cell/card", "visible", True)
        sink.end_frame()
        scene = sink._window.get_scene()  # what a browser connecting now would be sent
        assert scene.count("handle_command_bytearray") == empty + 3  # box, a colour, visible
    finally:
        sink.close()


def _box():
    import meshcat.geometry as g

    return g.Mesh(g.Box([0.1, 0.1, 0.1]))
