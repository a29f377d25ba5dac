"""The scene of an arm in meshcat: arm, ghost, floor, paths, payload, a camera framing the workspace,
and the animation of a run in a compact form.

Meshcat's camera orbits the world origin, so the scene (everything under ``/meshcat``) is shifted to
put the centre of the arm's bounding box over the run there; the camera then looks at the workspace
from a distance that fits that box in its 75° view, 25° above the horizon, with a checkered floor at
the arm's lowest point (or its base) in view under the arm. Meshcat's own grid and axes are hidden:
its 20 m grid lines, long enough to pass behind a close camera, are dropped by some renderers (the
floor then shows as a band at the horizon).
"""

from __future__ import annotations

from typing import Protocol

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.viz.meshes import DEFAULT_COLOUR, MeshKind, Part, floor, material, parts, visual_geometry

FloatArray = NDArray[np.float64]

GHOST_COLOUR = np.array([0.35, 0.6, 1.0, 1.0])
GHOST_OPACITY = 0.3
FIELD_OF_VIEW = 75.0  # [deg] meshcat's camera, vertical
ELEVATION = 25.0  # [deg] of the camera above the horizon
ASPECT = 4 / 3  # width / height of the view the camera is fitted to


class Target(Protocol):
    """A meshcat visualizer or an animation frame: ``target[path].set_transform(matrix)``."""

    def __getitem__(self, path: str) -> Target: ...

    def set_transform(self, matrix: FloatArray) -> object: ...


