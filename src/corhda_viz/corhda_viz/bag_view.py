"""Render a bag's TF and RViz markers with matplotlib, in the world frame (z up, as RViz shows it).

  python -m corhda_viz.bag_view BAG OUT.png [--time S] [--namespace NS] [--frame-prefix P]

Reads /tf_static (world -> corhda_frame), /tf (corhda_frame -> ee: the EE path) and the
/corhda/markers MarkerArray nearest to `--time` seconds after the bag start (default: the last):
frame and task boxes, cables (red when slack), the EE box, all moved into `world` by the
recorded static transform (not by a constant of this module). A robot of another namespace
(`--namespace robot_a`: /robot_a/markers) has its frames under its prefix (default from the
namespace, ros_contract.default_frame_prefix: "robot_a/corhda_frame"); other robots' transforms in
the same bag are left out.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from corhda_kinematics.quaternion import matrix_from_quaternion
from corhda_ros import ros_contract as rc


def _quat(q) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w], dtype=float)


def _vec(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


def read_view(bag: str | Path, at_s: float | None = None, namespace: str = rc.DEFAULT_NAMESPACE,
              frame_prefix: str | None = None) -> dict:
    """The static transform (R, t), the EE path in the robot's corhda_frame and one MarkerArray
    (with its frame id "fixed") of the robot in `namespace` from the bag."""
    from corhda_bag.bag import BagError, info, read_messages

    prefix = rc.default_frame_prefix(namespace) if frame_prefix is None else frame_prefix
    try:
        fixed, ee = rc.frame_name(rc.FIXED_FRAME, prefix), rc.frame_name(rc.EE_FRAME, prefix)
    except ValueError as exc:
        raise BagError(str(exc)) from None
    markers_topic = rc.MARKERS.in_namespace(namespace)
    bi = info(bag)
    static = None
    path: list[np.ndarray] = []
    markers = []
    for topic, ts, msg in read_messages(bag, [rc.TF_STATIC.name, rc.TF.name, markers_topic]):
        if topic == rc.TF_STATIC.name:
            for t in msg.transforms:
                if (t.header.frame_id, t.child_frame_id) == (rc.WORLD_FRAME, fixed):
                    static = (matrix_from_quaternion(_quat(t.transform.rotation)), _vec(t.transform.translation))
        elif topic == rc.TF.name:
            path += [_vec(t.transform.translation) for t in msg.transforms
                     if (t.header.frame_id, t.child_frame_id) == (fixed, ee)]
        else:
            markers.append((ts, msg))
    if static is None:
        raise BagError(f"bag '{bag}': no {rc.WORLD_FRAME} -> {fixed} transform on {rc.TF_STATIC.name}")
    if not markers:
        raise BagError(f"bag '{bag}': no messages on {markers_topic}")
    if at_s is None:
        chosen = markers[-1][1]
    else:
        target = bi.start_ns + int(at_s * 1e9)
        chosen = min(markers, key=lambda m: abs(m[0] - target))[1]
    return {"static": static, "ee_path": np.array(path).reshape(-1, 3), "markers": chosen, "fixed": fixed}


def render(bag: str | Path, out_png: str | Path, at_s: float | None = None, namespace: str = rc.DEFAULT_NAMESPACE,
           frame_prefix: str | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    view = read_view(bag, at_s, namespace, frame_prefix)
    rot, trans = view["static"]

    def world(points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=float).reshape(-1, 3) @ rot.T + trans

    fig = plt.figure(figsize=(6.4, 6.4), dpi=100)
    ax = fig.add_subplot(projection="3d")
    for mk in view["markers"].markers:
        if mk.header.frame_id != view["fixed"]:
            continue
        colour = (float(mk.color.r), float(mk.color.g), float(mk.color.b))
        pts = world(np.array([[p.x, p.y, p.z] for p in mk.points])) if len(mk.points) else None
        if mk.type == 5 and pts is not None:             # LINE_LIST: segment pairs
            for a, b in zip(pts[0::2], pts[1::2], strict=True):
                ax.plot(*np.stack([a, b]).T, color=colour, lw=0.8)
        elif mk.type == 4 and pts is not None:           # LINE_STRIP: the cables
            ax.plot(*pts.T, color=colour, lw=1.2)
        elif mk.type == 1:                               # CUBE: the EE
            c = world(_vec(mk.pose.position))[0]
            ax.scatter(*c, color=colour, s=60, marker="s", label="EE")
    ee = world(view["ee_path"]) if len(view["ee_path"]) else None
    if ee is not None:
        ax.plot(*ee.T, color="tab:purple", lw=0.8, label="EE path (/tf)")
    origin = trans
    for axis, colour, name in ((rot[:, 0], "r", "x"), (rot[:, 1], "g", "y"), (rot[:, 2], "b", "z")):
        ax.quiver(*origin, *(0.3 * axis), color=colour, lw=1.5)
        ax.text(*(origin + 0.33 * axis), f"{view['fixed']} {name}", color=colour, fontsize=7)
    ax.set_xlabel(f"{rc.WORLD_FRAME} x [m]")
    ax.set_ylabel(f"{rc.WORLD_FRAME} y [m]")
    ax.set_zlabel(f"{rc.WORLD_FRAME} z [m] (up)")
    ax.set_box_aspect((1, 1, 1))
    drawn = np.concatenate([world(np.array([[p.x, p.y, p.z] for p in mk.points]))
                            for mk in view["markers"].markers if len(mk.points)] + [origin[None, :]])
    centre, half = (drawn.max(0) + drawn.min(0)) / 2, (drawn.max(0) - drawn.min(0)).max() / 2 + 0.1
    ax.set_xlim3d(centre[0] - half, centre[0] + half)
    ax.set_ylim3d(centre[1] - half, centre[1] + half)
    ax.set_zlim3d(centre[2] - half, centre[2] + half)
    ax.view_init(elev=20, azim=-60)
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title(f"{Path(bag).name}: /tf and {rc.MARKERS.in_namespace(namespace)} in '{rc.WORLD_FRAME}'", fontsize=9)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    from corhda_bag.bag import BagError

    ap = argparse.ArgumentParser(prog="python -m corhda_viz.bag_view", description=__doc__.splitlines()[0])
    ap.add_argument("bag")
    ap.add_argument("out_png")
    ap.add_argument("--time", type=float, default=None, metavar="S", help="markers nearest S s after the start")
    ap.add_argument("--namespace", default=rc.DEFAULT_NAMESPACE, metavar="NS",
                    help=f"the robot's namespace (default {rc.DEFAULT_NAMESPACE}: {rc.MARKERS.name})")
    ap.add_argument("--frame-prefix", default=None, metavar="P",
                    help="its TF frame prefix (default from the namespace: '' for corhda, 'NS/' otherwise)")
    args = ap.parse_args(argv)
    try:
        print(render(args.bag, args.out_png, args.time, args.namespace, args.frame_prefix))
    except BagError as exc:
        print(f"bag_view: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
