"""Number types for command-line options: each refuses text that is not a number in its range
(nan, inf, 1e999 and negative seeds included), and argparse prints the option and the value."""

from __future__ import annotations

import argparse
import math


def finite(text: str) -> float:
    """Any finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def positive(text: str) -> float:
    """A finite number > 0."""
    value = finite(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


MAX_SEED = 2**63 - 1
"""The largest seed: numpy's generators take any non-negative int; reports store it as int64."""


def seed(text: str) -> int:
    """A whole number 0..MAX_SEED."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be between 0 and {MAX_SEED}, got {text}")
    return value


def listen_host(text: str) -> str:
    """A host name or address this machine can listen on (tried by binding a socket to it, port
    0, and closing it): a typo or another machine's address is refused here, at once, instead of
    the live view's server failing to start later."""
    import socket

    try:
        found = socket.getaddrinfo(text, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (OSError, UnicodeError) as error:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a host name or address here ({getattr(error, 'strerror', error)})"
        ) from None
    problem: OSError | None = None
    for family, kind, proto, _, address in found:
        with socket.socket(family, kind, proto) as probe:
            try:
                probe.bind(address)
                return text
            except OSError as error:
                problem = error
    reason = problem.strerror if problem is not None else "no address"
    raise argparse.ArgumentTypeError(f"this machine cannot listen on {text} ({reason})")


def view_host_setting_problem() -> str | None:
    """What is wrong with the ARBORIST_VIEW_HOST setting (see listen_host), or None if it is
    unset or this machine can listen on it."""
    import os

    from arborist.view.backend import VIEW_HOST_ENV

    host = os.environ.get(VIEW_HOST_ENV, "").strip()
    if not host:
        return None
    try:
        listen_host(host)
    except argparse.ArgumentTypeError as error:
        return f"the setting {VIEW_HOST_ENV}: {error}"
    return None