class Scene:
    """The arm, its ghost, the floor, the end-effector paths and the payload box in one meshcat viewer.

    ``meshes`` picks the URDF's visual or collision geometry; ``payload_frame`` (default the arm's
    ``tool_frame``) carries the payload box; ``qs`` [rad or m, sample × nq] are configurations to frame (default
    a spread over the joint limits); ``colour``: the arm's RGBA (0-1, default orange). Raises ConfigError
    (another ``meshes``); warns when mesh files are missing (the kinematic tree is drawn instead).
    """

    def __init__(self, robot: Robot, viewer: meshcat.Visualizer, meshes: MeshKind = "visual",
                 payload_frame: str | None = None, qs: FloatArray | None = None,
                 colour: FloatArray | None = None) -> None:
        self.robot = robot
        self.viewer = viewer
        self.data = robot.model.createData()
        self.parts: list[Part] = parts(visual_geometry(robot, meshes), colour=colour)
        for part in self.parts:
            viewer[f"robot/{_key(part.name)}"].set_object(part.geometry, material(part.colour))
            viewer[f"ghost/{_key(part.name)}"].set_object(part.geometry, material(GHOST_COLOUR, GHOST_OPACITY))
        model = robot.model
        self.tool = model.getFrameId(robot.tool_frame)
        self.payload_frame = model.getFrameId(payload_frame) if payload_frame else self.tool
        self.centre = np.zeros(3)
        for hidden in ("/Grid", "/Axes"):
            viewer[hidden].set_property("visible", False)
        self.frame(spread(robot) if qs is None else qs)

    # ------------------------------------------------------------------ framing
    def bounds(self, qs: FloatArray, samples: int = 120) -> tuple[FloatArray, FloatArray]:
        """The world box [m] (low, high corners) the arm's parts fill over ``qs`` (at most ``samples`` of them)."""
        qs = np.atleast_2d(qs)
        pick = np.unique(np.linspace(0, len(qs) - 1, min(samples, len(qs))).astype(int))
        points = [np.zeros((1, 3))]  # the base
        for q in qs[pick]:
            pin.forwardKinematics(self.robot.model, self.data, q)
            for part in self.parts:
                transform = self.data.oMi[part.joint].homogeneous @ part.placement
                points.append(part.corners @ transform[:3, :3].T + transform[:3, 3])
            if not self.parts:
                points += [self.data.oMi[j].translation[None, :] for j in range(self.robot.model.njoints)]
        cloud = np.concatenate(points)
        return cloud.min(axis=0), cloud.max(axis=0)

    def frame(self, qs: FloatArray) -> None:
        """Frame the workspace the arm sweeps over ``qs`` [rad or m, sample × nq]: floor, scene offset and camera."""
        low, high = self.bounds(qs)
        low[2] = min(low[2], 0.0)
        size = np.maximum(high - low, 0.05)
        self.centre = 0.5 * (low + high)
        shift = np.eye(4)
        shift[:3, 3] = -self.centre
        self.viewer.set_transform(shift)  # the orbit centre (world origin) at the workspace's centre
        half = 0.5 * float(max(size[0], size[1])) + 0.3 * float(np.linalg.norm(size))
        tiles, self.tile = floor(self.centre, half, float(low[2]) - 1e-3)
        self.viewer["floor"].set_object(tiles, mg.MeshLambertMaterial(vertexColors=True))
        azimuth = np.radians(-60.0 if size[0] >= size[1] else -30.0)  # across the longer horizontal side
        el = np.radians(ELEVATION)
        direction = np.array([np.cos(el) * np.cos(azimuth), np.cos(el) * np.sin(azimuth), np.sin(el)])
        eye = fit_distance(_box_corners(low, high) - self.centre, direction) * direction
        self.eye = eye
        self.viewer["/Cameras/default"].set_transform(np.eye(4))
        # the camera's own frame is three.js's (y up): meshcat (x, y, z) is (x, z, -y) there
        self.viewer["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(eye[0]), float(eye[2]), float(-eye[1])]
        )

    # ------------------------------------------------------------------ content
    def add_paths(self, q: FloatArray, q_des: FloatArray) -> None:
        """Lines of the end effector's desired (blue) and actual (orange) paths through ``q_des``, ``q`` [rad or m,
        sample × nq]."""
        for name, qs, colour in (("desired", q_des, 0x3399FF), ("actual", q, 0xFF8800)):
            pts = self.tool_positions(qs)
            self.viewer[f"paths/{name}"].set_object(
                mg.Line(mg.PointsGeometry(pts.T), mg.LineBasicMaterial(color=colour, linewidth=2))
            )

    def add_payload(self, size: float) -> None:
        """A green box of edge ``size`` [m] at the payload frame."""
        self.viewer["payload"].set_object(mg.Box([size, size, size]), material(np.array([0.13, 0.67, 0.33, 1.0]), 0.9))

    def tool_positions(self, qs: FloatArray) -> FloatArray:
        """The tool frame's positions [m] at the configurations ``qs``."""
        model, data = self.robot.model, self.data
        out = np.empty((len(qs), 3))
        for i, q in enumerate(qs):  # offline, once per drawn sample
            pin.framesForwardKinematics(model, data, q)
            out[i] = data.oMf[self.tool].translation
        return out

    def transforms(self, q: FloatArray, q_des: FloatArray, payload: bool) -> dict[str, FloatArray]:
        """Path below the viewer -> 4×4 transform [m] of every moving node at (q, q_des) [rad or m]; ``payload``:
        the box at its frame (else scaled to nothing)."""
        out = {}
        for prefix, config in (("robot", q), ("ghost", q_des)):
            pin.forwardKinematics(self.robot.model, self.data, config)
            for part in self.parts:
                out[f"{prefix}/{_key(part.name)}"] = self.data.oMi[part.joint].homogeneous @ part.placement
        pin.framesForwardKinematics(self.robot.model, self.data, q)
        box = self.data.oMf[self.payload_frame].homogeneous.copy()
        if not payload:
            box[:3, :3] = 0.0  # scaled to nothing while no payload is carried
        out["payload"] = box
        return out

    def pose(self, target: Target, q: FloatArray, q_des: FloatArray, payload: bool) -> None:
        """Place arm, ghost and payload in ``target`` (the viewer, or an animation frame)."""
        for path, matrix in self.transforms(q, q_des, payload).items():
            target[path].set_transform(matrix)

    def animation(self, t: FloatArray, q: FloatArray, q_des: FloatArray, payload: NDArray[np.bool_],
                  fps: float) -> CompactAnimation:
        """The run as a meshcat animation: one key per sample at times ``t`` [s] of (``q``, ``q_des``) [rad or m,
        sample × nq], the payload box where ``payload`` [sample] is True, played at ``fps`` [1/s]."""
        frames = [self.transforms(q[i], q_des[i], bool(payload[i])) for i in range(len(t))]
        tracks: dict[str, dict[str, FloatArray]] = {}
        root = self.viewer.path.lower()
        for path in frames[0]:
            stack = np.array([f[path] for f in frames])
            scale = np.linalg.norm(stack[:, :3, :3], axis=1)  # column norms [frame × 3]
            rotation = np.divide(stack[:, :3, :3], scale[:, None, :], out=np.tile(np.eye(3), (len(t), 1, 1)),
                                 where=scale[:, None, :] > 0)
            entry = {"position": stack[:, :3, 3], "quaternion": Rotation.from_matrix(rotation).as_quat()}
            if path == "payload":
                entry["scale"] = scale
            tracks[f"{root}/{path}"] = entry
        return CompactAnimation(np.asarray(t, float) * fps, tracks, fps)


