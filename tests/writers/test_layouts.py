"""Viewer support in `<stem>.slip.mcap` and its layouts (issue 15): per-leg magnitudes on std_msgs/Float64,
the threshold as a line, and Foxglove / PlotJuggler layouts whose every topic and field path exists in
the MCAP written beside them (read back with mcap-ros2-support, an independent decoder)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages

from vsfs_cli.errors import ConfigError
from vsfs_cli.model.params import DetectParams, RobotParams
from vsfs_cli.writers import OutputJob, cdr, parse_formats, writer_module
from vsfs_cli.writers.mcap_writer import THRESHOLD_PERIOD_NS, typestore

FORMATS = ("mcap", "foxglove", "plotjuggler")


def _write(tmp_path: Path, analysis: Any, signals: Any, threshold: float = 15.0) -> list[Path]:
    job = OutputJob(
        analysis=analysis, out_dir=tmp_path, stem="walk", log_path=tmp_path / "walk.mcap", signals=signals,
        robot=RobotParams(40.0, 0.7), detect=DetectParams(slip_threshold=threshold),
    )  # fmt: skip
    return [p for name in FORMATS for p in writer_module(name).write(job)]


def _messages(mcap: Path) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    for m in read_ros2_messages(str(mcap)):
        out.setdefault(m.channel.topic, []).append(m)
    return out


def _field(msg: Any, path: list[str]) -> Any:
    for name in path:
        assert hasattr(msg, name), f"{type(msg).__name__} has no field {name!r}"
        msg = getattr(msg, name)
    return msg


def _resolve(messages: dict[str, list[Any]], topic: str, path: list[str]) -> None:
    """The topic is in the MCAP and the path leads to a number in its first message."""
    assert topic in messages, f"{topic} is not a topic of the MCAP ({sorted(messages)})"
    value = _field(messages[topic][0].ros_msg, path)
    assert isinstance(value, int | float), f"{topic} {'/'.join(path)} is {type(value).__name__}"


def _split(name: str, topics: set[str], sep: str) -> tuple[str, list[str]]:
    """(topic, field path) of a reference: the longest topic it starts with."""
    topic = max((t for t in topics if name.startswith(t + sep)), key=len, default=None)
    assert topic is not None, f"{name}: no topic of the MCAP starts it"
    return topic, name[len(topic) + 1 :].split(sep)


@pytest.fixture(scope="module")
def written(
    tmp_path_factory: pytest.TempPathFactory, gait_analysis: Any, gait_signals: Any
) -> tuple[Path, dict[str, list[Any]], Any]:
    analysis, signals = gait_analysis, gait_signals
    out = tmp_path_factory.mktemp("layouts")
    _write(out, analysis, signals)
    return out, _messages(out / "walk.slip.mcap"), analysis


def test_magnitudes_are_float64_with_the_slip_force_norm(written) -> None:
    _out, messages, analysis = written
    for leg in ("left", "right"):
        msgs = messages[f"/vsfs/slip_magnitude/{leg}"]
        assert msgs[0].schema.name == "std_msgs/msg/Float64"
        got = np.array([m.ros_msg.data for m in msgs])
        slip = getattr(analysis.estimate, f"slip_{leg}")
        np.testing.assert_array_equal(got, np.hypot(slip[:, 0], slip[:, 1]))
        logged = np.array([m.log_time_ns for m in msgs])
        np.testing.assert_array_equal(
            logged, np.array([m.log_time_ns for m in messages[f"/vsfs/slip/{leg}"]])
        )
    assert "/vsfs/slip_score/left" not in messages  # the paper's detector makes no score


def test_threshold_is_a_line_over_the_whole_log(written) -> None:
    _, messages, analysis = written
    msgs = messages["/vsfs/slip_threshold"]
    assert {m.ros_msg.data for m in msgs} == {15.0}
    stamps = analysis.estimate.stamp_ns
    times = [m.log_time_ns for m in msgs]
    assert times[0] == stamps[0]
    assert times[-1] == stamps[-1]
    assert max(np.diff(times)) <= THRESHOLD_PERIOD_NS


def test_optional_score_and_speed_get_topics_and_panels(tmp_path: Path, gait_analysis, gait_signals) -> None:
    """Where the analysis carries a slip score and contact-point velocities, they are published and
    plotted (the fused detector's; stand-ins here, as subclasses add fields the paper's lacks)."""
    analysis, signals = gait_analysis, gait_signals
    n = len(analysis.estimate.stamp_ns)
    rng = np.random.default_rng(2)

    class WithEvidence(type(analysis.estimate)):  # type: ignore[misc]
        score = rng.uniform(0, 1, size=(n, 2))
        vel_left = rng.normal(size=(n, 2))
        vel_right = rng.normal(size=(n, 2))

    est = WithEvidence(**{f: getattr(analysis.estimate, f) for f in analysis.estimate.__dataclass_fields__})
    rich = replace(analysis, estimate=est)
    _write(tmp_path, rich, signals)
    messages = _messages(tmp_path / "walk.slip.mcap")
    got = np.array([m.ros_msg.data for m in messages["/vsfs/slip_score/right"]])
    np.testing.assert_array_equal(got, est.score[:, 1])
    speed = np.array([m.ros_msg.data for m in messages["/vsfs/slip_speed/left"]])
    np.testing.assert_array_equal(speed, np.hypot(est.vel_left[:, 0], est.vel_left[:, 1]))
    layout = json.loads((tmp_path / "walk.foxglove.json").read_text())
    values = {p["value"] for c in layout["configById"].values() for p in c["paths"]}
    assert {"/vsfs/slip_score/left.data", "/vsfs/slip_speed/right.data"} <= values
    _check_foxglove(tmp_path / "walk.foxglove.json", messages)
    _check_plotjuggler(tmp_path / "walk.plotjuggler.xml", messages, "walk.slip.mcap")


def _check_foxglove(path: Path, messages: dict[str, list[Any]]) -> int:
    layout = json.loads(path.read_text())
    assert set(layout) >= {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"}
    checked = 0
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        assert kind in ("Plot", "StateTransitions")
        for p in config["paths"]:
            topic, fields = _split(p["value"], set(messages), ".")
            _resolve(messages, topic, fields)
            assert p["timestampMethod"] == "receiveTime"
            checked += 1

    def leaves(node: Any) -> list[str]:
        if isinstance(node, str):
            return [node]
        assert node["direction"] in ("row", "column")
        assert 0 < node["splitPercentage"] < 100
        return leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
    return checked


def _check_plotjuggler(path: Path, messages: dict[str, list[Any]], mcap_name: str) -> int:
    root = ET.parse(path).getroot()
    assert root.tag == "root"
    splitter = root.find("tabbed_widget/Tab/Container/DockSplitter")
    assert splitter is not None
    areas = splitter.findall("DockArea")
    assert int(splitter.get("count", "0")) == len(areas) == len(splitter.get("sizes", "").split(";"))
    checked = 0
    for curve in root.iter("curve"):
        topic, fields = _split(curve.get("name", ""), set(messages), "/")
        _resolve(messages, topic, fields)
        checked += 1
    info = root.find("previouslyLoaded_Datafiles/fileInfo")
    assert info is not None
    assert info.get("filename") == mcap_name
    params = info.find("plugin[@ID='DataLoad MCAP']/parameters")
    assert params is not None
    selected = set(params.get("selected_topics", "").split(";"))
    assert selected <= set(messages)
    assert {_split(c.get("name", ""), set(messages), "/")[0] for c in root.iter("curve")} <= selected
    return checked


def test_foxglove_layout_references_only_what_the_mcap_holds(written) -> None:
    out, messages, _ = written
    assert _check_foxglove(out / "walk.foxglove.json", messages) >= 17


def test_plotjuggler_layout_references_only_what_the_mcap_holds(written) -> None:
    out, messages, _ = written
    assert _check_plotjuggler(out / "walk.plotjuggler.xml", messages, "walk.slip.mcap") >= 17


def test_the_checks_catch_a_wrong_path(written, tmp_path: Path) -> None:
    out, messages, _ = written
    bad = tmp_path / "bad.foxglove.json"
    bad.write_text((out / "walk.foxglove.json").read_text().replace("wrench.force.x", "wrench.force.w"))
    with pytest.raises(AssertionError, match="no field 'w'"):
        _check_foxglove(bad, messages)


def test_layout_formats_need_the_mcap() -> None:
    assert parse_formats("mcap,foxglove,plotjuggler") == FORMATS
    with pytest.raises(ConfigError, match="--format foxglove describes the mcap output") as err:
        parse_formats("csv,foxglove")
    assert "--format csv,foxglove,mcap" in str(err.value)


def test_float64_layout_matches_rosbags() -> None:
    store = typestore()
    values = np.array([0.0, -1.5, 3.25e7, np.pi])
    msgs = np.zeros(len(values), dtype=cdr.stamped_dtype(None, cdr.FLOAT64_BODY))
    msgs["encap"], msgs["data"] = cdr.CDR_LE, values
    for k, row in enumerate(cdr.as_bytes(msgs)):
        ref = store.serialize_cdr(
            store.types["std_msgs/msg/Float64"](data=float(values[k])), "std_msgs/msg/Float64"
        )
        assert row.tobytes() == bytes(ref)
