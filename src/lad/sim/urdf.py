"""URDF robot descriptions generated from a wheelchair spec (thesis §3.2.1: "simple files ... listing
dimensions of the wheelchairs which are easily measurable" become the robot model).

The tree has one root, ``base_link``, on the ground midway between the drive wheels (x forward, y left, z up):

- ``base_link`` — the body, as a box over the footprint's bounds (visual, collision, inertial);
- ``left_wheel`` / ``right_wheel`` — continuous joints at ``y = ±wheel_separation / 2``, axle height
  ``wheel_radius``;
- ``front_caster_left`` / ``front_caster_right`` (or ``rear_…`` when the footprint reaches farther
  backwards) — spheres on fixed joints under the far end of the body;
- one link per scanner, named by :func:`scanner_frame`, on a fixed joint at its mount ``(x, y, yaw)``.

Example:
    >>> from lad.sim.spec import get_spec
    >>> xml = wheelchair_urdf(get_spec("arty"))
    >>> xml.startswith('<?xml version="1.0"?>')
    True
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np

from lad.core.errors import SpecError
from lad.sim.scanner import ScannerSpec
from lad.sim.spec import WheelchairSpec

ROOT_LINK = "base_link"
_BODY_CLEARANCE = 0.05  # [m] ground to the underside of the body box
_WHEEL_WIDTH = 0.06  # [m]
_SCANNER_MASS = 0.3  # [kg]
_MASS_PER_AREA = 120.0  # [kg/m²] of footprint: ~90 kg for ARTA, ~55 kg for ARTY


def sanitise_name(name: str) -> str:
    """A URDF/TF-safe name: letters, digits and ``_`` only, not starting with a digit."""
    clean = re.sub(r"[^A-Za-z0-9_]+", "_", name.strip()).strip("_") or "unnamed"
    return f"_{clean}" if clean[0].isdigit() else clean


def scanner_frame(scanner: ScannerSpec) -> str:
    """The TF frame (and URDF link) of a scanner, e.g. ``front_left_laser``."""
    return f"{sanitise_name(scanner.name)}_laser"


def _num(value: float) -> str:
    return f"{float(value):.6g}"


def _xyz_rpy(parent: ET.Element, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=" ".join(map(_num, xyz)), rpy=" ".join(map(_num, rpy)))


def _geometry(parent: ET.Element, kind: str, **dims: float) -> None:
    geometry = ET.SubElement(parent, "geometry")
    if kind == "box":
        ET.SubElement(geometry, "box", size=" ".join(map(_num, dims["size"])))
    else:
        ET.SubElement(geometry, kind, **{k: _num(v) for k, v in dims.items()})


def _inertial(link: ET.Element, mass: float, xyz, ixx: float, iyy: float, izz: float) -> None:
    inertial = ET.SubElement(link, "inertial")
    _xyz_rpy(inertial, xyz)
    ET.SubElement(inertial, "mass", value=_num(mass))
    ET.SubElement(inertial, "inertia", ixx=_num(ixx), ixy="0", ixz="0", iyy=_num(iyy), iyz="0", izz=_num(izz))


def _solid_link(robot: ET.Element, name: str, kind: str, xyz, rpy, mass: float, inertia, material: str,
                **dims) -> ET.Element:
    link = ET.SubElement(robot, "link", name=name)
    for tag in ("visual", "collision"):
        part = ET.SubElement(link, tag)
        _xyz_rpy(part, xyz, rpy)
        _geometry(part, kind, **dims)
        if tag == "visual":
            ET.SubElement(part, "material", name=material)
    _inertial(link, mass, xyz, *inertia)
    return link


def _joint(robot: ET.Element, name: str, kind: str, parent: str, child: str, xyz, rpy=(0.0, 0.0, 0.0),
           axis=None) -> None:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    _xyz_rpy(joint, xyz, rpy)
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=" ".join(map(_num, axis)))


def wheelchair_urdf(spec: WheelchairSpec, *, body_height: float = 0.5, scanner_height: float = 0.3,
                    mass: float | None = None) -> str:
    """A URDF document (XML text) for ``spec``.

    Args:
        spec: the wheelchair.
        body_height: [m] height of the body box above its ground clearance.
        scanner_height: [m] height of every scanner above the ground (specs are planar).
        mass: [kg] of the body; by default proportional to the footprint's area.

    Raises:
        SpecError: a size argument is not positive, or two scanners' sanitised names collide.
    """
    for field, value in (("body_height", body_height), ("scanner_height", scanner_height)):
        if not value > 0:
            raise SpecError("wheelchair_urdf", field, value, "a positive height in metres")
    footprint = spec.footprint
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    size = (hi - lo).tolist() + [body_height]
    centre = ((lo + hi) / 2).tolist() + [_BODY_CLEARANCE + body_height / 2]
    area = float(np.prod(hi - lo))
    mass = _MASS_PER_AREA * area if mass is None else float(mass)
    if not mass > 0:
        raise SpecError("wheelchair_urdf", "mass", mass, "a positive mass in kilograms")

    robot = ET.Element("robot", name=sanitise_name(spec.name))
    for colour, rgba in (("body", "0.2 0.3 0.6 1"), ("rubber", "0.1 0.1 0.1 1"), ("sensor", "0.9 0.5 0.1 1")):
        ET.SubElement(ET.SubElement(robot, "material", name=colour), "color", rgba=rgba)

    sx, sy, sz = size
    _solid_link(robot, ROOT_LINK, "box", centre, (0, 0, 0), mass,
                (mass / 12 * (sy**2 + sz**2), mass / 12 * (sx**2 + sz**2), mass / 12 * (sx**2 + sy**2)),
                "body", size=size)

    r, half = spec.wheel_radius, spec.wheel_separation / 2
    wheel_mass = 4.0
    wheel_inertia = (wheel_mass * (3 * r**2 + _WHEEL_WIDTH**2) / 12, wheel_mass * r**2 / 2,
                     wheel_mass * (3 * r**2 + _WHEEL_WIDTH**2) / 12)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        link = f"{side}_wheel"
        # A URDF cylinder's axis is z; roll it onto the axle (y).
        _solid_link(robot, link, "cylinder", (0, 0, 0), (np.pi / 2, 0, 0), wheel_mass, wheel_inertia,
                    "rubber", radius=r, length=_WHEEL_WIDTH)
        _joint(robot, f"{link}_joint", "continuous", ROOT_LINK, link, (0.0, sign * half, r), axis=(0, 1, 0))

    # Casters under whichever end of the body reaches farther from the drive axle.
    caster_r = min(0.6 * r, 0.075, _BODY_CLEARANCE + body_height / 4)
    end = "front" if hi[0] >= -lo[0] else "rear"
    caster_x = hi[0] - 2 * caster_r if end == "front" else lo[0] + 2 * caster_r
    caster_y = 0.8 * min(hi[1], -lo[1])
    caster_mass = 1.0
    caster_i = 0.4 * caster_mass * caster_r**2
    for side, sign in (("left", 1.0), ("right", -1.0)):
        link = f"{end}_caster_{side}"
        _solid_link(robot, link, "sphere", (0, 0, 0), (0, 0, 0), caster_mass, (caster_i,) * 3, "rubber",
                    radius=caster_r)
        _joint(robot, f"{link}_joint", "fixed", ROOT_LINK, link, (caster_x, sign * caster_y, caster_r))

    names = {ROOT_LINK, "left_wheel", "right_wheel", f"{end}_caster_left", f"{end}_caster_right"}
    for i, scanner in enumerate(spec.scanners):
        link = scanner_frame(scanner)
        if link in names:
            raise SpecError(f"WheelchairSpec {spec.name!r}", f"scanners[{i}].name", scanner.name,
                            "a name that stays unique once reduced to letters, digits and '_'")
        names.add(link)
        sensor_i = _SCANNER_MASS * 0.03**2 / 2
        _solid_link(robot, link, "cylinder", (0, 0, 0), (0, 0, 0), _SCANNER_MASS, (sensor_i,) * 3, "sensor",
                    radius=0.03, length=0.05)
        _joint(robot, f"{link}_joint", "fixed", ROOT_LINK, link, (scanner.x, scanner.y, scanner_height),
               (0.0, 0.0, scanner.yaw))

    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
