"""The live view listens on loopback unless told otherwise, and never outlives its run."""

from __future__ import annotations

import ipaddress
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_mission_support import ROOT

from arborist.robot import RobotDescription
from arborist.view import LiveView

pytestmark = pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads /proc (Linux)")


def _socket_inodes(pid: int) -> set[str]:
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return inodes


def _address(hex_address: str) -> str:
    raw = bytes.fromhex(hex_address)
    if len(raw) == 4:
        return str(ipaddress.IPv4Address(raw[::-1]))
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
    return str(ipaddress.IPv6Address(words))


def listening(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket process `pid` listens on."""
    inodes = _socket_inodes(pid)
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                address, port = fields[1].split(":")
                found.append((_address(address), int(port, 16)))
    return found


def children_of(pid: int) -> list[int]:
    """Every live descendant of pid (from /proc)."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        kids = [p for p, pp in parents.items() if pp == parent]
        found += kids
        frontier += kids
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_gone(pids: list[int], timeout_s: float = 10.0) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(alive(p) for p in pids):
        time.sleep(0.05)
    return [p for p in pids if alive(p)]


def other_address() -> str | None:
    """A non-loopback IPv4 address of this machine, if it has one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect(("192.0.2.1", 9))  # TEST-NET: nothing is sent
            address = probe.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") or address == "0.0.0.0" else address


def test_the_view_listens_on_loopback_only():
    with LiveView(RobotDescription.default()) as view:
        url = view.start()
        assert url.startswith("http://127.0.0.1:")
        servers = [p for p in children_of(os.getpid()) if b"meshcat_server" in _cmdline(p)]
        assert len(servers) == 1
        sockets = listening(servers[0])
        assert len(sockets) == 2, sockets  # the web side and ZeroMQ
        assert all(address == "127.0.0.1" for address, _ in sockets), sockets
        web_port = int(url.split(":")[2].split("/")[0])
        address = other_address()
        if address is not None:
            with pytest.raises(OSError), socket.create_connection((address, web_port), 2):
                pass
    assert wait_gone(servers) == []


def test_the_view_yields_the_cpu_to_the_run_once_started():
    """Started at the run's priority (fast on a busy machine), then every thread of the feeder
    and of its meshcat server runs at NICE, below the control loop."""
    from arborist.view.feeder import NICE

    mine = os.getpriority(os.PRIO_PROCESS, 0)
    with LiveView(RobotDescription.default()) as view:
        view.start()
        children = children_of(os.getpid())
        feeders = [p for p in children if b"arborist.view.feeder" in _cmdline(p)]
        servers = [p for p in children if b"meshcat_server" in _cmdline(p)]
        assert len(feeders) == 1 and len(servers) == 1
        for pid in feeders + servers:
            threads = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
            nice = {tid: os.getpriority(os.PRIO_PROCESS, tid) for tid in threads}
            assert all(n == max(NICE, mine) for n in nice.values()), (_cmdline(pid), nice)
        assert os.getpriority(os.PRIO_PROCESS, 0) == mine  # the run's own priority is unchanged


def test_view_host_opens_the_web_side_only(monkeypatch):
    monkeypatch.setenv("ARBORIST_VIEW_HOST", "0.0.0.0")
    with LiveView(RobotDescription.default()) as view:
        url = view.start()
        servers = [p for p in children_of(os.getpid()) if b"meshcat_server" in _cmdline(p)]
        web_port = int(url.split(":")[2].split("/")[0])
        sockets = dict((port, address) for address, port in listening(servers[0]))
        assert sockets.pop(web_port) == "0.0.0.0"
        assert list(sockets.values()) == ["127.0.0.1"]  # ZeroMQ stays on loopback


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def _start_viewed_run(tmp_path: Path) -> tuple[subprocess.Popen, list[int]]:
    env = {k: v for k, v in os.environ.items() if k != "ARBORIST_NO_VIEW"}
    run = subprocess.Popen(
        [sys.executable, "-m", "arborist", "run", str(ROOT / "missions/sort.yaml"), "--realtime",
         "--report", str(tmp_path / "r.json")],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    for line in run.stdout:
        if line.startswith("live view:") or time.monotonic() > deadline:
            break
    kids = children_of(run.pid)
    assert any(b"meshcat_server" in _cmdline(p) for p in kids), "the view did not start"
    return run, kids


def test_sigterm_of_a_viewed_run_writes_the_report_and_stops_every_child(tmp_path):
    run, kids = _start_viewed_run(tmp_path)
    run.send_signal(signal.SIGTERM)  # what `timeout` sends
    run.communicate(timeout=60)
    assert run.returncode == 143
    assert json.loads((tmp_path / "r.json").read_text())["outcome"] == "interrupted"
    assert wait_gone(kids) == []


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGHUP])
def test_no_child_outlives_a_killed_run(tmp_path, signum):
    run, kids = _start_viewed_run(tmp_path)
    run.send_signal(signum)
    run.communicate(timeout=60)
    assert wait_gone(kids) == [], [(p, _cmdline(p)) for p in kids if alive(p)]
