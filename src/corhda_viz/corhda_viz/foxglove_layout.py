"""The Foxglove layout of the live view (share/corhda_viz/foxglove/corhda_layout.json).

Each panel's configuration is built with foxglove-sdk's own layout model (``foxglove.layouts``, the
app's panel schemas: its key names), then put in the file format of Foxglove's "Import from file..."
(``configById`` + a mosaic ``layout``, as the SDK's examples ship their layouts):

- 3D: world fixed, a grid, TF, the markers, the pick poses, the frame and the EE from their URDF
  topics (robot_description/frame and /ee, under the robot's frame prefix);
- tensions: the true tensions (ground truth) of the 8 cables;
- FE set (dashed) vs actual (solid) per cable, from the controller status;
- the EE (ground truth) vs its plan (the controller's reference pose), x y z;
- the controller state and each cable's mode over time; the active faults.

A batched message has ``num_ticks`` rows; the plots take row 0 of each message the view forwards
(entries 0..7 of a per-cable array: cable 1..8), enough for the eye at 50 Hz.

``python -m corhda_viz.foxglove_layout --out FILE [--namespace NS]`` writes it; the packaged file
is the default namespace's (test_foxglove_live.py checks it is this module's output).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from corhda_ros import ros_contract as rc

NUM_CABLES = 8
# one colour per cable (the same in every plot)
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")
XYZ_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")
WINDOW_S = 6.0               # plots follow the newest 6 s: ten 0.6 s pick cycles
PACKAGED = Path(__file__).resolve().parents[1] / "foxglove" / "corhda_layout.json"


def _config(model: Any) -> dict[str, Any]:
    """A panel configuration as the app stores it (the SDK model's JSON, unset keys left out)."""
    return json.loads(model.to_json())


def layout(namespace: str = rc.DEFAULT_NAMESPACE) -> dict[str, Any]:
    """The layout of the graph in ``namespace`` (its topics, its frame prefix)."""
    import foxglove.layouts as fl

    def topic(spec: rc.TopicSpec) -> str:
        return spec.in_namespace(namespace)

    prefix = rc.default_frame_prefix(namespace)

    def urdf(key: str, spec: rc.TopicSpec, label: str, colour: str, opacity: float, order: int):
        return fl.BaseRendererUrdfLayerSettings(
            instance_id=key, label=label, visible=True, order=order, source_type="topic", topic=topic(spec),
            frame_prefix=prefix, display_mode="auto", fallback_color=colour, show_outlines=True, opacity=opacity)

    three_d = fl.ThreeDeeConfig(
        follow_tf=rc.WORLD_FRAME, follow_mode="follow-none",
        camera_state=fl.ThreeDeeCameraState(distance=5.0, perspective=True, phi=60.0, theta_offset=30.0,
                                            target_offset=(0.6, -0.9, 0.8), fovy=45.0, near=0.01, far=1000.0),
        scene=fl.BaseRendererSceneSettings(transforms=fl.BaseRendererTransforms(show_label=True, axis_size=0.15)),
        topics={topic(rc.MARKERS): fl.BaseRendererRosMarkerTopicSettings(visible=True),
                topic(rc.PICK_POSES): fl.BaseRendererPoseTopicSettings(visible=True, type="axis", axis_scale=0.15)},
        layers={"grid": fl.BaseRendererGridLayerSettings(instance_id="grid", label="Grid", visible=True,
                                                         frame_id=rc.WORLD_FRAME, size=4.0, divisions=20,
                                                         line_width=1.0, color="#248eff80"),
                "urdf-frame": urdf("urdf-frame", rc.FRAME_DESCRIPTION, "Frame (URDF)", "#b0b0b0", 0.5, 1),
                "urdf-ee": urdf("urdf-ee", rc.EE_DESCRIPTION, "EE (URDF)", "#ffaa00", 1.0, 2)})

    def series(path: str, label: str, colour: str, dashed: bool = False):
        return fl.PlotSeries(value=path, label=label, color=colour, enabled=True, timestamp_method="receiveTime",
                             line_style="dashed" if dashed else "solid")

    def plot(paths: list, y_label: str):
        return fl.PlotConfig(paths=paths, show_legend=True, legend_display="floating", show_x_axis_labels=True,
                             show_y_axis_labels=True, is_synced=True, x_axis_val="timestamp",
                             following_view_width=WINDOW_S, y_axis_label=y_label)

    gt, cs = topic(rc.GROUND_TRUTH), topic(rc.CONTROLLER_STATUS)
    tensions = plot([series(f"{gt}.true_tension_n[{i}]", f"cable {i + 1}", COLOURS[i]) for i in range(NUM_CABLES)],
                    "true tension [N]")
    fe = plot([s for i in range(NUM_CABLES) for s in (
        series(f"{cs}.fe_set_counts[{i}]", f"FE set {i + 1}", COLOURS[i], dashed=True),
        series(f"{cs}.fe_actual_counts[{i}]", f"FE {i + 1}", COLOURS[i]))], "following error [counts]")
    ee = plot([s for j, axis in enumerate("xyz") for s in (
        series(f"{gt}.pose[{j}]", f"EE {axis}", XYZ_COLOURS[j]),
        series(f"{cs}.reference_pose[{j}]", f"plan {axis}", XYZ_COLOURS[j], dashed=True))],
              "EE position, corhda frame (+y up) [m]")
    modes = fl.StateTransitionsConfig(is_synced=True, paths=[
        fl.StateTransitionsSeries(value=f"{cs}.state", label="controller state", timestamp_method="receiveTime"),
        *(fl.StateTransitionsSeries(value=f"{cs}.mode[{i}]", label=f"cable {i + 1} mode (0 pos, 1 force, 2 blend)",
                                    timestamp_method="receiveTime") for i in range(NUM_CABLES))])
    faults = fl.RawMessagesConfig(topic_path=f"{cs}.faults", diff_enabled=False, expansion="all")

    panels = {
        "3D!corhda": (three_d, "Robot (world, z up)"),
        "Plot!tensions": (tensions, "Cable tensions (ground truth)"),
        "Plot!fe": (fe, "Following error: set (dashed) vs actual"),
        "Plot!ee": (ee, "EE (ground truth) vs its plan (dashed)"),
        "StateTransitions!modes": (modes, "Controller state and cable modes"),
        "RawMessages!faults": (faults, "Controller faults"),
    }
    config_by_id = {key: {**_config(model), "foxglovePanelTitle": title} for key, (model, title) in panels.items()}

    def split(first: Any, second: Any, direction: str, percent: float) -> dict[str, Any]:
        return {"first": first, "second": second, "direction": direction, "splitPercentage": percent}

    right = split(split("Plot!tensions", "Plot!fe", "column", 50.0),
                  split("Plot!ee", split("StateTransitions!modes", "RawMessages!faults", "column", 75.0),
                        "column", 50.0), "column", 50.0)
    return {"configById": config_by_id, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": split("3D!corhda", right, "row", 45.0)}


def layout_json(namespace: str = rc.DEFAULT_NAMESPACE) -> str:
    return json.dumps(layout(namespace), indent=2, sort_keys=True) + "\n"


def installed_layout() -> Path:
    """The packaged layout: share/corhda_viz/foxglove/ through the ament index, else the source tree's."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        path = Path(get_package_share_directory("corhda_viz")) / "foxglove" / PACKAGED.name
        if path.is_file():
            return path
    except (ImportError, PackageNotFoundError):
        pass
    return PACKAGED


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m corhda_viz.foxglove_layout", description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="layout file to write ('-': stdout)")
    p.add_argument("--namespace", default=rc.DEFAULT_NAMESPACE, help="the graph's namespace (default corhda)")
    args = p.parse_args(argv)
    text = layout_json(args.namespace)
    if args.out == "-":
        sys.stdout.write(text)
    else:
        Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
