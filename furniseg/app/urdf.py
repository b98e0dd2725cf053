"""One articulated model per front, as URDF: what a simulator or a motion planner loads.

The root link ``carcass`` is the camera frame (OpenCV: x right, y down, z forward, metres),
so every joint origin is where the element is as the camera saw it. The carcass's visual is
a box over the front's extent, ``carcass_depth`` deep behind the front plane. Each door is a
link on a ``revolute`` joint about its hinge axis (a positive angle opens it towards the
camera), each drawer a link on a ``prismatic`` joint along the front's normal, each open
shelf a link on a ``fixed`` joint; an element's visual and collision are a panel
``thickness`` thick behind its face. Joint frames are aligned with the front: x along its
top edge, y down along its side, z into the furniture; axes are given in them.

Limits (documented defaults, :class:`Limits`): doors open 0 to 90°, drawers slide out 0 to
0.8 of the carcass depth; effort and velocity are nominal (URDF requires them).

Without depth (``Plane.metric`` False) the units are those of a plane one unit in front of
the camera; the file says so in a comment and in the robot's name suffix ``_not_metric``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from furniseg.core.metric import FrontGeometry, Joint, Plane


@dataclass(frozen=True)
class Limits:
    door_rad: float = math.pi / 2
    drawer_share: float = 0.8  # of carcass_depth
    carcass_depth: float = 0.45  # metres behind the front plane
    thickness: float = 0.018  # of a door or drawer front
    effort: float = 10.0
    velocity: float = 1.0


@dataclass(frozen=True)
class ElementPose:
    """An element as the URDF needs it: its label, its corners on the front plane (top-left,
    top-right, bottom-right, bottom-left; :func:`furniseg.core.metric.element_corners`)
    and its joint."""

    label: str
    corners: np.ndarray  # (4, 3)
    joint: Joint


def front_frame(plane: Plane, corners: Sequence[np.ndarray]) -> np.ndarray:
    """(3, 3) rotation whose columns are the front's x (along the top edges), y (down its
    sides) and z (into the furniture, -normal) in the camera frame."""
    z = -plane.normal / np.linalg.norm(plane.normal)
    x = np.zeros(3)
    for c in corners:
        x += c[1] - c[0]  # top-left to top-right
    if np.linalg.norm(x) < 1e-12:
        x = np.array([1.0, 0.0, 0.0])
    x -= (x @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.c_[x, y, z]


def rpy(r: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (fixed axes x, y, z) of a rotation matrix."""
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: all of the rotation in yaw
        roll, yaw = 0.0, math.atan2(-r[0, 1], r[1, 1])
    return roll, pitch, yaw


def _f(v: Sequence[float] | np.ndarray) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _origin(parent: ET.Element, xyz: np.ndarray, r: np.ndarray | None = None) -> None:
    ET.SubElement(parent, "origin", xyz=_f(xyz), rpy=_f(rpy(r) if r is not None else (0, 0, 0)))


def _box_link(robot: ET.Element, name: str, size: np.ndarray, xyz: np.ndarray, r=None) -> None:  # noqa: ANN001
    link = ET.SubElement(robot, "link", name=name)
    for tag in ("visual", "collision"):
        part = ET.SubElement(link, tag)
        _origin(part, xyz, r)
        ET.SubElement(ET.SubElement(part, "geometry"), "box", size=_f(size))


def front_urdf(
    name: str, elements: Sequence[ElementPose], plane: Plane, limits: Limits | None = None
) -> str:
    """The URDF text of one front."""
    lim = limits or Limits()
    r = front_frame(plane, [e.corners for e in elements])
    robot = ET.Element("robot", name=name + ("" if plane.metric else "_not_metric"))
    if not plane.metric:
        robot.append(ET.Comment(" not metric: no depth; units of a plane 1 unit from the camera "))
    # the carcass: the front's extent in its own frame, carcass_depth deep
    pts = np.concatenate([e.corners for e in elements]) if elements else np.zeros((1, 3))
    local = pts @ r  # front-frame coordinates
    lo, hi = local.min(axis=0), local.max(axis=0)
    size = np.array([hi[0] - lo[0], hi[1] - lo[1], lim.carcass_depth])
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + lim.carcass_depth / 2])
    if elements:
        _box_link(robot, "carcass", np.maximum(size, 1e-4), r @ centre, r)
    else:
        ET.SubElement(robot, "link", name="carcass")
    counts: dict[str, int] = {}
    for e in elements:
        k = counts.get(e.label, 0)
        counts[e.label] = k + 1
        child = f"{e.label}_{k}"
        tl, tr, br, bl = e.corners
        face_centre = (tl + tr + br + bl) / 4.0
        w = float(np.linalg.norm((tr - tl + br - bl) / 2))
        h = float(np.linalg.norm((bl - tl + br - tr) / 2))
        panel_centre = face_centre + r[:, 2] * lim.thickness / 2  # behind the face
        origin = e.joint.origin
        _box_link(robot, child, np.array([w, h, lim.thickness]), r.T @ (panel_centre - origin))
        kind = {"revolute": "revolute", "prismatic": "prismatic"}.get(e.joint.kind, "fixed")
        j = ET.SubElement(robot, "joint", name=f"{child}_joint", type=kind)
        _origin(j, origin, r)
        ET.SubElement(j, "parent", link="carcass")
        ET.SubElement(j, "child", link=child)
        if kind == "fixed":
            continue
        ET.SubElement(j, "axis", xyz=_f(r.T @ e.joint.axis))
        upper = lim.door_rad if kind == "revolute" else lim.drawer_share * lim.carcass_depth
        ET.SubElement(
            j, "limit", lower="0", upper=f"{upper:.9g}", effort=_f([lim.effort]),
            velocity=_f([lim.velocity]),
        )  # fmt: skip
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def geometry_urdf(
    name: str, labels: Sequence[str], g: FrontGeometry, limits: Limits | None = None
) -> str:
    """The URDF of one image's elements as ``Pipeline.predict`` describes them in 3D
    (``Prediction.geometry``); a door without a hinge side is fixed."""
    poses = []
    for label, corners, j in zip(labels, g.corners, g.joints, strict=True):
        if j is None:
            j = Joint("none", np.asarray(corners).mean(axis=0), g.plane.normal)
        poses.append(ElementPose(label, np.asarray(corners), j))
    return front_urdf(name, poses, g.plane, limits)
