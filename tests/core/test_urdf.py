"""The URDF of a front (furniseg/app/urdf.py), loaded by yourdfpy: one movable joint per door
and drawer of the right type, origins where the elements are in metres, doors that open
towards the camera about the side their hinge is on, drawers that slide out."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furniseg.app.urdf import ElementPose, Limits, front_urdf
from furniseg.core.metric import Intrinsics, Plane, element_corners, joint, unit_plane

yourdfpy = pytest.importorskip("yourdfpy")

K = Intrinsics(525.0, 525.0, 320.0, 240.0)
#: two doors side by side over three drawers (image boxes), as seen from 2 m head-on
FRONT = [
    ("door", "revolute", "left", (160.0, 60.0, 318.0, 300.0)),
    ("door", "revolute", "right", (322.0, 60.0, 480.0, 300.0)),
    ("drawer", "prismatic", None, (160.0, 304.0, 480.0, 350.0)),
    ("drawer", "prismatic", None, (160.0, 354.0, 480.0, 400.0)),
    ("drawer", "prismatic", None, (160.0, 404.0, 480.0, 450.0)),
    ("shelf", "none", None, (490.0, 60.0, 600.0, 200.0)),
]


def _poses(plane: Plane) -> list[ElementPose]:
    out = []
    for label, motion, hinge, box in FRONT:
        corners = element_corners(np.array(box), plane, K)
        out.append(ElementPose(label, corners, joint(corners, motion, plane, hinge)))
    return out


def _load(tmp_path, text: str):  # noqa: ANN001, ANN202
    path = tmp_path / "front.urdf"
    path.write_text(text)
    return yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)


def _point(urdf, link: str, local: np.ndarray) -> np.ndarray:  # noqa: ANN001
    t = urdf.get_transform(link, "carcass")
    return t[:3, :3] @ local + t[:3, 3]


@pytest.mark.parametrize("turn", [0.0, 25.0])
def test_the_urdf_of_two_doors_and_three_drawers_loads_and_moves_as_they_do(tmp_path, turn):
    c, s = math.cos(math.radians(turn)), math.sin(math.radians(turn))
    plane = Plane(np.array([-s, 0.0, -c]), -2.0)
    poses = _poses(plane)
    urdf = _load(tmp_path, front_urdf("unit", poses, plane))
    joints = {j.name: j for j in urdf.robot.joints}
    kinds = sorted(j.type for j in joints.values())
    assert kinds == ["fixed", "prismatic", "prismatic", "prismatic", "revolute", "revolute"]
    assert urdf.num_actuated_joints == 5
    for (_, _, hinge, _), pose, name in zip(
        FRONT, poses, ["door_0", "door_1", "drawer_0", "drawer_1", "drawer_2", "shelf_0"],
        strict=True,
    ):  # fmt: skip
        j = joints[f"{name}_joint"]
        origin = j.origin[:3, 3]
        tl, tr, br, bl = pose.corners
        if hinge is not None:  # on the hinge side, halfway up, within a centimetre
            side = (tl + bl) / 2 if hinge == "left" else (tr + br) / 2
            assert np.linalg.norm(origin - side) < 0.01
        else:
            assert np.linalg.norm(origin - pose.corners.mean(axis=0)) < 0.01
        if j.type == "fixed":
            continue
        # move the joint as the parser's kinematics do, and follow the face's centre
        centre = pose.corners.mean(axis=0)
        local = np.linalg.inv(urdf.get_transform(name, "carcass")) @ np.r_[centre, 1.0]
        amount = math.radians(45) if j.type == "revolute" else 0.2
        urdf.update_cfg({j.name: amount})
        moved = _point(urdf, name, local[:3])
        urdf.update_cfg({j.name: 0.0})
        towards = (moved - centre) @ plane.normal  # the normal points to the camera
        if j.type == "prismatic":
            assert towards == pytest.approx(0.2, abs=1e-6)
            assert np.linalg.norm(moved - centre - 0.2 * plane.normal) < 1e-6
        else:
            assert towards > 0.05  # the door swung out, not into the cabinet
            assert np.linalg.norm(moved - origin) == pytest.approx(
                np.linalg.norm(centre - origin), abs=1e-6
            )
        assert j.limit.upper == pytest.approx(math.pi / 2 if j.type == "revolute" else 0.36)


def test_a_front_without_depth_is_named_not_metric(tmp_path):
    plane = unit_plane()
    text = front_urdf("unit", _poses(plane), plane, Limits(carcass_depth=0.3))
    urdf = _load(tmp_path, text)
    assert urdf.robot.name == "unit_not_metric" and "not metric" in text
    assert urdf.num_actuated_joints == 5
