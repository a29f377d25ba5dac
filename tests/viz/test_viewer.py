"""Meshcat: loopback only, no orphan server, a dead server is an error and never a hang, silent and small
HTML, and the scene drawn in a real browser: a lit arm standing on a visible floor."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import browser
import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import viz

#: mean luminance (0-255) of the arm's pixels must exceed this. Measured on the UR5 page at t = 0
#: (SwiftShader, 800×600): 4.3 with the STL files' zero normals (the black arm of issue 16), 128 with
#: our normals; meshcat's ambient light alone (0.6) would give about 83 on our orange (luminance 138).
LIT = 50.0


@pytest.fixture(scope="module")
def chromium() -> Path:
    return browser.require()


def _listening() -> dict[int, str]:
    """Listening TCP sockets on IPv4: port -> local address (hex, as /proc/net/tcp writes it)."""
    out = {}
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        fields = line.split()
        if fields[3] == "0A":  # LISTEN
            address, port = fields[1].split(":")
            out[int(port, 16)] = address
    return out


def _port(url: str) -> int:
    match = re.search(r":(\d+)", url.split("//", 1)[1])
    assert match is not None
    return int(match.group(1))


def _fake_ur5_run(duration: float = 80.0, rate: float = 200.0) -> pa.Result:
    """A logged run of the UR5 cycle without simulating it: the reference plus a small error."""
    sc = pa.load_scenario("ur5_payload_cycle")
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    qd, vd, _ = sc.reference.evaluate_many(t)
    mode = ((t // 8.0) % 2).astype(np.int64)
    n, p = 6, sc.robot.n_parameters
    theta_true = np.array([m.robot.parameters() for m in sc.modes])
    result = pa.Result(t=t, q=qd + 0.02 * np.sin(t)[:, None], v=vd, q_des=qd, v_des=vd, tau=np.zeros((len(t), n)),
                       mode=mode, theta_hat=np.zeros((len(t), 0, p)), theta_true=theta_true, V=np.zeros(len(t)),
                       slot_of_mode=np.array([0, 1]), mode_names=sc.mode_names,
                       parameter_names=sc.robot.parameter_names(), info=sc.replace(duration=0.01).run().info)
    return result


@pytest.mark.slow
def test_server_binds_loopback_only_and_stops() -> None:
    server = viz.MeshcatServer().start()
    try:
        listening = _listening()
        for url in (server.zmq_url, server.web_url):
            assert listening[_port(url)] == "0100007F", url  # 127.0.0.1, not 0.0.0.0
    finally:
        server.stop()
    time.sleep(0.2)
    assert _port(server.web_url) not in _listening()


@pytest.mark.slow
def test_no_free_port_is_a_clear_error() -> None:
    held = []
    server = viz.MeshcatServer(timeout=30)
    try:
        for port in range(7000, 8000):  # meshcat tries these 1000 web ports
            s = socket.socket()
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # a port in TIME_WAIT (another test's) held too
            try:
                s.bind(("127.0.0.1", port))
                s.listen()
                held.append(s)
            except OSError:
                s.close()
        with pytest.raises(pa.VizError, match="did not start"):
            server.start()
    finally:
        server.stop()
        for s in held:
            s.close()


@pytest.mark.slow
def test_html_of_the_80s_ur5_run_is_small_quick_and_silent(tmp_path: Path, capfd: pytest.CaptureFixture[str],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    result = _fake_ur5_run()
    monkeypatch.setattr(viz.MeshcatServer, "start", lambda self: pytest.fail("a page needs no server"))
    start = time.perf_counter()
    path = viz.animate(result, tmp_path / "ur5.html")
    seconds = time.perf_counter() - start
    assert capfd.readouterr() == ("", "")  # no "You can open the visualizer..." (issue 16)
    assert path is not None
    size = path.stat().st_size
    assert size < 7e6, size  # measured 4.9 MB: visual meshes at 40 k triangles, float32 animation keys
    assert seconds < 20.0, seconds  # measured 0.9 s alone on 2 cores
    assert len(viz.frame_indices(result.t)) <= 30 * 80 + 1
    viz.animate(result, tmp_path / "loud.html", verbose=True)
    out = capfd.readouterr().out
    assert out.startswith("wrote "), out
    assert out.count("\n") == 1, out


def test_missing_meshes_fall_back_to_a_drawing_with_a_warning(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    text = (Path(pa.__file__).parent / "urdf" / "two_link_planar.urdf").read_text()
    urdf.write_text(text.replace('<geometry><cylinder radius="0.04" length="1.0"/></geometry>',
                                 '<geometry><mesh filename="package://nowhere/link1.stl"/></geometry>'))
    robot = pa.Robot.from_urdf(urdf)
    with pytest.warns(UserWarning, match="package://nowhere/link1.stl"):
        geometry = viz.visual_geometry(robot)
    assert len(geometry.geometryObjects) >= 2 * robot.nv - 1  # spheres and cylinders


def test_bad_html_path_fails_before_any_work(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from piecewise_adaptive.cli import main  # noqa: PLC0415

    assert main(["run", "ur5_payload_cycle", "--html", str(tmp_path / "no" / "x.html"), "--quiet"]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.slow
def test_ctrl_c_leaves_no_server_behind() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "piecewise_adaptive.cli", "run", "ur5_payload_cycle", "--duration", "20",
         "--meshcat", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    assert proc.stdout is not None
    url = ""
    deadline = time.time() + 120
    while time.time() < deadline:
        line = proc.stdout.readline()
        if line.startswith("meshcat viewer: "):
            url = line.split(": ", 1)[1].strip()
            break
    assert url, "the CLI never printed the viewer URL"
    time.sleep(1.0)  # playing
    proc.send_signal(signal.SIGINT)
    assert proc.wait(30) == 130
    time.sleep(0.5)
    assert _port(url) not in _listening()
    out = subprocess.run(["pgrep", "-f", "piecewise_adaptive.viz._meshcat_server"], capture_output=True,  # noqa: S607
                         text=True, check=False)
    mine = [pid for pid in out.stdout.split() if int(pid) != os.getpid()]
    assert not mine, f"orphan meshcat servers: {mine}"


@pytest.mark.slow
def test_browser_draws_the_arm_and_animates(tmp_path: Path, chromium: Path) -> None:
    from PIL import Image  # noqa: PLC0415
    from playwright.sync_api import sync_playwright  # noqa: PLC0415

    result = pa.load_scenario("ur5_payload_cycle").replace(duration=3.0).run()
    html = viz.animate(result, tmp_path / "run.html")
    assert html is not None
    shots = []
    with sync_playwright() as p:
        chrome = p.chromium.launch(executable_path=str(chromium), args=browser.ARGS, headless=True)
        page = chrome.new_page(viewport={"width": 800, "height": 600})
        page.goto(html.as_uri())
        page.wait_for_function("typeof viewer !== 'undefined' && viewer.animator !== undefined", timeout=60000)
        time.sleep(2.0)
        for seconds in (0.0, 2.5):
            page.evaluate(f"viewer.animator.play(); viewer.animator.seek({seconds}); viewer.animator.pause();"
                          " viewer.set_dirty()")
            time.sleep(1.0)
            path = tmp_path / f"frame_{seconds:g}.png"
            page.screenshot(path=str(path))
            shots.append(np.asarray(Image.open(path).convert("RGB"), dtype=int))
        chrome.close()
    empty = shots[0][:, :40]  # the left edge: background only
    for shot in shots:
        centre = shot[150:450, 250:550]
        differs = np.abs(centre - np.median(empty.reshape(-1, 3), axis=0)).sum(axis=2) > 60
        assert differs.mean() > 0.01  # the arm covers part of the centre
    assert (np.abs(shots[0] - shots[1]).sum(axis=2) > 30).mean() > 0.002  # two times, two poses


@pytest.mark.slow
def test_live_viewer_page_shows_the_arm_and_follows_display(tmp_path: Path, chromium: Path) -> None:
    from PIL import Image  # noqa: PLC0415
    from playwright.sync_api import sync_playwright  # noqa: PLC0415

    robot = pa.Robot.from_example("ur5")
    with viz.Viewer(robot) as viewer, sync_playwright() as p:
        assert viewer.url.startswith("http://127.0.0.1:")
        viewer.display(np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0]))
        chrome = p.chromium.launch(executable_path=str(chromium), args=browser.ARGS, headless=True)
        page = chrome.new_page(viewport={"width": 800, "height": 600})
        page.goto(viewer.url)
        page.wait_for_function("typeof viewer !== 'undefined'", timeout=60000)
        time.sleep(3.0)
        first = page.screenshot(path=str(tmp_path / "live_first.png"))
        viewer.display(np.array([1.0, -0.6, 0.8, -1.0, -1.0, 0.5]))
        time.sleep(2.0)
        second = page.screenshot(path=str(tmp_path / "live_second.png"))
        chrome.close()
    import io  # noqa: PLC0415

    a = np.asarray(Image.open(io.BytesIO(first)).convert("RGB"), dtype=int)
    b = np.asarray(Image.open(io.BytesIO(second)).convert("RGB"), dtype=int)
    background = np.median(a[:, :40].reshape(-1, 3), axis=0)
    assert (np.abs(a[150:450, 250:550] - background).sum(axis=2) > 60).mean() > 0.01
    assert (np.abs(a - b).sum(axis=2) > 30).mean() > 0.002


@pytest.mark.slow
def test_a_killed_server_ends_the_cli_with_one_line_and_nothing_left() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "piecewise_adaptive.cli", "run", "ur5_payload_cycle", "--duration", "20",
         "--meshcat", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    assert proc.stdout is not None
    assert proc.stderr is not None
    deadline = time.time() + 120
    while time.time() < deadline and not proc.stdout.readline().startswith("meshcat viewer: "):
        pass
    time.sleep(1.0)  # playing
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True,  # noqa: S603, S607
                              check=False).stdout.split()
    assert len(children) == 1, children  # the meshcat server
    os.kill(int(children[0]), signal.SIGKILL)
    start = time.time()
    try:
        code = proc.wait(5.0)  # the bound
    finally:
        proc.kill()
    assert time.time() - start < 5.0
    assert code == 2
    err = proc.stderr.read()
    assert err.count("\n") == 1, err
    assert "meshcat server" in err
    assert "killed by signal 9 (SIGKILL)" in err
    left = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True,  # noqa: S603, S607
                          check=False).stdout.split()
    assert left == []


def _shot(page: object) -> np.ndarray:
    import io  # noqa: PLC0415

    from PIL import Image  # noqa: PLC0415

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"), dtype=float)  # type: ignore[attr-defined]


def _hide(page: object, *paths: str) -> None:
    for path in paths:
        page.evaluate(f"viewer.scene_tree.find({path.split('/')!r}).set_property('visible', false);"  # type: ignore[attr-defined]
                      " viewer.set_dirty()")
    time.sleep(0.5)


@pytest.mark.slow  # a headless browser or a notebook kernel: 5–11 s
def test_browser_shows_a_lit_arm_standing_on_a_floor(tmp_path: Path, chromium: Path) -> None:
    from playwright.sync_api import sync_playwright  # noqa: PLC0415

    html = viz.animate(_fake_ur5_run(duration=4.0), tmp_path / "ur5.html")
    assert html is not None
    with sync_playwright() as p:
        chrome = p.chromium.launch(executable_path=str(chromium), args=browser.ARGS, headless=True)
        page = chrome.new_page(viewport={"width": 800, "height": 600})
        page.goto(html.as_uri())
        page.wait_for_function("typeof viewer !== 'undefined' && viewer.animator !== undefined", timeout=60000)
        time.sleep(2.0)
        page.evaluate("viewer.animator.play(); viewer.animator.seek(0); viewer.animator.pause(); viewer.set_dirty()")
        _hide(page, "meshcat/ghost", "meshcat/paths", "meshcat/payload")
        arm_and_floor = _shot(page)
        _hide(page, "meshcat/robot")
        floor_only = _shot(page)
        _hide(page, "meshcat/floor")
        background = _shot(page)
        chrome.close()
    arm = np.abs(arm_and_floor - floor_only).sum(axis=2) > 40
    floor = np.abs(floor_only - background).sum(axis=2) > 40
    assert arm.mean() > 0.005  # measured 1.8 % of the view
    luminance = arm_and_floor @ np.array([0.299, 0.587, 0.114])
    assert luminance[arm].mean() > LIT
    rows, cols = np.nonzero(arm)
    below = floor[rows.max() + 5 : rows.max() + 40][:, np.unique(cols)]
    assert below.mean() > 0.9  # floor right under the arm: measured 1.0 (0.0 with meshcat's grid, issue 16)
    assert floor.mean() > 0.2  # measured 38 % of the view (1.8 % for meshcat's grid)
    assert not (arm & ~np.isin(np.arange(800), np.arange(20, 780))[None, :]).any()  # framed: off the edges



def test_the_arm_of_a_run_with_locked_joints_is_rebuilt_as_it_ran() -> None:
    sc = pa.Scenario.from_dict({
        "robot": {"example": "panda"}, "modes": [{"name": "empty"}],
        "schedule": {"kind": "periodic", "sequence": ["empty"], "period": 1.0},
        "reference": {"kind": "fourier", "fraction": 0.3}, "simulation": {"duration": 0.05},
    })
    arm = viz.robot_of(sc.run())
    assert arm.nv == 7  # the fingers are fixed in the recorded URDF, not locked a second time
    assert arm.locked_joints == {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}


def test_a_page_whose_write_fails_leaves_the_previous_page(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The page is written atomically like every file we write: a failure part-way (here its fsync) leaves the page
    of the previous run as it was, and no temporary file behind."""
    path = tmp_path / "run.html"
    viz.animate(_fake_ur5_run(duration=0.5), path, meshes="collision")
    old = path.read_bytes()
    assert b"meshcat" in old

    def broken(fd: int) -> None:
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", broken)
    with pytest.raises(OSError, match="Input/output"):
        viz.animate(_fake_ur5_run(duration=1.0), path, meshes="collision")
    monkeypatch.undo()
    assert path.read_bytes() == old
    assert [p.name for p in tmp_path.iterdir()] == ["run.html"]
