"""See runs in the browser with meshcat: a live viewer, and self-contained HTML files that play a run.

The meshcat server we start listens on 127.0.0.1 only (meshcat 0.3.2's own binds every interface),
ends with our program (atexit, Ctrl-C, exceptions, and with the parent's death on Linux), and every
wait on it is bounded (``viz.server``). An HTML file needs no server at all: the scene is recorded
and written directly, silently. Every scene shows the arm with lit meshes (``viz.meshes``), the
desired configuration as a translucent ghost, the end effector's desired and actual paths, the
payload as a box while a mode that carries it is active, and a floor, with a camera that frames the
arm's workspace over the run (``viz.scene``). In Jupyter a ``Viewer`` shows itself inline.
"""

from __future__ import annotations

import contextlib
import html as html_text
import time
from collections.abc import Iterator
from pathlib import Path

import meshcat
import numpy as np
from numpy.typing import NDArray

from piecewise_adaptive import _files, _interrupt
from piecewise_adaptive.errors import ConfigError, VizError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.result import Result
from piecewise_adaptive.viz.meshes import ARM_TRIANGLES, MeshKind, skeleton, visual_geometry
from piecewise_adaptive.viz.scene import Scene
from piecewise_adaptive.viz.server import HtmlWindow, MeshcatServer, ServerWindow, TeeWindow

FloatArray = NDArray[np.float64]

MAX_FPS = 30.0

__all__ = ["ARM_TRIANGLES", "MAX_FPS", "MeshcatServer", "Scene", "Viewer", "animate", "frame_indices",
           "robot_of", "serving", "skeleton", "visual_geometry"]


class Viewer:
    """A live meshcat viewer of ``robot``: ``display(q)`` from your own loop; ``url`` to open it.

    In a Jupyter notebook, a Viewer as the last expression of a cell shows the viewer inline. ``server``: a
    ``MeshcatServer`` to use (default: a new loopback one, stopped by ``close`` or at the end of a ``with``
    block); ``scene`` and ``visualizer`` reuse ones already set up on that server; ``timeout`` [s] bounds every
    wait on it. Raises VizError (the server does not start, or is not alive).
    """

    def __init__(
        self, robot: Robot, server: MeshcatServer | None = None, *, scene: Scene | None = None,
        visualizer: meshcat.Visualizer | None = None, timeout: float = 10.0,
    ) -> None:
        self.server = server or MeshcatServer().start()
        self._own_server = server is None
        self._window: ServerWindow | None = None
        if visualizer is None:
            self._window = ServerWindow(self.server, timeout)
            visualizer = meshcat.Visualizer(window=self._window)
        self.meshcat = visualizer
        self.scene = scene or Scene(robot, self.meshcat)

    @property
    def url(self) -> str:
        """The address to open in a browser (http://127.0.0.1:PORT/static/)."""
        return self.server.web_url

    def display(self, q: FloatArray, q_des: FloatArray | None = None, payload: bool = False) -> None:
        """Show the arm at q [rad or m] (and the ghost at q_des [rad or m]; ``payload``: draw the payload box).
        Raises VizError (the server died or did not answer within the timeout)."""
        q = np.asarray(q, float)
        self.scene.pose(self.meshcat, q, np.asarray(q if q_des is None else q_des, float), payload)

    def frame(self, qs: FloatArray) -> None:
        """Point the camera at the workspace the arm sweeps over the configurations ``qs`` [rad or m, sample × nq].
        Raises VizError (the server died or did not answer)."""
        self.scene.frame(np.atleast_2d(np.asarray(qs, float)))

    def play(self, result: Result, speed: float = 1.0) -> None:
        """Play a run at ``speed`` × real time [-], at most ``MAX_FPS`` frames per second of it; VizError if the
        server dies or stops answering."""
        idx = frame_indices(result.t)
        carrying = _carrying(result)
        start = time.perf_counter()
        for i in idx:
            _interrupt.check()  # a Ctrl-C whose KeyboardInterrupt a finaliser swallowed
            wait = result.t[i] / speed - (time.perf_counter() - start)
            if wait > 0:
                time.sleep(wait)
            try:
                self.display(result.q[i], result.q_des[i], bool(carrying[result.mode[i]]))
            except VizError as error:
                raise VizError(f"{error}; the live viewer stopped at t = {result.t[i]:.2f} s of the run") from None

    def _repr_html_(self) -> str:
        """The live viewer in an iframe (Jupyter)."""
        url = html_text.escape(self.url, quote=True)
        return ('<div style="height: 400px; width: 100%; overflow-x: auto; overflow-y: hidden; resize: both">'
                f'<iframe src="{url}" style="width: 100%; height: 100%; border: none"></iframe></div>')

    def close(self) -> None:
        """Close the connection, and stop the server if this viewer started it."""
        if self._window is not None:
            self._window.close()
        if self._own_server:
            self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def frame_indices(t: FloatArray, fps: float = MAX_FPS) -> NDArray[np.intp]:
    """Samples to draw of the times ``t`` [s]: at most ``fps`` [1/s] per second of simulated time, always the first
    and last."""
    times = np.arange(t[0], t[-1], 1.0 / fps)
    idx = np.unique(np.concatenate([np.searchsorted(t, times), [len(t) - 1]]))
    return np.asarray(idx, dtype=np.intp)


