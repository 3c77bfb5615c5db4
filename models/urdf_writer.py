"""RobotDescription -> URDF text (visual geometry only: the controller needs no collisions)."""

from __future__ import annotations

from models.description import Geom, RobotDescription
from models.xmlfmt import num, nums


def _geometry(g: Geom) -> str:
    if g.kind == "box":
        return f'<box size="{nums(g.size)}"/>'
    if g.kind == "cylinder":
        return f'<cylinder radius="{num(g.size[0])}" length="{num(g.size[1])}"/>'
    if g.kind == "sphere":
        return f'<sphere radius="{num(g.size[0])}"/>'
    raise ValueError(f"geom kind {g.kind!r} is not box, cylinder or sphere")


def to_urdf(desc: RobotDescription, header: str) -> str:
    """The URDF of `desc`; `header` is an XML comment put at the top (what made the file)."""
    desc.validate()
    out = ['<?xml version="1.0"?>', f"<!-- {header} -->", f'<robot name="{desc.name}">']
    for link in desc.links:
        out.append(f'  <link name="{link.name}">')
        if link.mass > 0:
            I = link.inertia
            out += [
                "    <inertial>",
                f'      <origin xyz="{nums(link.com)}" rpy="0 0 0"/>',
                f'      <mass value="{num(link.mass)}"/>',
                f'      <inertia ixx="{num(I[0][0])}" ixy="{num(I[0][1])}" ixz="{num(I[0][2])}"'
                f' iyy="{num(I[1][1])}" iyz="{num(I[1][2])}" izz="{num(I[2][2])}"/>',
                "    </inertial>",
            ]
        for g in link.geoms:
            out += [
                "    <visual>",
                f'      <origin xyz="{nums(g.xyz)}" rpy="0 0 0"/>',
                f"      <geometry>{_geometry(g)}</geometry>",
                "    </visual>",
            ]
        out.append("  </link>")
    for j in desc.joints:
        out.append(f'  <joint name="{j.name}" type="{j.kind}">')
        out.append(f'    <parent link="{j.parent}"/>')
        out.append(f'    <child link="{j.child}"/>')
        out.append(f'    <origin xyz="{nums(j.xyz)}" rpy="{nums(j.rpy)}"/>')
        if j.kind == "revolute":
            out.append(f'    <axis xyz="{nums(j.axis)}"/>')
            out.append(
                f'    <limit lower="{num(j.lower)}" upper="{num(j.upper)}"'
                f' effort="{num(j.effort)}" velocity="{num(j.velocity)}"/>'
            )
            out.append(f'    <dynamics damping="{num(j.damping)}" friction="{num(j.friction)}"/>')
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"
