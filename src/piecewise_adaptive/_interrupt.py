"""Ctrl-C that cannot be lost: the command line's SIGINT handler raises KeyboardInterrupt *and* keeps a flag.

Python runs a signal handler between bytecodes; when that happens inside a finaliser (``__del__``, a weakref
callback, garbage collection), the KeyboardInterrupt it raises is printed as "Exception ignored" and dropped,
and the program carries on as if Ctrl-C had never been pressed. Long loops (the live viewer's playback) check
``requested()`` and the command line reports 130 whenever the flag is set.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType

_REQUESTED = threading.Event()


def _handler(signum: int, frame: FrameType | None) -> None:
    _REQUESTED.set()
    raise KeyboardInterrupt


def install() -> None:
    """Catch SIGINT with the flag-keeping handler (main thread only; elsewhere Python's default stays)."""
    _REQUESTED.clear()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _handler)


def requested() -> bool:
    """Whether Ctrl-C was pressed since ``install()``."""
    return _REQUESTED.is_set()


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C was pressed (and its first KeyboardInterrupt may have been lost)."""
    if _REQUESTED.is_set():
        raise KeyboardInterrupt
