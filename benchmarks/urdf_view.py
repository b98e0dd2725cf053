"""Draw a front's URDF as a simulator would load it, its doors and drawers opened.

    python benchmarks/urdf_view.py OUT/urdf/STEM.urdf [--overlay OUT/overlays/STEM.png]
                                   [--door-deg 45] [--drawer-m 0.2] [--out robot.png]

The URDF is loaded with yourdfpy (the test extra: ``pip install -e '.[test]'``), every
revolute joint set to ``--door-deg`` and every prismatic joint to ``--drawer-m``, and each
link's box visual drawn in the camera frame (x right, y down, z forward), seen from above
and to the side of the camera. With ``--overlay`` the predict overlay it came from is put
above it. This is how ``docs/images/robot.png`` is made.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from furniseg.app.visualize import pyplot  # noqa: E402

COLOURS = {"door": "tab:blue", "drawer": "tab:orange", "shelf": "tab:green", "carcass": "0.55"}


def box_edges(size: np.ndarray, t: np.ndarray) -> list[np.ndarray]:
    """The 12 edges of a box of ``size`` centred in the frame ``t`` (4x4)."""
    half = np.asarray(size) / 2
    corners = np.array(list(itertools.product(*[(-h, h) for h in half])))
    world = (t[:3, :3] @ corners.T).T + t[:3, 3]
    edges = []
    for i, j in itertools.combinations(range(8), 2):
        if np.sum(np.abs(corners[i] - corners[j]) > 1e-12) == 1:
            edges.append(world[[i, j]])
    return edges


def draw(urdf_path: Path, door_deg: float, drawer_m: float, ax) -> int:  # noqa: ANN001
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(urdf_path), load_meshes=False, build_collision_scene_graph=False)
    cfg = {}
    for j in urdf.robot.joints:
        if j.type == "revolute":
            cfg[j.name] = min(math.radians(door_deg), j.limit.upper)
        elif j.type == "prismatic":
            cfg[j.name] = min(drawer_m, j.limit.upper)
    urdf.update_cfg(cfg)
    n = 0
    for name, link in urdf.link_map.items():
        for vis in link.visuals:
            if vis.geometry.box is None:
                continue
            t = urdf.get_transform(name, urdf.base_link) @ (
                vis.origin if vis.origin is not None else np.eye(4)
            )
            kind = name.split("_")[0]
            for e in box_edges(vis.geometry.box.size, t):
                # camera frame to plot axes: x right, z forward (depth), -y up
                ax.plot(e[:, 0], e[:, 2], -e[:, 1], color=COLOURS.get(kind, "k"), lw=1.2)
            n += 1
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z, forward (m)")
    ax.set_zlabel("-y, up (m)")
    ax.view_init(elev=20, azim=-120)
    ax.set_box_aspect((1, 1, 1))
    lo, hi = np.array(ax.get_w_lims()).reshape(3, 2).T
    mid, r = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(mid[0] - r, mid[0] + r)
    ax.set_ylim(mid[1] - r, mid[1] + r)
    ax.set_zlim(mid[2] - r, mid[2] + r)
    ax.set_title(f"{urdf.robot.name}: doors {door_deg:g}°, drawers {drawer_m:g} m", fontsize=9)
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("urdf", type=Path)
    ap.add_argument("--overlay", type=Path, default=None)
    ap.add_argument("--door-deg", type=float, default=45.0)
    ap.add_argument("--drawer-m", type=float, default=0.2)
    ap.add_argument("--out", type=Path, default=Path("robot.png"))
    args = ap.parse_args()
    plt = pyplot()
    if args.overlay is not None:
        import cv2

        img = cv2.cvtColor(cv2.imread(str(args.overlay)), cv2.COLOR_BGR2RGB)
        fig = plt.figure(figsize=(11, 9))
        grid = fig.add_gridspec(2, 1, height_ratios=(1, 1.6))
        a0 = fig.add_subplot(grid[0])
        a0.imshow(img)
        a0.set_axis_off()
        ax = fig.add_subplot(grid[1], projection="3d")
    else:
        fig = plt.figure(figsize=(6, 5))
        ax = fig.add_subplot(1, 1, 1, projection="3d")
    n = draw(args.urdf, args.door_deg, args.drawer_m, ax)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"{args.out}: {n} links drawn")


if __name__ == "__main__":
    main()
