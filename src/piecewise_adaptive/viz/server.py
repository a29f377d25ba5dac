"""Where meshcat commands go: a loopback meshcat server we start and talk to with timeouts, or a recorder
that writes the scene as one self-contained HTML page without any server.

Every wait on the server is bounded: a request that gets no answer within ``timeout`` seconds, or a
server process that died, raises ``VizError`` saying which; waits are sliced (0.1 s) so that Ctrl-C
always gets through, and our ZeroMQ sockets never linger, so the program can always exit. Nothing here
prints: meshcat's own ``ViewerWindow`` prints its URL on creation, ours does not.
"""

from __future__ import annotations

import atexit
import collections
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Protocol

import umsgpack
import zmq
from meshcat.servers.tree import SceneTree, find_node, walk
from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

from piecewise_adaptive.errors import VizError

_SLICE = 0.1  # [s] longest single wait, so that signals and a dead server are noticed


class Command(Protocol):
    """A meshcat command (``meshcat.commands``): ``lower()`` gives its message."""

    def lower(self) -> dict[str, object]: ...


class MeshcatServer:
    """A meshcat server on 127.0.0.1, stopped when the program ends (or by ``stop``, or ``with``).

    ``timeout`` [s] bounds the wait for it to start. Once started, ``web_url`` is the page to open and ``zmq_url``
    the socket meshcat clients send to; ``with MeshcatServer() as server:`` starts and stops it.
    """

    def __init__(self, timeout: float = 20.0) -> None:
        self.timeout = timeout
        self.process: subprocess.Popen[str] | None = None
        self.zmq_url = ""
        self.web_url = ""
        self.returncode: int | None = None
        self._stopped = False
        self._output: collections.deque[str] = collections.deque(maxlen=20)

    def start(self) -> MeshcatServer:
        """Start the server and wait for its URLs; VizError with its output if it cannot start."""
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "piecewise_adaptive.viz._meshcat_server"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True,
        )
        atexit.register(self.stop)
        urls: dict[str, str] = {}
        ready = threading.Event()
        reader = threading.Thread(target=self._read, args=(self.process, urls, ready), daemon=True)
        reader.start()
        ready.wait(self.timeout)
        if len(urls) < 2:
            self.stop()
            tail = "".join(list(self._output)[-5:]).strip() or "no output"
            raise VizError(f"the meshcat server did not start within {self.timeout:g} s (no free port?): {tail}")
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]
        return self

    def _read(self, process: subprocess.Popen[str], urls: dict[str, str], ready: threading.Event) -> None:
        """Collect the URLs, then keep draining the server's output so that its pipe never fills."""
        if process.stdout is None:
            return
        for line in process.stdout:
            self._output.append(line)
            match = re.match(r"(zmq_url|web_url)=(\S+)", line)
            if match:
                urls[match.group(1)] = match.group(2)
                if len(urls) == 2:
                    ready.set()
        ready.set()  # the server ended before giving both URLs

    @property
    def pid(self) -> int | None:
        """The server process's id (None before ``start`` and after ``stop``)."""
        return None if self.process is None else self.process.pid

    @property
    def alive(self) -> bool:
        """True while the server process runs."""
        return self.process is not None and self.process.poll() is None

    def death(self) -> str:
        """How the server ended, in words: 'was killed by signal 9 (SIGKILL)', 'exited with status 1'..."""
        proc = self.process
        code = proc.poll() if proc is not None else self.returncode
        pid = f" (pid {proc.pid})" if proc is not None else ""
        if proc is None and (self._stopped or code is None):
            return "meshcat server was stopped" if self._stopped else "meshcat server was never started"
        if code is None:
            return f"meshcat server{pid} is running"
        if code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = "unknown signal"
            return f"meshcat server{pid} was killed by signal {-code} ({name})"
        return f"meshcat server{pid} exited with status {code}"

    def stop(self) -> None:
        """Terminate the server (idempotent)."""
        proc, self.process = self.process, None
        if proc is None:
            return
        self._stopped = proc.poll() is None
        if self._stopped:
            proc.terminate()
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5.0)
        self.returncode = proc.returncode

    def __enter__(self) -> MeshcatServer:
        return self.start() if self.process is None else self

    def __exit__(self, *exc: object) -> None:
        self.stop()


