"""Ctrl-C as a request to stop: one process-wide flag that long loops and solvers consult.

The CLI (or a notebook) installs `stop_on_sigint()`; the first SIGINT sets the flag, so a
solver can stop at its next check and return its incumbent (as HiGHS does on an interrupt), and
a builder can abandon its work between chunks. A second SIGINT raises `KeyboardInterrupt` at
once. Code that has nothing to keep calls `check()`, which raises `Interrupted`.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["Interrupted", "check", "clear", "request", "requested", "stop_on_sigint"]

_flag = threading.Event()


class Interrupted(KeyboardInterrupt):
    """Raised by `check()` once a stop was requested (a KeyboardInterrupt, so callers that
    do not know camplan still stop)."""


def requested() -> bool:
    """Whether a stop has been requested since the last `clear()`."""
    return _flag.is_set()


def request() -> None:
    """Ask every running stage to stop at its next check (what the SIGINT handler does)."""
    _flag.set()


def clear() -> None:
    """Forget an earlier request (at the start of a new run)."""
    _flag.clear()


def check() -> None:
    """Raise `Interrupted` when a stop was requested."""
    if _flag.is_set():
        raise Interrupted("stopped on request (Ctrl-C)")


@contextmanager
def stop_on_sigint() -> Iterator[None]:
    """Within the block, the first SIGINT requests a stop and the second interrupts at once.

    Only the main thread can install signal handlers; elsewhere the block changes nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if _flag.is_set():
            raise KeyboardInterrupt
        _flag.set()

    previous = signal.signal(signal.SIGINT, handler)
    clear()
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
