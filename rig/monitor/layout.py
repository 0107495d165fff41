"""The Foxglove layout of docs/foxglove-layout.json: Figures 9-12 of the paper, live or from an MCAP,
with the arm in a 3D panel (its URDF from /robot_description, placed by /tf, the rule and the wrench's
arrows from /scene) and the supervisor's log beneath.

The plots' x axis is the message's log time, which both the MCAP export and the live server set to the
run's own time t (so the axis reads t in seconds from the first message: 0 from the start of a recording).

Built with the SDK's own layout types, so the file is what Foxglove imports; the test checks the docs
file is this function's output and that every plotted path resolves in a message the topics build.
    .venv/bin/python -m rig.monitor.layout > docs/foxglove-layout.json
"""

from __future__ import annotations

import json

JOINTS = 3  # the UARM's; the layout is a file, not computed per rig


def figure_series() -> dict[str, list[tuple[str, str]]]:
    """Panel title -> [(Foxglove path, legend)], the curves of each figure."""
    j = range(JOINTS)
    return {
        "Fig. 9 torque disturbance (N·m)": [(f"/torque.disturbance[{i}]", f"Joint {i + 1}") for i in j],
        "Fig. 10 joint torque (N·m)": [(f"/torque.command[{i}]", f"Joint {i + 1}") for i in j],
        "Fig. 11 force Fx (N) and moment Mz (N·m)": [("/wrench.force.x", "Force Fx (N)"),
                                                     ("/wrench.torque.z", "Moment Mz (N·m)")],
        "Fig. 12 joint angles (°)": [(f"/tracking.q_deg[{i}]", f"Joint {i + 1}") for i in j]
        + [(f"/tracking.qd_deg[{i}]", f"Desired {i + 1}") for i in j],
    }


def figures_layout() -> str:
    import foxglove.layouts as fl

    def plot(title: str, series: list[tuple[str, str]]) -> fl.PlotPanel:
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            x_axis_val="timestamp", x_axis_label="t (s)", paths=[
                fl.PlotSeries(value=path, label=label, enabled=True, timestamp_method="receiveTime",
                              line_style="dashed" if label.startswith("Desired") else "solid")
                for path, label in series]))

    panels = [plot(title, series) for title, series in figure_series().items()]
    row = lambda a, b: fl.SplitItem(content=fl.SplitContainer(  # noqa: E731
        direction="row", items=[fl.SplitItem(content=a), fl.SplitItem(content=b)]), proportion=3)
    events = fl.LogPanel(title="Supervisor", config=fl.LogConfig(topic_to_render="/supervisor/events"))
    urdf = fl.BaseRendererUrdfLayerSettings(instance_id="uarm-urdf", label="UARM (URDF)", source_type="topic",
                                            topic="/robot_description", control_mode="transforms")
    grid = fl.BaseRendererGridLayerSettings(instance_id="grid", label="Grid", size=1.0, divisions=20)
    arm = fl.ThreeDeePanel(title="Arm (URDF on /tf, rule and wrench on /scene)", config=fl.ThreeDeeConfig(
        follow_tf="base", layers={"uarm-urdf": urdf, "grid": grid},
        topics={"/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True)}))
    bottom = fl.SplitItem(proportion=2, content=fl.SplitContainer(
        direction="row", items=[fl.SplitItem(content=arm), fl.SplitItem(content=events, proportion=2)]))
    layout = fl.Layout(content=fl.SplitContainer(direction="column", items=[
        row(panels[0], panels[1]), row(panels[2], panels[3]), bottom]))
    return json.dumps(json.loads(layout.to_json()), indent=2, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    print(figures_layout(), end="")