class ServerWindow:
    """Sends meshcat commands to ``server`` (a stand-in for meshcat's ViewerWindow that never blocks for
    long and never prints); ``timeout`` [s] for each answer."""

    _context: zmq.Context[zmq.Socket[bytes]] = zmq.Context.instance()

    def __init__(self, server: MeshcatServer, timeout: float = 10.0) -> None:
        if not server.alive:
            raise VizError(f"no live meshcat server to connect to: the {server.death()}")
        self.server = server
        self.timeout = timeout
        self.zmq_url = server.zmq_url
        self.web_url = server.web_url
        self._socket = self._connect()

    def _connect(self) -> zmq.Socket[bytes]:
        sock: zmq.Socket[bytes] = self._context.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)  # never hold the program's exit for an unsent message
        sock.connect(self.zmq_url)
        return sock

    def _wait(self, event: int, what: str, deadline: float) -> None:
        while not self._socket.poll(int(_SLICE * 1000), event):
            if not self.server.alive:
                self._reset()
                raise VizError(f"the {self.server.death()} while {what}")
            if time.monotonic() > deadline:
                self._reset()
                raise VizError(f"the meshcat server (pid {self.server.pid}) did not answer within "
                               f"{self.timeout:g} s while {what}")

    def _reset(self) -> None:
        """A REQ socket that lost its answer cannot be used again: start a new one."""
        self._socket.close(linger=0)
        self._socket = self._connect()

    def request(self, frames: list[bytes], what: str) -> bytes:
        """Send ``frames`` and return the answer; VizError on a dead or silent server."""
        deadline = time.monotonic() + self.timeout
        self._wait(zmq.POLLOUT, what, deadline)
        self._socket.send_multipart(frames, flags=zmq.NOBLOCK)
        self._wait(zmq.POLLIN, what, deadline)
        return bytes(self._socket.recv(flags=zmq.NOBLOCK))

    def send(self, command: Command) -> None:
        data = command.lower()
        kind, path = str(data["type"]), str(data.get("path", ""))
        self.request([kind.encode(), path.encode(), umsgpack.packb(data)], f"sending {kind} {path}".rstrip())

    def get_scene(self) -> str:
        """The server's scene as a static HTML page."""
        return self.request([b"get_scene"], "asking for the scene").decode("utf-8")

    def close(self) -> None:
        self._socket.close(linger=0)


class HtmlWindow:
    """Records meshcat commands as meshcat's server does (later commands replace earlier ones per path)
    and renders them as one self-contained page; no process, no port."""

    web_url = ""

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command: Command) -> None:
        data = command.lower()
        kind = str(data["type"])
        path = [p for p in str(data.get("path", "")).split("/") if p]
        node = find_node(self.tree, path)
        packed = umsgpack.packb(data)
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete" and path:
            find_node(self.tree, path[:-1]).pop(path[-1], None)
        else:
            raise VizError(f"the HTML recorder cannot record a meshcat {kind!r} command")

    def get_scene(self) -> str:
        """The page: meshcat's viewer script and every recorded command, in scene-tree order."""
        commands = []
        for node in walk(self.tree):
            for blob in (node.object, *node.properties, node.transform, node.animation):
                if blob is not None:
                    commands.append(create_command(blob))
        script = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
        return _PAGE.format(script=script, commands="".join(commands))

    def close(self) -> None:
        """Nothing to release."""


class TeeWindow:
    """Sends every command to several windows (the live server and the HTML recorder at once)."""

    def __init__(self, *windows: ServerWindow | HtmlWindow) -> None:
        self.windows = windows
        self.web_url = next((w.web_url for w in windows if w.web_url), "")

    def send(self, command: Command) -> None:
        for window in self.windows:
            window.send(command)


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>MeshCat</title></head>
<body>
<div id="meshcat-pane"></div>
<script>
{script}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</body>
</html>
"""
