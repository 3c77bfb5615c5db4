"""RobotDescription -> the MJCF <body> tree of the robot.

Links with mass become bodies (joint at the body origin, explicit <inertial>); massless links
hung on fixed joints become sites of their parent body at the same placement, so every URDF
frame has an MJCF site of the same name. Robot geoms are visual only (no contacts, no mass):
contacts are declared by the scene.
"""

from __future__ import annotations

import numpy as np

from models.description import Geom, Joint, RobotDescription, matrix_to_quat, rpy_to_matrix
from models.xmlfmt import num, nums


def _geom(g: Geom, name: str) -> str:
    if g.kind == "box":
        size = nums(np.asarray(g.size) / 2.0)
    elif g.kind == "cylinder":
        size = nums((g.size[0], g.size[1] / 2.0))
    else:
        size = num(g.size[0])
    return (
        f'<geom name="{name}" type="{g.kind}" size="{size}" pos="{nums(g.xyz)}" rgba="{nums(g.rgba)}"'
        ' contype="0" conaffinity="0" mass="0" group="1"/>'
    )


def _placement(j: Joint) -> str:
    quat = matrix_to_quat(rpy_to_matrix(j.rpy))
    text = f'pos="{nums(j.xyz)}"'
    if quat != (1.0, 0.0, 0.0, 0.0):
        text += f' quat="{nums(quat)}"'
    return text


def robot_bodies(desc: RobotDescription, attach, indent: int = 4) -> list[str]:
    """MJCF lines for the robot's root body and everything below it.

    `attach(link_name)` returns extra lines (geoms, sites) the scene puts into a link's body.
    """
    desc.validate()
    pad = " " * indent

    def body(link_name: str, joint: Joint | None, depth: int) -> list[str]:
        link = desc.link(link_name)
        p = pad + "  " * depth
        place = _placement(joint) if joint is not None else 'pos="0 0 0"'
        lines = [f'{p}<body name="{link.name}" {place} gravcomp="1">']
        q = p + "  "
        if joint is not None and joint.kind == "revolute":
            lines.append(
                f'{q}<joint name="{joint.name}" type="hinge" axis="{nums(joint.axis)}"'
                f' range="{num(joint.lower)} {num(joint.upper)}" damping="{num(joint.damping)}"'
                f' frictionloss="{num(joint.friction)}" armature="{num(joint.armature)}" actuatorgravcomp="true"/>'
            )
        I = np.array(link.inertia)
        if link.mass > 0:  # a massless link with children (a URDF's root) is a body without inertial
            lines.append(
                f'{q}<inertial pos="{nums(link.com)}" mass="{num(link.mass)}"'
                f' fullinertia="{nums((I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))}"/>'
            )
        for k, g in enumerate(link.geoms):
            lines.append(q + _geom(g, f"{link.name}_geom{k}"))
        for site in link.sites:
            lines.append(f'{q}<site name="{site}" pos="0 0 0" size="0.005"/>')
        lines += [q + extra for extra in attach(link.name)]
        for child in desc.children(link.name):
            child_link = desc.link(child.child)
            if child_link.mass > 0 or desc.children(child_link.name):
                lines += body(child_link.name, child, depth + 1)
            else:
                if child.kind != "fixed":
                    raise ValueError(f"joint {child.name}: massless leaf {child_link.name} must hang on a fixed joint")
                lines.append(f'{q}<site name="{child_link.name}" {_placement(child)} size="0.005"/>')
        lines.append(f"{p}</body>")
        return lines

    return body(desc.root, None, 0)


def joint_order(desc: RobotDescription) -> list[str]:
    """The revolute joints in the order robot_bodies writes them (MuJoCo's qpos order)."""

    def walk(link: str) -> list[str]:
        out = []
        for j in desc.children(link):
            out += ([j.name] if j.kind == "revolute" else []) + walk(j.child)
        return out

    return walk(desc.root)
