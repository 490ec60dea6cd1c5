"""The Foxglove layout for a run's plots (docs/foxglove-layout.json), built with foxglove-sdk.

    python -m arborist.recording.layout > docs/foxglove-layout.json

Joint angles against setpoints, velocities, load-cell torques and gripper opening as plots, the
object being handled and the tree's changes beside them; it reads the recording's topics, so the
same layout opens a recorded run (.mcap) and a live one (`arborist run --foxglove`).
"""

from __future__ import annotations

import json

JOINTS = 3


def run_layout() -> dict:
    """The layout as JSON-ready data."""
    import foxglove.layouts as fl

    def plot(title: str, series: list[tuple[str, str]]) -> fl.SplitItem:
        paths = [fl.PlotSeries(value=value, label=label) for value, label in series]
        return fl.SplitItem(content=fl.PlotPanel(title=title, config=fl.PlotConfig(paths=paths)))

    state = "/arm/joint_state"
    joints = [(f"{state}.q_rad[{j}]", f"q{j} (rad)") for j in range(JOINTS)]
    joints += [(f"{state}.setpoint_rad[{j}]", f"setpoint {j} (rad)") for j in range(JOINTS)]
    plots = fl.SplitContainer(
        direction="column",
        items=[
            plot("joint angles against setpoints", joints),
            plot("velocities", [(f"{state}.qd_rad_s[{j}]", f"qd{j} (rad/s)") for j in range(3)]),
            plot("load cells", [(f"{state}.torque_nm[{j}]", f"joint {j} (N·m)") for j in range(3)]),
            plot("gripper", [(f"{state}.gripper_opening", "opening, 0 closed .. 1 open")]),
        ],
    )
    tree = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(
                content=fl.StateTransitionsPanel(
                    title="object handled",
                    config=fl.StateTransitionsConfig(
                        paths=[fl.StateTransitionsSeries(value="/tree/object.object")]
                    ),
                )
            ),
            fl.SplitItem(
                proportion=3,
                content=fl.RawMessagesPanel(
                    title="tree status changes",
                    config=fl.RawMessagesConfig(topic_path="/tree/status"),
                ),
            ),
        ],
    )
    layout = fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[fl.SplitItem(proportion=2, content=plots), fl.SplitItem(content=tree)],
        )
    )
    return json.loads(layout.to_json())


def main() -> None:
    print(json.dumps(run_layout(), indent=2))


if __name__ == "__main__":
    main()
