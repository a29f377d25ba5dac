"""The scene: a camera that frames the workspace of the run for any arm, a floor under it, and a compact
animation that carries the same poses as the scene."""

from __future__ import annotations

import meshcat
import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from scipy.spatial.transform import Rotation

import piecewise_adaptive as pa
from piecewise_adaptive.viz import scene as viz_scene
from piecewise_adaptive.viz.server import HtmlWindow


def _scene(robot: pa.Robot, qs: np.ndarray | None = None) -> tuple[viz_scene.Scene, HtmlWindow]:
    window = HtmlWindow()
    return viz_scene.Scene(robot, meshcat.Visualizer(window=window), qs=qs), window


def _command(window: HtmlWindow, path: list[str], kind: str) -> dict[str, object]:
    node = window.tree
    for part in path:
        node = node[part]
    blob = {"transform": node.transform, "property": node.properties[-1] if node.properties else None}[kind]
    assert blob is not None, path
    return dict(umsgpack.unpackb(blob))


def _in_view(points: np.ndarray, eye: np.ndarray, aspect: float = viz_scene.ASPECT) -> np.ndarray:
    """Screen coordinates in [-1, 1] of ``points`` seen from ``eye`` looking at the origin."""
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - eye
    depth = rel @ forward
    tan = np.tan(np.radians(viz_scene.FIELD_OF_VIEW / 2))
    return np.column_stack([rel @ right / (depth * tan * aspect), rel @ up / (depth * tan)])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5", "panda", "two_link"])
def test_the_camera_sees_the_whole_workspace_and_the_floor(name: str) -> None:
    robot = pa.Robot.from_example(name)
    qs = viz_scene.spread(robot, 40, seed=3)
    scene, window = _scene(robot, qs)
    low, high = scene.bounds(qs)
    low[2] = min(low[2], 0.0)
    corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])])
    screen = _in_view(corners - scene.centre, scene.eye)
    assert np.abs(screen).max() <= 1.0  # all of the box, floor level included, in view
    assert np.abs(screen).max() > 0.75  # and not lost in the middle (margin 1.08: measured 0.86-0.90)
    assert scene.eye[2] > 0  # from above: the floor is seen from its lit side
    shift = _command(window, ["meshcat"], "transform")["matrix"]
    assert np.allclose(np.asarray(shift)[12:15], -scene.centre)  # the orbit centre is the workspace's
    position = _command(window, ["Cameras", "default", "rotated", "<object>"], "property")["value"]
    assert np.allclose(position, [scene.eye[0], scene.eye[2], -scene.eye[1]])  # three.js's y-up frame
    grid = _command(window, ["Grid"], "property")
    assert grid["property"] == "visible"
    assert grid["value"] is False


@pytest.mark.slow
def test_bounds_hold_every_tool_position_of_the_run(ur5: pa.Robot) -> None:
    qs = viz_scene.spread(ur5, 30, seed=1)
    scene, _ = _scene(ur5, qs)
    low, high = scene.bounds(qs, samples=len(qs))
    tool = scene.tool_positions(qs)
    assert np.all(tool >= low - 1e-9)
    assert np.all(tool <= high + 1e-9)
    reach = np.linalg.norm(tool, axis=1).max()
    assert np.linalg.norm(high - low) < 4 * reach  # a box of the arm, not of the whole space


def test_fit_distance_puts_the_farthest_point_on_the_edge() -> None:
    rng = np.random.default_rng(5)
    points = rng.normal(size=(50, 3))
    direction = np.array([0.6, -0.6, 0.52])
    direction /= np.linalg.norm(direction)
    d = viz_scene.fit_distance(points, direction, margin=1.0)
    assert np.abs(_in_view(points, d * direction)).max() == pytest.approx(1.0, abs=1e-9)


@pytest.mark.slow
def test_the_animation_carries_the_scene_poses(ur5: pa.Robot) -> None:
    qs = viz_scene.spread(ur5, 6, seed=2)
    scene, _ = _scene(ur5, qs)
    t = np.arange(len(qs)) / 30.0
    carrying = np.array([False, True, True, False, True, False, False])
    anim = scene.animation(t, qs, qs[::-1], carrying, 30.0)
    lowered = anim.lower()
    paths = {entry["path"] for entry in lowered}
    assert paths == {f"/meshcat/{p}" for p in scene.transforms(qs[0], qs[0], True)}
    clip = next(e["clip"] for e in lowered if e["path"] == "/meshcat/robot/forearm_link_0")
    tracks = {tr["name"]: np.frombuffer(tr["values"].data, np.float32) for tr in clip["tracks"]}  # type: ignore[index]
    part = next(p for p in scene.parts if p.name == "forearm_link_0")
    pin.forwardKinematics(ur5.model, ur5.data, qs[3])
    expected = ur5.data.oMi[part.joint].homogeneous @ part.placement
    assert np.allclose(tracks[".position"].reshape(-1, 3)[3], expected[:3, 3], atol=1e-6)
    quat = tracks[".quaternion"].reshape(-1, 4)[3]
    assert np.allclose(np.abs(quat @ Rotation.from_matrix(expected[:3, :3]).as_quat()), 1.0, atol=1e-6)
    payload = next(e["clip"] for e in lowered if e["path"] == "/meshcat/payload")
    scale = next(tr for tr in payload["tracks"] if tr["name"] == ".scale")  # type: ignore[index]
    shown = np.frombuffer(scale["values"].data, np.float32).reshape(-1, 3)[:, 0] > 0.5
    assert np.array_equal(shown, carrying)
    assert scale["interpolation"] == 2300  # no half-sized box between frames
