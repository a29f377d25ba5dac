"""Run meshcat's server with its web port bound to 127.0.0.1 only (meshcat 0.3.2 binds every interface).

``python -m piecewise_adaptive.viz._meshcat_server`` prints ``zmq_url=...`` and ``web_url=...`` as meshcat's
own server does. Its ZeroMQ socket is already on 127.0.0.1.
"""

from __future__ import annotations

import ctypes
import signal
import sys

import tornado.web
from meshcat.servers import zmqserver

_listen = tornado.web.Application.listen


def _loopback_listen(self: tornado.web.Application, port: int, address: str = "", **kwargs: object) -> object:
    return _listen(self, port, address="127.0.0.1", **kwargs)  # type: ignore[arg-type]


def main() -> None:
    """Serve on loopback; die with the parent process (Linux) so no server is left behind."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    tornado.web.Application.listen = _loopback_listen  # type: ignore[method-assign, assignment]
    sys.argv = [sys.argv[0]]
    zmqserver.main()


if __name__ == "__main__":
    main()