class CompactAnimation:
    """A meshcat animation whose keys are float32 arrays (three.js's own clip format), not lists of
    dicts: 32 bytes per node and frame instead of about 100. Scale keys step (no tween)."""

    def __init__(self, frames: FloatArray, tracks: dict[str, dict[str, FloatArray]], fps: float) -> None:
        self.frames = np.asarray(frames, dtype=np.float32)
        self.tracks = tracks
        self.fps = fps

    def lower(self) -> list[dict[str, object]]:
        times = umsgpack.Ext(0x17, self.frames.tobytes())
        out: list[dict[str, object]] = []
        for path, entry in self.tracks.items():
            tracks = []
            for name, values in entry.items():
                kind = "quaternion" if name == "quaternion" else "vector3"
                track: dict[str, object] = {"name": f".{name}", "type": kind, "times": times,
                                            "values": umsgpack.Ext(0x17, np.asarray(values, np.float32).tobytes())}
                if name == "scale":
                    track["interpolation"] = 2300  # THREE.InterpolateDiscrete
                tracks.append(track)
            out.append({"path": path, "clip": {"fps": self.fps, "name": "default", "tracks": tracks}})
        return out


def fit_distance(points: FloatArray, direction: FloatArray, aspect: float = ASPECT, margin: float = 1.08) -> float:
    """Distance [m] from the origin along ``direction`` (unit, towards the eye) at which a camera looking
    at the origin sees all ``points`` [m] within meshcat's field of view, on a screen of ``aspect`` (w/h)."""
    forward = -direction
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_v = np.tan(np.radians(FIELD_OF_VIEW / 2))
    ahead = points @ forward
    need = np.maximum(np.abs(points @ right) / (aspect * tan_v), np.abs(points @ up) / tan_v) - ahead
    return margin * float(need.max())


def _box_corners(low: FloatArray, high: FloatArray) -> FloatArray:
    return np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])])


def spread(robot: Robot, count: int = 64, seed: int = 0) -> FloatArray:
    """``count`` configurations [rad or m] spread over the joint limits (±π where a joint has none)."""
    model = robot.model
    low = np.maximum(np.asarray(model.lowerPositionLimit, float), -np.pi)
    high = np.minimum(np.asarray(model.upperPositionLimit, float), np.pi)
    high = np.where(high > low, high, low)
    rng = np.random.default_rng(seed)
    qs = low + rng.random((count, model.nq)) * (high - low)
    return np.vstack([pin.neutral(model), qs])


def _key(name: str) -> str:
    """A geometry name as one meshcat path element."""
    return name.replace("/", "_") or "part"


__all__ = ["DEFAULT_COLOUR", "CompactAnimation", "Scene", "spread"]
