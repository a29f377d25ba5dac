"""Talking to meshcat: every wait on the server is bounded, a dead or silent server is a VizError that
says what happened, nothing prints, and the HTML recorder keeps the scene as meshcat's server does."""

from __future__ import annotations

import os
import signal
import time

import meshcat
import meshcat.geometry as mg
import numpy as np
import pytest
import umsgpack

from piecewise_adaptive import VizError
from piecewise_adaptive.viz.server import HtmlWindow, MeshcatServer, ServerWindow, TeeWindow


@pytest.mark.slow
def test_a_killed_server_is_an_error_naming_the_signal_within_a_second() -> None:
    with MeshcatServer() as server:
        window = ServerWindow(server, timeout=30.0)
        view = meshcat.Visualizer(window=window)
        view["box"].set_object(mg.Box([0.1, 0.1, 0.1]))  # a live server answers
        os.kill(server.pid or 0, signal.SIGKILL)
        start = time.monotonic()
        with pytest.raises(VizError, match=r"killed by signal 9 \(SIGKILL\) while sending set_transform /meshcat/box"):
            view["box"].set_transform(np.eye(4))
        assert time.monotonic() - start < 1.0  # measured 0.1 s: one poll slice, not the 30 s timeout
        window.close()
    assert server.death() == "meshcat server was killed by signal 9 (SIGKILL)"


@pytest.mark.slow
def test_a_silent_server_is_an_error_after_the_timeout() -> None:
    with MeshcatServer() as server:
        window = ServerWindow(server, timeout=0.5)
        os.kill(server.pid or 0, signal.SIGSTOP)  # alive, but never answers
        try:
            start = time.monotonic()
            with pytest.raises(VizError, match=r"did not answer within 0.5 s while sending set_transform"):
                meshcat.Visualizer(window=window)["x"].set_transform(np.eye(4))
            assert 0.5 <= time.monotonic() - start < 2.0
        finally:
            os.kill(server.pid or 0, signal.SIGCONT)
        meshcat.Visualizer(window=window)["x"].set_transform(np.eye(4))  # a fresh socket works again
        window.close()


@pytest.mark.slow
def test_no_window_on_a_stopped_server_and_the_exit_in_words() -> None:
    server = MeshcatServer().start()
    server.stop()
    with pytest.raises(VizError, match="no live meshcat server"):
        ServerWindow(server)
    assert server.death() == "meshcat server was stopped"
    assert MeshcatServer().death() == "meshcat server was never started"


@pytest.mark.slow
def test_the_server_window_prints_nothing(capfd: pytest.CaptureFixture[str]) -> None:
    with MeshcatServer() as server:
        window = ServerWindow(server)
        meshcat.Visualizer(window=window)["x"].set_object(mg.Sphere(0.1))
        assert "<!DOCTYPE html>" in window.get_scene()
        window.close()
    assert capfd.readouterr() == ("", "")


def test_the_recorder_keeps_the_last_command_per_path_in_tree_order() -> None:
    window = HtmlWindow()
    view = meshcat.Visualizer(window=window)
    view["a"].set_object(mg.Box([1.0, 1.0, 1.0]))
    view["a"].set_property("visible", False)
    view["a"].set_object(mg.Sphere(0.5))  # replaces the box, forgets its properties
    view["a/b"].set_transform(np.eye(4))
    view["a/b"].set_transform(2 * np.eye(4))
    view["c"].set_object(mg.Box([1.0, 1.0, 1.0]))
    view["c"].delete()
    node = window.tree["meshcat"]["a"]
    assert umsgpack.unpackb(node.object)["object"]["geometries"][0]["type"] == "SphereGeometry"
    assert node.properties == []
    assert umsgpack.unpackb(node["b"].transform)["matrix"][0] == 2.0
    assert "c" not in window.tree["meshcat"]
    page = window.get_scene()
    assert page.count("viewer.handle_command_bytearray") == 2  # the sphere and one transform
    assert "var viewer = new MeshCat.Viewer" in page


def test_the_tee_sends_to_every_window() -> None:
    first, second = HtmlWindow(), HtmlWindow()
    meshcat.Visualizer(window=TeeWindow(first, second))["x"].set_transform(np.eye(4))
    assert first.tree["meshcat"]["x"].transform == second.tree["meshcat"]["x"].transform is not None
