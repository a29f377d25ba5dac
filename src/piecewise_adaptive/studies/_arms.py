"""Arms the studies write themselves: serial chains of rods, as URDF text."""

from __future__ import annotations

from collections.abc import Sequence


def rod_arm_urdf(name: str, axes: Sequence[str], lengths: Sequence[float], masses: Sequence[float], *,
                 effort: float, spin: float, tool: str) -> str:
    """A chain of revolute joints (range ±3 rad, 3 rad/s, ``effort`` [N·m]) about ``axes``, link k a rod of
    ``lengths[k]`` [m] and ``masses[k]`` [kg] along z with I_zz = ``spin`` × its mass [kg·m²], on a 5 kg base;
    a fixed frame ``tool`` at the last link's end."""
    parts = [f'<robot name="{name}">', '<link name="base"><inertial><mass value="5"/>'
             '<inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>']
    parent, z = "base", 0.1
    for k, (axis, length, m) in enumerate(zip(axes, lengths, masses, strict=True)):
        rod = m * length**2 / 12.0 + 1e-4
        parts.append(f'<link name="link{k + 1}"><inertial><origin xyz="0 0 {length / 2:.6g}"/><mass value="{m:g}"/>'
                     f'<inertia ixx="{rod:.6g}" iyy="{rod:.6g}" izz="{spin * m:.6g}" ixy="0" ixz="0" iyz="0"/>'
                     '</inertial></link>')
        parts.append(f'<joint name="joint{k + 1}" type="revolute"><parent link="{parent}"/><child link="link{k + 1}"/>'
                     f'<origin xyz="0 0 {z:.6g}"/><axis xyz="{axis}"/>'
                     f'<limit lower="-3.0" upper="3.0" effort="{effort:g}" velocity="3"/></joint>')
        parent, z = f"link{k + 1}", length
    parts += [f'<link name="{tool}"/>', f'<joint name="{tool}_joint" type="fixed"><parent link="{parent}"/>'
              f'<child link="{tool}"/><origin xyz="0 0 {z:.6g}"/></joint>', "</robot>"]
    return "\n".join(parts)
