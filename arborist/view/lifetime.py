"""Child processes of a run die with it: the view's feeder and its meshcat server.

A child calls `die_with_parent(parent_pid)` first thing: on Linux the kernel then sends it
SIGKILL when its parent ends, however it ends (SIGKILL, a crash, `timeout`), so no meshcat
server outlives its run holding its ports; if the parent is already gone, the child exits at
once. The children also ignore SIGINT: Ctrl-C in a terminal reaches the whole process group,
and the run's own process closes them in order after writing what it must.

(The kernel's signal follows the parent *thread* that started the child: start the view from a
thread that lives as long as the run, as the run's main thread does.)
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys

PR_SET_PDEATHSIG = 1
PARENT_ARG = "--parent-pid"


def die_with_parent(parent_pid: int | None) -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies, and ignore SIGINT; exit now
    if `parent_pid` is given and is no longer the parent. True if the kernel took the request
    (Linux), False elsewhere (there, the parent's close() is the only cleanup)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    armed = False
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
            armed = libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if parent_pid is not None and os.getppid() != parent_pid:
        os._exit(0)  # the parent died before the request was made
    return armed
