"""Write the cell's URDF files from the KUKA KR 16-2 data and the cell layout.

The floor robot (FR, camera platform) and the gantry robot (GR, operation robot)
share the same arm, so the arm is written once here and emitted into both files.
Run ``python robots/generate_urdfs.py`` after changing a dimension; a test checks
that the committed files match this script's output.

Arm data: ROS-Industrial ``kuka_kr16_support`` (kr16_2_macro.xacro) and KUKA's KR 16-2
data sheet (axis ranges and speeds). Geometry is primitive boxes, cylinders and spheres sized
from KUKA's data sheet (approximate envelopes, slightly generous for collision).
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEG = math.pi / 180.0

# (name, parent origin xyz [m], axis, lower [deg], upper [deg], max speed [deg/s])
KR16_JOINTS = [
    ("a1", (0.0, 0.0, 0.675), (0, 0, -1), -185.0, 185.0, 156.0),
    ("a2", (0.26, 0.0, 0.0), (0, 1, 0), -155.0, 35.0, 156.0),
    ("a3", (0.68, 0.0, 0.0), (0, 1, 0), -130.0, 154.0, 156.0),
    ("a4", (0.67, 0.0, -0.035), (-1, 0, 0), -350.0, 350.0, 330.0),
    ("a5", (0.0, 0.0, 0.0), (0, 1, 0), -130.0, 130.0, 330.0),
    ("a6", (0.0, 0.0, 0.0), (-1, 0, 0), -350.0, 350.0, 615.0),
]
KR16_EFFORT = [600.0, 600.0, 300.0, 100.0, 100.0, 60.0]  # [N m], nominal, unused by control

# One primitive per link (kind, size, origin xyz, origin rpy), in the link frame at q = 0.
KR16_GEOMETRY = {
    "base_link": ("cylinder", (0.22, 0.30), (0.0, 0.0, 0.15), (0, 0, 0)),
    "link_1": ("box", (0.55, 0.40, 0.40), (0.075, 0.0, -0.12), (0, 0, 0)),
    "link_2": ("box", (0.84, 0.20, 0.22), (0.34, 0.0, 0.0), (0, 0, 0)),
    "link_3": ("box", (0.84, 0.18, 0.20), (0.27, 0.0, -0.02), (0, 0, 0)),
    "link_5": ("sphere", (0.075,), (0.0, 0.0, 0.0), (0, 0, 0)),
    "link_6": ("cylinder", (0.05, 0.158), (0.079, 0.0, 0.0), (0, math.pi / 2, 0)),
}
ORANGE = (0.96, 0.45, 0.05, 1.0)
GREY = (0.35, 0.35, 0.38, 1.0)
STEEL = (0.6, 0.62, 0.66, 1.0)


def _fmt(values) -> str:
    return " ".join(f"{v:.15g}" for v in values)


def _shape(kind: str, size) -> str:
    if kind == "box":
        return f'<box size="{_fmt(size)}"/>'
    if kind == "cylinder":
        return f'<cylinder radius="{size[0]:.15g}" length="{size[1]:.15g}"/>'
    if kind == "sphere":
        return f'<sphere radius="{size[0]:.15g}"/>'
    raise ValueError(kind)


def _link(name: str, geometry=None, material: str = "orange", collide: bool = True) -> str:
    if geometry is None:
        return f'  <link name="{name}"/>\n'
    kind, size, xyz, rpy = geometry
    origin = f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>'
    shape = _shape(kind, size)
    body = (
        f'    <visual>{origin}<geometry>{shape}</geometry>'
        f'<material name="{material}"/></visual>\n'
    )
    if collide:
        body += f"    <collision>{origin}<geometry>{shape}</geometry></collision>\n"
    return f'  <link name="{name}">\n{body}  </link>\n'


def _fixed(name: str, parent: str, child: str, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    return (
        f'  <joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/></joint>\n'
    )


def _materials() -> str:
    colours = {"orange": ORANGE, "grey": GREY, "steel": STEEL, "black": (0.08, 0.08, 0.1, 1)}
    return "".join(
        f'  <material name="{n}"><color rgba="{_fmt(c)}"/></material>\n'
        for n, c in colours.items()
    )


def kr16_arm(prefix: str) -> str:
    """The six-axis KR 16-2 arm from ``{prefix}base_link`` to ``{prefix}flange``."""
    out = _link(f"{prefix}base_link", KR16_GEOMETRY["base_link"], "grey")
    parent = f"{prefix}base_link"
    for i, (name, xyz, axis, lo, hi, speed) in enumerate(KR16_JOINTS):
        child = f"{prefix}link_{i + 1}"
        out += _link(child, KR16_GEOMETRY.get(f"link_{i + 1}"))
        out += (
            f'  <joint name="{prefix}{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{_fmt(xyz)}" rpy="0 0 0"/>'
            f'<axis xyz="{_fmt(axis)}"/><limit lower="{lo * DEG:.15g}" upper="{hi * DEG:.15g}" '
            f'effort="{KR16_EFFORT[i]:g}" velocity="{speed * DEG:.15g}"/></joint>\n'
        )
        parent = child
    out += _link(f"{prefix}flange")
    out += _fixed(f"{prefix}a6_flange", parent, f"{prefix}flange", (0.158, 0, 0), (0, math.pi / 2, 0))
    return out


def floor_robot() -> str:
    """URDF of the FR: a KR 16-2 on the floor with a stereo camera on its flange."""
    body = kr16_arm("fr_")
    # Stereo camera body: baseline 0.26 m along the camera's x axis (the flange's -y).
    body += _link("camera_body", ("box", (0.10, 0.26, 0.09), (0.0, 0.0, 0.045), (0, 0, 0)), "black")
    body += _fixed("flange_camera_body", "fr_flange", "camera_body", (0.0, 0.0, 0.015))
    # Optical frame: +Z optical axis (= flange z), +X right, +Y down (= flange x at q = 0).
    body += _link("camera")
    body += _fixed("camera_body_camera", "camera_body", "camera", (0.0, 0.0, 0.095), (0, 0, -math.pi / 2))
    return f'<?xml version="1.0"?>\n<robot name="floor_robot">\n{_materials()}{body}</robot>\n'


def gantry_robot(stroke_x=(0.3, 2.2), stroke_y=(-1.2, 1.2), stroke_z=(0.0, 1.5),
                 speed=0.6, height=3.3) -> str:
    """URDF of the GR: a KR 16-2 hanging from a 3-axis gantry (x, y, z down), ending in ``tool``."""
    out = _link("gantry_root")
    out += _link("gantry_bridge", ("box", (0.25, 3.2, 0.25), (0, 0, 0.2), (0, 0, 0)), "steel", False)
    out += (
        '  <joint name="gantry_x" type="prismatic"><parent link="gantry_root"/>'
        f'<child link="gantry_bridge"/><origin xyz="0 0 {height:g}" rpy="0 0 0"/>'
        f'<axis xyz="1 0 0"/><limit lower="{stroke_x[0]:g}" upper="{stroke_x[1]:g}" '
        f'effort="2000" velocity="{speed:g}"/></joint>\n'
    )
    out += _link("gantry_carriage", ("box", (0.40, 0.40, 0.20), (0, 0, 0), (0, 0, 0)), "steel", False)
    out += (
        '  <joint name="gantry_y" type="prismatic"><parent link="gantry_bridge"/>'
        '<child link="gantry_carriage"/><origin xyz="0 0 0" rpy="0 0 0"/>'
        f'<axis xyz="0 1 0"/><limit lower="{stroke_y[0]:g}" upper="{stroke_y[1]:g}" '
        f'effort="2000" velocity="{speed:g}"/></joint>\n'
    )
    # The telescopic column: its frame is at its lower end, the body reaches up from there.
    out += _link("gantry_column", ("box", (0.22, 0.22, 1.3), (0, 0, 0.65), (0, 0, 0)), "steel")
    out += (
        '  <joint name="gantry_z" type="prismatic"><parent link="gantry_carriage"/>'
        '<child link="gantry_column"/><origin xyz="0 0 0" rpy="0 0 0"/>'
        f'<axis xyz="0 0 -1"/><limit lower="{stroke_z[0]:g}" upper="{stroke_z[1]:g}" '
        f'effort="2000" velocity="{speed:g}"/></joint>\n'
    )
    out += kr16_arm("gr_")
    out += _fixed("gantry_column_gr_base", "gantry_column", "gr_base_link", rpy=(math.pi, 0, 0))
    # Tool changer plate; the tool frame's placement is set from the selected tool's TCP.
    out += _link("tool_changer", ("cylinder", (0.07, 0.04), (0, 0, 0.02), (0, 0, 0)), "grey")
    out += _fixed("flange_tool_changer", "gr_flange", "tool_changer")
    out += _link("tool")
    out += _fixed("tool_changer_tool", "tool_changer", "tool", (0.0, 0.0, 0.04))
    return f'<?xml version="1.0"?>\n<robot name="gantry_robot">\n{_materials()}{out}</robot>\n'


# The process structure (world frame of the structure: its front-left floor corner is not
# special; the cell file places the structure's origin). (name, kind, size, xyz, rpy, material)
STRUCTURE_PARTS = [
    ("skid", "box", (0.90, 1.80, 0.20), (0.40, 0.0, 0.10), (0, 0, 0), "grey"),
    ("back_wall", "box", (0.06, 1.80, 1.60), (0.80, 0.0, 1.00), (0, 0, 0), "grey"),
    ("column_left", "cylinder", (0.08, 1.50), (0.15, -0.70, 0.95), (0, 0, 0), "steel"),
    ("column_right", "cylinder", (0.08, 1.50), (0.15, 0.70, 0.95), (0, 0, 0), "steel"),
    ("pipe_low", "cylinder", (0.10, 1.40), (0.10, 0.0, 0.80), (math.pi / 2, 0, 0), "steel"),
    ("pipe_high", "cylinder", (0.07, 1.40), (0.20, 0.0, 1.30), (math.pi / 2, 0, 0), "steel"),
    ("valve_1_body", "box", (0.22, 0.16, 0.26), (0.04, -0.30, 0.80), (0, 0, 0), "orange"),
    ("valve_1_wheel", "cylinder", (0.12, 0.03), (-0.10, -0.30, 0.80), (0, math.pi / 2, 0), "black"),
    ("valve_2_body", "box", (0.22, 0.16, 0.26), (0.04, 0.35, 0.80), (0, 0, 0), "orange"),
    ("valve_2_wheel", "cylinder", (0.12, 0.03), (-0.10, 0.35, 0.80), (0, math.pi / 2, 0), "black"),
    ("gauge_panel", "box", (0.04, 0.50, 0.26), (0.12, 0.0, 1.07), (0, 0, 0), "grey"),
    ("gauge_1", "cylinder", (0.05, 0.03), (0.085, -0.12, 1.07), (0, math.pi / 2, 0), "black"),
    ("gauge_2", "cylinder", (0.05, 0.03), (0.085, 0.12, 1.07), (0, math.pi / 2, 0), "black"),
]


def structure() -> str:
    """URDF of the process structure: fixed pipes, valves and a gauge panel."""
    out = _link("structure")
    for name, kind, size, xyz, rpy, material in STRUCTURE_PARTS:
        out += _link(name, (kind, size, (0, 0, 0), (0, 0, 0)), material)
        out += _fixed(f"structure_{name}", "structure", name, xyz, rpy)
    return f'<?xml version="1.0"?>\n<robot name="process_structure">\n{_materials()}{out}</robot>\n'


FILES = {
    "floor_robot.urdf": floor_robot,
    "gantry_robot.urdf": gantry_robot,
    "process_structure.urdf": structure,
}


def main() -> None:
    """Write every URDF next to this script."""
    for name, build in FILES.items():
        (HERE / name).write_text(build())
        print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main()
