"""Small builders shared by the tests: shortened bundled scenarios."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

import piecewise_adaptive as pa


def shortened(
    name: str,
    *,
    period: float,
    duration: float,
    dt: float = 1e-3,
    integrator: str = "rk45",
    **controller: object,
) -> pa.Scenario:
    """A bundled scenario with a faster periodic schedule, a shorter run and controller overrides."""
    sc = pa.load_scenario(name)
    assert isinstance(sc.schedule, pa.PeriodicSchedule)
    settings = dataclasses.replace(sc.controller, **controller)  # type: ignore[arg-type]
    return dataclasses.replace(
        sc,
        controller=settings,
        schedule=pa.PeriodicSchedule(sc.schedule.sequence, period),
        simulation=pa.SimulationSettings(dt=dt, duration=duration, integrator=integrator),  # type: ignore[arg-type]
    )


def segments(result: pa.Result) -> list[tuple[int, int]]:
    """[i0, i1) index ranges of the logged samples of each visit (the last sample ends the run)."""
    return result.segments()


def arm_urdf(
    joints: int = 3,
    *,
    name: str = "own_arm",
    axes: tuple[str, ...] = ("0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "0 0 1", "0 1 0"),
    lengths: tuple[float, ...] = (0.3, 0.4, 0.35, 0.1, 0.1, 0.08, 0.06),
    masses: tuple[float, ...] = (4.0, 3.0, 2.0, 1.0, 0.8, 0.5, 0.3),
    prismatic: tuple[int, ...] = (),
    link_inertia: dict[int, str] | None = None,
    extra: str = "",
    tool: bool = True,
    joint_type: dict[int, str] | None = None,
) -> str:
    """A serial arm of our own as URDF text: link k is a rod of ``lengths[k]`` [m] and ``masses[k]`` [kg]
    along z, joint k turns about ``axes[k]`` (slides, for an index in ``prismatic``); ``link_inertia``
    replaces a link's <inertia .../> element, ``joint_type`` a joint's type, ``extra`` is appended."""
    parts = [f'<robot name="{name}">', '<link name="base"><inertial><mass value="5"/>'
             '<inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>']
    parent, z = "base", 0.1
    for k in range(joints):
        m, length = masses[k % len(masses)], lengths[k % len(lengths)]
        i_rod = m * length**2 / 12.0 + 1e-4
        inertia = (link_inertia or {}).get(
            k, f'<inertia ixx="{i_rod:.6g}" iyy="{i_rod:.6g}" izz="{1e-3 * m:.6g}" ixy="0" ixz="0" iyz="0"/>')
        kind = (joint_type or {}).get(k, "prismatic" if k in prismatic else "revolute")
        limit = '<limit lower="-0.2" upper="0.2" effort="200" velocity="1"/>' if kind == "prismatic" else \
            '<limit lower="-3.0" upper="3.0" effort="150" velocity="3"/>'
        parts.append(f'<link name="link{k + 1}"><inertial><origin xyz="0 0 {length / 2:.6g}"/><mass value="{m}"/>'
                     f'{inertia}</inertial></link>')
        parts.append(f'<joint name="joint{k + 1}" type="{kind}"><parent link="{parent}"/><child link="link{k + 1}"/>'
                     f'<origin xyz="0 0 {z:.6g}"/><axis xyz="{axes[k % len(axes)]}"/>{limit}</joint>')
        parent, z = f"link{k + 1}", length
    if tool:
        parts.append('<link name="flange"/>')
        parts.append(f'<joint name="flange_joint" type="fixed"><parent link="{parent}"/><child link="flange"/>'
                     f'<origin xyz="0 0 {z:.6g}"/></joint>')
    parts.append(extra)
    parts.append("</robot>")
    return "\n".join(parts)


def three_payload_arm(kind: str, base: Path, learning: str = "concurrent", duration: float = 27.0
                      ) -> pa.Scenario:
    """An arm of our own, 7 joints, carrying three different payloads in turn, 3 s each (the default 27 s: three
    visits of each)."""
    (base / "own7.urdf").write_text(arm_urdf(7, masses=(5.0, 4.0, 3.0, 1.5, 1.0, 0.6, 0.4)))
    return pa.Scenario.from_dict({
        "robot": {"urdf": "own7.urdf"},
        "modes": [{"name": "part", "payloads": [{"mass": 1.0, "com": [0, 0, 0.05]}]},
                  {"name": "heavy", "payloads": [{"mass": 2.5, "com": [0.03, 0, 0.08]}]},
                  {"name": "tool", "payloads": [{"mass": 0.6, "com": [0, 0.05, 0.12],
                                                 "inertia": [0.002, 0.003, 0.001]}]}],
        "schedule": {"kind": "periodic", "sequence": ["part", "heavy", "tool"], "period": 3.0},
        "reference": {"kind": "fourier", "base_frequency": 0.25, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": kind, "learning": learning},
        "simulation": {"duration": duration},
    }, base)


def friction_arm() -> tuple[pa.Robot, dict[str, pa.Robot]]:
    """The UR5 with viscous and Coulomb friction in its model, and its modes: empty and a 2 kg part."""
    arm = pa.Robot.from_example("ur5", friction=True)
    theta = arm.parameters()
    assert arm.layout.viscous is not None
    assert arm.layout.coulomb is not None
    theta[arm.layout.viscous], theta[arm.layout.coulomb] = np.linspace(0.5, 1.0, 6), np.linspace(1.5, 0.4, 6)
    arm = arm.with_parameters(theta)
    return arm, {"empty": arm, "part": arm.with_payload(2.0, [0.0, 0.0, 0.1])}


def sample_data(m: int = 41, n: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 2.0, m)
    q = np.stack([0.4 * np.sin(2.0 * t + j) for j in range(n)], axis=1)
    v = np.stack([0.8 * np.cos(2.0 * t + j) for j in range(n)], axis=1)
    return t, q, v, -4.0 * q


def write_csv(path: Path, columns: list[np.ndarray], header: str | None = None) -> Path:
    data = np.column_stack(columns)
    lines = [] if header is None else [header]
    lines += [",".join(repr(float(x)) for x in row) for row in data]
    path.write_text("\n".join(lines) + "\n")
    return path


# ---------------------------------------------------------------- random arms for the property tests (Hypothesis)
@dataclasses.dataclass(frozen=True)
class Body:
    """One link of a random tree: its joint to ``parent`` and its inertial (None: a massless link)."""

    name: str
    parent: str
    joint: str  # revolute, continuous, prismatic or fixed
    axis: tuple[float, float, float]
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    mass: float | None
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]  # ixx ixy ixz iyy iyz izz about the com, link axes


@dataclasses.dataclass(frozen=True)
class Tree:
    bodies: tuple[Body, ...]

    @property
    def moving(self) -> list[Body]:
        return [b for b in self.bodies if b.joint != "fixed"]

    def urdf(self, extra: str = "", replace: dict[str, Body] | None = None) -> str:
        """The URDF text; ``extra`` is appended, ``replace`` swaps links by name."""
        parts = ['<robot name="random_arm">', '<link name="base"/>']
        for body in self.bodies:
            b = (replace or {}).get(body.name, body)
            inertial = "" if b.mass is None else (
                f'<inertial><origin xyz="{_f(b.com)}" rpy="0 0 0"/><mass value="{b.mass!r}"/>'
                '<inertia ixx="{!r}" ixy="{!r}" ixz="{!r}" iyy="{!r}" iyz="{!r}" izz="{!r}"/></inertial>'.format(
                    *b.inertia))
            parts.append(f'<link name="{b.name}">{inertial}</link>')
            limit = {"revolute": '<limit lower="-2.5" upper="2.5" effort="100" velocity="3"/>',
                     "prismatic": '<limit lower="-0.2" upper="0.2" effort="100" velocity="1"/>'}.get(b.joint, "")
            axis = "" if b.joint == "fixed" else f'<axis xyz="{_f(b.axis)}"/>'
            parts.append(f'<joint name="{b.name}_joint" type="{b.joint}"><parent link="{b.parent}"/>'
                         f'<child link="{b.name}"/><origin xyz="{_f(b.xyz)}" rpy="{_f(b.rpy)}"/>{axis}{limit}</joint>')
        parts += [extra, "</robot>"]
        return "\n".join(parts)


def _f(values: tuple[float, ...]) -> str:
    return " ".join(repr(float(x)) for x in values)


def rotation(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def physical_inertia(second_moments: tuple[float, float, float], rpy: tuple[float, float, float]) -> np.ndarray:
    """A rotated inertia with principal moments (s_y + s_z, s_x + s_z, s_x + s_y): the triangle inequality
    holds for any s >= 0 (it is the inertia of a mass distribution with those second moments)."""
    sx, sy, sz = second_moments
    r = rotation(rpy)
    out: np.ndarray = r @ np.diag([sy + sz, sx + sz, sx + sy]) @ r.T
    return out


def _six(i: np.ndarray) -> tuple[float, float, float, float, float, float]:
    return (float(i[0, 0]), float(i[0, 1]), float(i[0, 2]), float(i[1, 1]), float(i[1, 2]), float(i[2, 2]))


def trees(max_bodies: int = 6):  # type: ignore[no-untyped-def]
    """Hypothesis strategy: serial and branched trees of revolute, continuous, prismatic and fixed joints,
    random axes, placements, masses, centres of mass and physical inertias; at least one moving joint."""
    from hypothesis import strategies as st  # noqa: PLC0415 (the tests that draw trees import Hypothesis anyway)

    unit = st.floats(-1.0, 1.0, allow_nan=False)
    angle = st.floats(-3.1, 3.1, allow_nan=False)
    length = st.floats(-0.4, 0.4, allow_nan=False)

    @st.composite
    def draw_tree(draw):  # type: ignore[no-untyped-def]
        n = draw(st.integers(1, max_bodies))
        bodies: list[Body] = []
        for k in range(n):
            parent = draw(st.sampled_from(["base", *[b.name for b in bodies]]))
            joint = draw(st.sampled_from(["revolute", "continuous", "prismatic", "fixed"]))
            axis = np.array([draw(unit), draw(unit), draw(unit)])
            if np.linalg.norm(axis) < 0.2:
                axis = np.array([0.0, 0.0, 1.0])
            axis = axis / np.linalg.norm(axis)
            massless = joint == "fixed" and draw(st.booleans())
            moments = (draw(st.floats(1e-3, 0.05)), draw(st.floats(1e-3, 0.05)), draw(st.floats(1e-3, 0.05)))
            inertia = physical_inertia(moments, (draw(angle), draw(angle), draw(angle)))
            bodies.append(Body(
                name=f"link{k}", parent=parent, joint=joint, axis=(float(axis[0]), float(axis[1]), float(axis[2])),
                xyz=(draw(length), draw(length), draw(length)), rpy=(draw(angle), draw(angle), draw(angle)),
                mass=None if massless else draw(st.floats(0.1, 5.0)),
                com=(draw(length), draw(length), draw(length)), inertia=_six(inertia)))
        if all(b.joint == "fixed" for b in bodies):
            bodies[0] = dataclasses.replace(bodies[0], joint="revolute", mass=bodies[0].mass or 1.0)
        # a moving joint must move some mass: a massless fixed leaf is fine, a massless moving link gets one
        return Tree(tuple(bodies))

    return draw_tree()


def record_figures(monkeypatch: object) -> list[tuple[object, Path]]:
    """Every matplotlib Figure saved from now on through ``plotting.save`` (by the library, a command or an
    example run in this process), with its path, so that a test can read the data on its axes; the files
    are still written."""
    from piecewise_adaptive import plotting  # noqa: PLC0415
    from piecewise_adaptive.plotting import figures  # noqa: PLC0415

    saved: list[tuple[object, Path]] = []
    original = figures.save

    def save(fig: object, path: object, *args: object, **kwargs: object) -> None:
        saved.append((fig, Path(str(path))))
        original(fig, path, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(figures, "save", save)  # type: ignore[attr-defined]  (what the figures call)
    monkeypatch.setattr(plotting, "save", save)  # type: ignore[attr-defined]  (what callers of pa.plotting call)
    return saved


def bodies_with_spectra(rng: np.random.Generator, spectra: list[list[float]]) -> np.ndarray:
    """Bodies whose pseudo-inertias have exactly these eigenvalues up to rounding, in random orientations (J is
    linear and one-to-one in π, so any symmetric J is a body)."""
    js = []
    for spectrum in spectra:
        basis, _ = np.linalg.qr(rng.normal(size=(4, 4)))
        js.append(basis @ np.diag(spectrum) @ basis.T)
    j = np.array(js)
    return (0.5 * (j + j.transpose(0, 2, 1))).reshape(-1, 16) @ pa.model.consistency._E_PINV_T


def refuse_import(monkeypatch: Any, module: str) -> None:
    """``importlib.import_module(module)`` raises ImportError for the rest of the test (an optional extra missing)."""
    import importlib  # noqa: PLC0415

    real = importlib.import_module

    def refuse(name: str, *args: object) -> object:
        if name == module:
            raise ImportError(f"no {module}")
        return real(name, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(importlib, "import_module", refuse)
