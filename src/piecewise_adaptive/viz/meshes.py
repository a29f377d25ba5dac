"""What the viewer draws of an arm: its URDF geometry as meshcat objects that light, for any URDF.

Meshes come through coal (Pinocchio's geometry library reads STL, DAE, OBJ... with their scale), are
welded, decimated to a triangle budget with fast-simplification where they exceed it, and sent with
their own normals (smooth, split at creases sharper than 40°): many STL files carry zero normals, and
three.js, which keeps a file's normals, then draws them black. Primitives become meshcat's own shapes.
A URDF without geometry, or with missing mesh files, is drawn as its kinematic tree.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import coal
import fast_simplification  # type: ignore[import-untyped]
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from numpy.typing import NDArray

from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.model.robot import Robot

FloatArray = NDArray[np.float64]
MeshKind = Literal["visual", "collision"]

#: triangles of the whole arm in a scene; an arm with more is decimated (the UR5's visual meshes: 95 k)
ARM_TRIANGLES = 40_000
#: triangles of the translucent ghost, which needs only the shape
GHOST_TRIANGLES = 8_000
#: the arm's colour where its URDF gives none [RGBA, 0-1]
DEFAULT_COLOUR = np.array([0.85, 0.45, 0.2, 1.0])
CREASE_DEGREES = 40.0


@dataclass(frozen=True)
class Part:
    """One drawn piece of the arm: ``joint`` carries it at ``placement`` (4×4, in the joint's frame [m])."""

    name: str
    joint: int
    placement: FloatArray
    geometry: mg.Geometry
    colour: FloatArray  # RGBA, 0-1
    corners: FloatArray  # 8×3 corners of its bounding box in its own frame [m]
    triangles: int  # as drawn (0 for meshcat's primitives)


class NormalMesh(mg.Geometry):  # type: ignore[misc]
    """A triangle mesh with its own normals (int8, normalised), small indices where they fit, optional
    vertex colours: about 14 bytes per triangle."""

    def __init__(self, vertices: FloatArray, faces: NDArray[np.int64], normals: FloatArray,
                 colours: FloatArray | None = None) -> None:
        super().__init__()
        self.vertices = np.asarray(vertices, dtype=np.float32)
        self.faces = np.asarray(faces, dtype=np.uint16 if len(vertices) < 65_536 else np.uint32)
        self.normals = np.clip(np.round(np.asarray(normals) * 127.0), -127, 127).astype(np.int8)
        self.colours = None if colours is None else np.asarray(colours, dtype=np.float32)

    def lower(self, object_data: object) -> dict[str, object]:
        attributes = {"position": _attribute(self.vertices), "normal": _attribute(self.normals, normalized=True)}
        if self.colours is not None:
            attributes["color"] = _attribute(self.colours)
        return {"uuid": self.uuid, "type": "BufferGeometry",
                "data": {"attributes": attributes, "index": _attribute(self.faces.reshape(-1, 1))}}


_TYPED = {np.dtype(np.int8): ("Int8Array", 0x11), np.dtype(np.uint16): ("Uint16Array", 0x14),
          np.dtype(np.uint32): ("Uint32Array", 0x16), np.dtype(np.float32): ("Float32Array", 0x17)}


def _attribute(rows: NDArray[np.generic], normalized: bool = False) -> dict[str, object]:
    """A three.js buffer attribute from ``rows`` [item × itemSize] (msgpack-lite's typed-array codes)."""
    name, code = _TYPED[rows.dtype]
    data = umsgpack.Ext(code, np.ascontiguousarray(rows).tobytes())
    return {"itemSize": int(rows.shape[1]), "type": name, "array": data, "normalized": normalized}


class _AxisCylinder(mg.Cylinder):  # type: ignore[misc]
    """meshcat's cylinder (or cone) turned from three.js's y axis to coal's z axis."""

    def intrinsic_transform(self) -> FloatArray:
        return np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


# ---------------------------------------------------------------------- triangle meshes
def weld(vertices: FloatArray, faces: NDArray[np.int64]) -> tuple[FloatArray, NDArray[np.int64]]:
    """Merge vertices closer than 1e-6 of the mesh's size and drop the faces that collapse."""
    if len(vertices) == 0:
        return vertices, faces
    size = float(np.ptp(vertices, axis=0).max()) or 1.0
    keys = np.round(vertices / (1e-6 * size)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    good = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return vertices[first], faces[good]


def decimate(vertices: FloatArray, faces: NDArray[np.int64], target: int) -> tuple[FloatArray, NDArray[np.int64]]:
    """At most about ``target`` triangles (quadric edge collapse); unchanged if already below."""
    if len(faces) <= target:
        return vertices, faces
    points, tris = fast_simplification.simplify(vertices, faces.astype(np.int32), target_count=max(target, 4))
    return np.asarray(points, dtype=float), np.asarray(tris, dtype=np.int64)


def crease_normals(vertices: FloatArray, faces: NDArray[np.int64], crease: float = CREASE_DEGREES,
                   ) -> tuple[FloatArray, NDArray[np.int64], FloatArray]:
    """(vertices, faces, unit normals): angle-weighted vertex normals, and the face's own normal at the
    corners where it differs from the vertex normal by more than ``crease`` degrees (such corners of one
    vertex with the same face normal share a new vertex). Degenerate faces are dropped."""
    tri = vertices[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(face_n, axis=1)
    good = area > 1e-14 * max(1.0, float(area.max(initial=0.0)))
    faces, tri, face_n = faces[good], tri[good], face_n[good] / area[good, None]
    angles = np.empty((len(faces), 3))
    for k in range(3):  # the triangle's angle at each corner
        a, b = tri[:, (k + 1) % 3] - tri[:, k], tri[:, (k + 2) % 3] - tri[:, k]
        cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        angles[:, k] = np.arccos(np.clip(cos, -1.0, 1.0))
    corners = faces.reshape(-1)
    corner_n = np.repeat(face_n, 3, axis=0)
    vertex_n = np.zeros_like(vertices)
    np.add.at(vertex_n, corners, corner_n * angles.reshape(-1, 1))
    length = np.linalg.norm(vertex_n, axis=1, keepdims=True)
    vertex_n = np.divide(vertex_n, length, out=np.zeros_like(vertex_n), where=length > 0)
    sharp = np.einsum("ij,ij->i", corner_n, vertex_n[corners]) < np.cos(np.radians(crease))
    keys = np.column_stack([corners[sharp], np.round(corner_n[sharp] * 1e4).astype(np.int64)])
    unique, first, group = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    index = corners.copy()
    index[sharp] = len(vertices) + group.reshape(-1)
    out_v = np.concatenate([vertices, vertices[unique[:, 0]]])
    out_n = np.concatenate([vertex_n, corner_n[sharp][first]])
    used = np.unique(index)  # vertices that only sharp corners used are dropped
    remap = np.full(len(out_v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return out_v[used], remap[index].reshape(-1, 3), out_n[used]


def _mesh_arrays(shape: object) -> tuple[FloatArray, NDArray[np.int64]] | None:
    """Vertices [m] and triangles of a coal mesh or convex (scale applied), else None."""
    if isinstance(shape, coal.BVHModelBase):
        vertices = np.asarray(shape.vertices(), dtype=float)
        faces = np.array([[t[0], t[1], t[2]] for t in (shape.tri_indices(i) for i in range(shape.num_tris))],
                         dtype=np.int64).reshape(-1, 3)
        return vertices, faces
    if isinstance(shape, coal.Convex):
        vertices = np.asarray(shape.points(), dtype=float)
        fans = []
        for i in range(shape.num_polygons):  # each polygon as a triangle fan
            poly = shape.polygons(i)
            ids = [poly[k] for k in range(poly.size())]
            fans += [[ids[0], ids[k], ids[k + 1]] for k in range(1, len(ids) - 1)]
        return vertices, np.array(fans, dtype=np.int64).reshape(-1, 3)
    return None


def capsule_mesh(radius: float, length: float, segments: int = 24) -> tuple[FloatArray, NDArray[np.int64]]:
    """A capsule along z: a cylinder of ``length`` [m] capped by half spheres of ``radius`` [m]."""
    polar = np.linspace(0.0, np.pi, 2 * (segments // 4) + 2)
    half = polar.size // 2
    z = -np.cos(polar) * radius + np.where(np.arange(polar.size) < half, -0.5, 0.5) * length
    r = np.sin(polar) * radius
    azimuth = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    vertices = np.stack([np.outer(r, np.cos(azimuth)), np.outer(r, np.sin(azimuth)),
                         np.repeat(z[:, None], segments, axis=1)], axis=-1).reshape(-1, 3)
    rows, cols = polar.size, segments
    a = (np.arange(rows - 1)[:, None] * cols + np.arange(cols)[None, :]).reshape(-1)
    b = (np.arange(rows - 1)[:, None] * cols + (np.arange(cols)[None, :] + 1) % cols).reshape(-1)
    faces = np.concatenate([np.stack([a, b, b + cols], 1), np.stack([a, b + cols, a + cols], 1)])
    return weld(vertices, faces)


def _box_corners(low: FloatArray, high: FloatArray) -> FloatArray:
    return np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])])


# ---------------------------------------------------------------------- parts of an arm
def parts(geometry: pin.GeometryModel, budget: int = ARM_TRIANGLES, colour: FloatArray | None = None,
          ) -> list[Part]:
    """The drawable parts of ``geometry``; meshes share ``budget`` triangles in proportion to their size.

    ``colour`` [RGBA] overrides every part's; otherwise a URDF ``<material>`` colour, else DEFAULT_COLOUR.
    """
    meshes = {o.name: m for o in geometry.geometryObjects if (m := _mesh_arrays(o.geometry)) is not None}
    total = sum(len(f) for _, f in meshes.values())
    out = []
    for obj in geometry.geometryObjects:
        rgba = np.asarray(colour if colour is not None else obj.meshColor if obj.overrideMaterial else DEFAULT_COLOUR,
                          dtype=float)
        inner = np.eye(4)
        triangles = 0
        shape = obj.geometry
        if obj.name in meshes:
            vertices, faces = weld(*meshes[obj.name])
            share = max(200, int(budget * len(meshes[obj.name][1]) / max(total, 1)))
            vertices, faces, normals = crease_normals(*decimate(vertices, faces, share))
            if len(faces) == 0:
                continue
            drawn: mg.Geometry = NormalMesh(vertices, faces, normals)
            corners = _box_corners(vertices.min(axis=0), vertices.max(axis=0))
            triangles = len(faces)
        elif isinstance(shape, coal.Box):
            half = np.asarray(shape.halfSide, dtype=float)
            drawn, corners = mg.Box(list(2 * half)), _box_corners(-half, half)
        elif isinstance(shape, coal.Sphere):
            r = float(shape.radius)
            drawn, corners = mg.Sphere(r), _box_corners(-np.full(3, r), np.full(3, r))
        elif isinstance(shape, coal.Ellipsoid):
            radii = np.asarray(shape.radii, dtype=float)
            drawn, corners = mg.Ellipsoid(list(radii)), _box_corners(-radii, radii)
        elif isinstance(shape, coal.Cylinder | coal.Cone):
            r, h = float(shape.radius), float(shape.halfLength)
            top = 0.0 if isinstance(shape, coal.Cone) else r
            drawn = _AxisCylinder(2 * h, radiusTop=top, radiusBottom=r)
            corners = _box_corners(np.array([-r, -r, -h]), np.array([r, r, h]))
        elif isinstance(shape, coal.Capsule):
            r, h = float(shape.radius), float(shape.halfLength)
            vertices, faces, normals = crease_normals(*capsule_mesh(r, 2 * h))
            drawn, corners = NormalMesh(vertices, faces, normals), _box_corners(vertices.min(0), vertices.max(0))
            triangles = len(faces)
        else:
            warnings.warn(f"geometry {obj.name!r}: cannot draw a {type(shape).__name__}; left out", stacklevel=2)
            continue
        placement = obj.placement.homogeneous @ inner
        out.append(Part(obj.name, int(obj.parentJoint), placement, drawn, rgba, corners, triangles))
    return out


def material(colour: FloatArray, opacity: float = 1.0) -> mg.MeshPhongMaterial:
    """A lit material of an RGBA ``colour`` (0-1); ``opacity`` below 1 makes it translucent."""
    rgb = np.clip(np.round(np.asarray(colour[:3]) * 255), 0, 255).astype(int)
    return mg.MeshPhongMaterial(color=int(rgb[0]) << 16 | int(rgb[1]) << 8 | int(rgb[2]), opacity=opacity,
                                shininess=30)


def floor(centre: FloatArray, half: float, height: float) -> tuple[NormalMesh, float]:
    """A checkered floor square of half-side ``half`` [m] around ``centre`` (x, y) at ``height`` [m];
    returns it and its tile size [m] (1, 2 or 5 times a power of ten, 8 to 20 tiles a side)."""
    tile = float(10.0 ** np.floor(np.log10(2 * half / 8.0)))
    for step in (1.0, 2.0, 5.0, 10.0):
        if 2 * half / (tile * step) <= 20:
            tile *= step
            break
    n = int(np.ceil(2 * half / tile))
    start = np.floor((centre[:2] - half) / tile) * tile
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    x0, y0 = start[0] + i.reshape(-1) * tile, start[1] + j.reshape(-1) * tile
    quads = np.stack([np.stack([x0, y0], 1), np.stack([x0 + tile, y0], 1), np.stack([x0 + tile, y0 + tile], 1),
                      np.stack([x0, y0 + tile], 1)], axis=1).reshape(-1, 2)
    vertices = np.column_stack([quads, np.full(len(quads), height)])
    k = 4 * np.arange(n * n)[:, None]
    faces = np.concatenate([k + np.array([0, 1, 2]), k + np.array([0, 2, 3])])
    light = ((i + j).reshape(-1) % 2 == 0)
    shade = np.where(np.repeat(light, 4), 0.86, 0.72)
    colours = np.repeat(shade[:, None], 3, axis=1)
    normals = np.tile([0.0, 0.0, 1.0], (len(vertices), 1))
    return NormalMesh(vertices, faces, normals, colours), tile


# ---------------------------------------------------------------------- which geometry
def visual_geometry(robot: Robot, meshes: MeshKind = "visual") -> pin.GeometryModel:
    """The URDF's visual (or collision) geometry; a drawing of the kinematic tree if it has none.

    Missing mesh files give a warning that names them and the drawing instead. Raises ConfigError (``meshes``
    other than "visual" or "collision").
    """
    if meshes not in ("visual", "collision"):
        raise ConfigError("meshes", meshes, "'visual' or 'collision'")
    kind = pin.GeometryType.VISUAL if meshes == "visual" else pin.GeometryType.COLLISION
    if robot.urdf_xml is not None:
        missing = [name for name in mesh_files(robot.urdf_xml) if resolve(name, robot.package_dirs) is None]
        if missing:
            warnings.warn(
                f"robot {robot.name!r}: mesh files not found, drawing its kinematic tree instead: "
                + ", ".join(missing[:10]),
                stacklevel=3,
            )
        else:
            dirs = list(robot.package_dirs)
            geometry = pin.buildGeomFromUrdfString(robot.model, robot.urdf_xml, kind, package_dirs=dirs)
            if len(geometry.geometryObjects) > 0:
                return geometry
    return skeleton(robot)


def mesh_files(urdf_xml: str) -> list[str]:
    """The mesh file names a URDF refers to, in order, without repeats."""
    return list(dict.fromkeys(re.findall(r'<mesh[^>]*filename="([^"]+)"', urdf_xml)))


def resolve(name: str, package_dirs: tuple[str, ...]) -> Path | None:
    """The file a URDF mesh name (``package://``, ``file://`` or a path) points to, or None."""
    if name.startswith("package://"):
        rest = name[len("package://") :]
        for d in package_dirs:
            if (Path(d) / rest).is_file():
                return Path(d) / rest
        return None
    path = Path(name.removeprefix("file://"))
    return path if path.is_file() else None


def skeleton(robot: Robot, radius: float = 0.03) -> pin.GeometryModel:
    """Spheres at the joints and cylinders along the links, of ``radius`` [m], from the kinematic tree alone."""
    model = robot.model
    geometry = pin.GeometryModel()
    for j in range(1, model.njoints):
        geometry.addGeometryObject(pin.GeometryObject(f"joint_{j}", j, pin.SE3.Identity(), coal.Sphere(1.3 * radius)))
        children = [c for c in range(j + 1, model.njoints) if model.parents[c] == j]
        ends = [model.jointPlacements[c].translation for c in children]
        if not children:  # the last link: up to its farthest frame
            frames = [f for f in model.frames if f.parentJoint == j]
            ends = [max((f.placement.translation for f in frames), key=np.linalg.norm, default=np.zeros(3))]
        for k, end in enumerate(ends):
            length = float(np.linalg.norm(end))
            if length < 1e-6:
                continue
            axis = end / length
            rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
            placement = pin.SE3(rot, 0.5 * end)
            geometry.addGeometryObject(
                pin.GeometryObject(f"link_{j}_{k}", j, placement, coal.Cylinder(radius, length))
            )
    return geometry
