"""Meshes that light: normals computed for any mesh (the UR5's STL files have none), decimation to the
triangle budget, every primitive drawn, scale and URDF colours kept, the floor's tiles."""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import piecewise_adaptive as pa
from piecewise_adaptive.viz import meshes as vm


def _cube() -> tuple[np.ndarray, np.ndarray]:
    v = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


def _sphere(n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    v, f = vm.capsule_mesh(1.0, 0.0, segments=n)
    return v, f


def _edges_shared_twice(faces: np.ndarray) -> bool:
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def test_a_cube_gets_flat_faces_and_outward_unit_normals() -> None:
    v, f, n = vm.crease_normals(*_cube())
    assert len(v) == 24  # every corner of a cube is a crease: 3 vertices per corner, one per face
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    centres = v[f].mean(axis=1) - 0.5
    assert np.all(np.einsum("ij,ij->i", n[f[:, 0]], centres) > 0)  # outward
    assert np.allclose(np.abs(n).max(axis=1), 1.0)  # axis-aligned: flat faces


def test_a_smooth_surface_keeps_shared_vertices() -> None:
    v, f = _sphere()
    out_v, _, n = vm.crease_normals(v, f)
    assert len(out_v) == len(v)  # no crease on a sphere: nothing split
    assert np.allclose(np.einsum("ij,ij->i", n, out_v / np.linalg.norm(out_v, axis=1, keepdims=True)), 1.0, atol=0.02)


def test_weld_merges_duplicates_and_drops_collapsed_faces() -> None:
    v, f = _cube()
    soup = v[f].reshape(-1, 3)  # as an STL file stores it: three vertices per triangle
    faces = np.arange(len(soup)).reshape(-1, 3)
    faces = np.vstack([faces, [[0, 0, 1]]])
    welded_v, welded_f = vm.weld(soup, faces)
    assert len(welded_v) == 8
    assert len(welded_f) == 12
    assert _edges_shared_twice(welded_f)


def test_decimation_meets_the_budget_and_keeps_the_shape() -> None:
    v, f = _sphere(120)
    assert len(f) > 3000
    dv, df = vm.decimate(v, f, 800)
    assert 400 <= len(df) <= 800
    radius = np.linalg.norm(dv, axis=1)
    assert np.allclose(radius, 1.0, atol=0.05)  # on the sphere still
    _, same_f = vm.decimate(v, f, 10 * len(f))
    assert same_f is f


def test_the_ur5_collision_meshes_get_normals(ur5: pa.Robot) -> None:
    parts = vm.parts(vm.visual_geometry(ur5, "collision"))
    meshes = [p for p in parts if isinstance(p.geometry, vm.NormalMesh)]
    assert len(meshes) == 7
    for part in meshes:
        lengths = np.linalg.norm(part.geometry.normals.astype(float) / 127.0, axis=1)
        assert np.all(lengths > 0.95), part.name  # the files' own normals are all zero


@pytest.mark.slow
def test_visual_meshes_are_decimated_to_the_budget(ur5: pa.Robot) -> None:
    parts = vm.parts(vm.visual_geometry(ur5, "visual"))
    total = sum(p.triangles for p in parts)
    assert 0.5 * vm.ARM_TRIANGLES < total <= 1.02 * vm.ARM_TRIANGLES  # from 95 k; measured 39 990
    packed = sum(len(umsgpack.packb(p.geometry.lower(None))) for p in parts)
    assert packed < 1.2e6  # measured 0.79 MB


def test_every_primitive_is_drawn_with_its_axis_and_size(two_link: pa.Robot) -> None:
    geometry = pin.GeometryModel()
    shapes = {"box": coal.Box(0.2, 0.4, 0.6), "sphere": coal.Sphere(0.1), "cylinder": coal.Cylinder(0.05, 0.5),
              "cone": coal.Cone(0.05, 0.3), "capsule": coal.Capsule(0.05, 0.4),
              "ellipsoid": coal.Ellipsoid(0.1, 0.2, 0.3)}
    for name, shape in shapes.items():
        geometry.addGeometryObject(pin.GeometryObject(name, 1, pin.SE3.Identity(), shape))
    parts = {p.name: p for p in vm.parts(geometry)}
    assert sorted(parts) == sorted(shapes)
    assert np.allclose(np.ptp(parts["box"].corners, axis=0), [0.2, 0.4, 0.6])
    assert np.allclose(np.ptp(parts["cylinder"].corners, axis=0), [0.1, 0.1, 0.5])
    assert np.allclose(np.ptp(parts["capsule"].corners, axis=0), [0.1, 0.1, 0.5], atol=1e-3)
    cylinder = parts["cylinder"].geometry
    axis = cylinder.intrinsic_transform()[:3, :3] @ np.array([0.0, 1.0, 0.0])  # three.js's cylinder axis
    assert np.allclose(axis, [0.0, 0.0, 1.0])  # turned onto coal's
    assert cylinder.lower(None)["height"] == pytest.approx(0.5)
    assert parts["cone"].geometry.lower(None)["radiusTop"] == 0.0
    assert _edges_shared_twice(vm.capsule_mesh(0.05, 0.4)[1])  # closed


def test_mesh_scale_and_urdf_colour_are_kept(tmp_path: Path, ur5: pa.Robot) -> None:
    stl = vm.resolve("package://example-robot-data/robots/ur_description/meshes/ur5/collision/wrist3.stl",
                     ur5.package_dirs)
    assert stl is not None
    text = (Path(pa.__file__).parent / "urdf" / "two_link_planar.urdf").read_text()
    urdf = tmp_path / "arm.urdf"
    mesh = f'<geometry><mesh filename="{stl}" scale="{{s}} {{s}} {{s}}"/></geometry>'
    tinted = mesh + '<material name="teal"><color rgba="0 0.5 0.5 1"/></material>'
    first = text.replace('<geometry><cylinder radius="0.04" length="1.0"/></geometry>', "@", 1)
    urdf.write_text(first.replace("@", tinted.format(s=2), 1))
    scaled = vm.parts(vm.visual_geometry(pa.Robot.from_urdf(urdf)))
    urdf.write_text(first.replace("@", mesh.format(s=1), 1))
    plain = vm.parts(vm.visual_geometry(pa.Robot.from_urdf(urdf)))
    assert np.allclose(np.ptp(scaled[0].corners, axis=0), 2 * np.ptp(plain[0].corners, axis=0))
    assert np.allclose(scaled[0].colour, [0.0, 0.5, 0.5, 1.0])
    assert np.allclose(plain[0].colour, vm.DEFAULT_COLOUR)


def test_normal_mesh_lowers_to_compact_typed_arrays() -> None:
    v, f, n = vm.crease_normals(*_sphere())
    data = vm.NormalMesh(v, f, n).lower(None)["data"]
    assert isinstance(data, dict)
    attributes = data["attributes"]
    assert attributes["normal"]["type"] == "Int8Array"
    assert attributes["normal"]["normalized"] is True
    assert data["index"]["type"] == "Uint16Array"
    assert len(attributes["position"]["array"].data) == 12 * len(v)
    assert len(data["index"]["array"].data) == 2 * 3 * len(f)


def test_floor_tiles_cover_the_square_with_a_round_size() -> None:
    mesh, tile = vm.floor(np.array([0.3, -0.2, 0.5]), 1.0, -0.01)
    assert tile in (0.1, 0.2, 0.5)
    n = 2.0 / tile
    assert 8 <= n <= 20
    assert mesh.vertices[:, 2].min() == pytest.approx(-0.01)
    assert mesh.vertices[:, 0].min() <= 0.3 - 1.0 + 1e-6
    assert mesh.vertices[:, 0].max() >= 0.3 + 1.0 - 1e-6
    assert np.all(mesh.normals[:, 2] == 127)
    assert mesh.colours is not None
    assert len(np.unique(mesh.colours[:, 0])) == 2  # checkered


def test_missing_meshes_are_named_in_a_warning(tmp_path: Path) -> None:
    text = (Path(pa.__file__).parent / "urdf" / "two_link_planar.urdf").read_text()
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text.replace('<geometry><cylinder radius="0.04" length="1.0"/></geometry>',
                                 '<geometry><mesh filename="file:///nowhere/link.dae"/></geometry>'))
    with pytest.warns(UserWarning, match="nowhere/link.dae"):
        geometry = vm.visual_geometry(pa.Robot.from_urdf(urdf))
    assert all(isinstance(o.geometry, coal.Sphere | coal.Cylinder) for o in geometry.geometryObjects)
    with pytest.raises(pa.ConfigError):
        vm.visual_geometry(pa.Robot.from_urdf(urdf), "shiny")  # type: ignore[arg-type]