def _carrying(result: Result) -> NDArray[np.bool_]:
    return np.array([bool(result.info.payloads_of(m)) for m in result.mode_names])


def _payload_size(result: Result) -> float:
    """Edge [m] of a box of the payload's mass at 2700 kg/m³ (aluminium), at least 4 cm."""
    masses = [p.mass for _, items in result.info.payloads for p in items]
    return float(max(0.04, (float(max(masses, default=0.0)) / 2700.0) ** (1.0 / 3.0)))


def _payload_frame(result: Result) -> str | None:
    frames = [p.frame for _, items in result.info.payloads for p in items]
    return frames[0] if frames else None


def robot_of(result: Result) -> Robot:
    """The arm a Result was computed on, from what the run recorded. Raises VizError (a Result that does not
    record its robot's URDF: a model read from MJCF or built in code)."""
    record = result.info.robot
    if record.urdf_xml is None:
        raise VizError("this Result does not record its robot's URDF: pass robot=... to animate")
    # the recorded URDF is the one the run used: its locked joints are fixed joints in it already
    robot = Robot.from_urdf_text(record.urdf_xml, name=record.name, package_dirs=record.package_dirs, check=False)
    robot.locked_joints = dict(record.locked_joints)
    return robot


def animate(result: Result, html: str | Path | None = None, *, live: bool = False, meshes: MeshKind = "visual",
            robot: Robot | None = None, verbose: bool = False) -> Path | None:
    """Write ``html`` (a self-contained page with play/pause/scrub) and/or play the run live.

    ``meshes`` "visual" (decimated to ``ARM_TRIANGLES`` where larger) or "collision". Writing the
    page starts no server and prints nothing unless ``verbose``; ``live`` prints the viewer's URL. ``robot``: the
    arm to draw (default ``robot_of(result)``). Returns the page's path (None without ``html``).

    Raises ConfigError (another ``meshes``, neither ``html`` nor ``live``, a page that cannot be written),
    VizError (the page's folder does not exist, the Result records no URDF and no ``robot`` is given, the live
    server fails).
    """
    if meshes not in ("visual", "collision"):
        raise ConfigError("meshes", meshes, "'visual' or 'collision'")
    if html is not None:
        html = Path(html)
        if not html.parent.is_dir():
            raise VizError(f"cannot write {html}: the folder {html.parent} does not exist")
    if html is None and not live:
        raise ConfigError("animate", "neither html nor live", "an html path, live=True, or both")
    arm = robot or robot_of(result)
    idx = frame_indices(result.t)
    with contextlib.ExitStack() as stack:
        windows: list[ServerWindow | HtmlWindow] = []
        recorder = HtmlWindow() if html is not None else None
        if recorder is not None:
            windows.append(recorder)
        server_window = None
        if live:
            server = stack.enter_context(MeshcatServer())
            server_window = ServerWindow(server)
            stack.callback(server_window.close)
            windows.append(server_window)
            print(f"meshcat viewer: {server.web_url}")  # noqa: T201 (the user must see where to look)
        viewer = meshcat.Visualizer(window=TeeWindow(*windows))
        frame = _payload_frame(result)
        qs = np.concatenate([result.q[idx], result.q_des[idx]])
        scene = Scene(arm, viewer, meshes, payload_frame=frame if frame and arm.model.existFrame(frame) else None,
                      qs=qs)
        scene.add_paths(result.q[idx], result.q_des[idx])
        scene.add_payload(_payload_size(result))
        carrying = _carrying(result)[result.mode[idx]]
        scene.pose(viewer, result.q[idx[0]], result.q_des[idx[0]], bool(carrying[0]))  # before play
        if recorder is not None and html is not None:
            still = meshcat.Visualizer(window=recorder)
            still.set_animation(scene.animation(result.t[idx], result.q[idx], result.q_des[idx], carrying, MAX_FPS),
                                play=False)
            # readers see the old page or the new one, never part
            _files.atomic_write_bytes(html, recorder.get_scene().encode("utf-8"), "html path")
            if verbose:
                print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB)")  # noqa: T201 (asked for)
        if server_window is not None:
            live_view = meshcat.Visualizer(window=server_window)
            Viewer(arm, server_window.server, scene=scene, visualizer=live_view).play(result)
    return html


@contextlib.contextmanager
def serving() -> Iterator[MeshcatServer]:
    """``with serving() as server:`` a loopback meshcat server for the block. Raises VizError (it does not
    start)."""
    server = MeshcatServer().start()
    try:
        yield server
    finally:
        server.stop()
