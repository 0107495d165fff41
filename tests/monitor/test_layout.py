"""docs/foxglove-layout.json: the generator's output, and every curve it plots exists in the topics."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from rig.experiment.row import columns
from rig.export.topics import RowTopics
from rig.monitor.layout import figure_series, figures_layout

DOC = Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json"


def _resolve(messages: dict[str, dict], path: str):
    topic, _, rest = path.partition(".")
    node = messages[topic]
    for part in rest.split("."):
        name, index = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part).groups()
        node = node[name]
        if index is not None:
            node = node[int(index)]
    return node


def test_the_docs_layout_is_the_generated_one():
    assert DOC.read_text(encoding="utf-8") == figures_layout()  # regenerate: python -m rig.monitor.layout


def test_every_plotted_path_is_a_number_of_a_topic_the_run_publishes():
    names = [c.name for c in columns(3)]
    row = [0.5 + k for k in range(len(names))]  # every column finite and distinct
    topics = RowTopics(names)
    messages = {t.name: t.build(row, 0) for t in topics.topics if t.channel is None}  # the JSON topics
    layout = json.loads(DOC.read_text(encoding="utf-8"))
    in_file = re.findall(r'"value": "([^"]+)"', json.dumps(layout, indent=1))
    expected = [p for series in figure_series().values() for p, _ in series]
    assert in_file == expected
    for path in expected:
        value = _resolve(messages, path)
        assert isinstance(value, float) and math.isfinite(value), path
    # Fig. 12 in degrees of the row's q1 and qd1; Fig. 11's Fx is the row's Fx
    assert _resolve(messages, "/tracking.q_deg[0]") == math.degrees(row[names.index("q1")])
    assert _resolve(messages, "/tracking.qd_deg[0]") == math.degrees(row[names.index("qd1")])
    assert _resolve(messages, "/wrench.force.x") == row[names.index("Fx")]


def test_the_3d_panel_draws_the_urdf_the_run_publishes_and_plots_run_on_the_log_time():
    from rig.export.topics import ROBOT_DESCRIPTION, SCENE_TOPIC

    text = DOC.read_text(encoding="utf-8")
    layout = json.loads(text)
    panels = re.findall(r'"panelType": "(\w+)"', json.dumps(layout))
    assert panels.count("ThreeDee") == 1 and panels.count("Plot") == 4
    urdf = re.search(r'\{[^{}]*"layerId": "foxglove.Urdf"[^{}]*\}', json.dumps(layout)).group(0)
    assert json.loads(urdf)["sourceType"] == "topic" and json.loads(urdf)["topic"] == ROBOT_DESCRIPTION
    assert f'"{SCENE_TOPIC}"' in text
    # the x axis of every plot is the log time, which the export and the live server set to the run's t
    assert json.dumps(layout).count('"xAxisVal": "timestamp"') == 4
