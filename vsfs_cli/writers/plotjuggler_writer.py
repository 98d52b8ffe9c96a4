"""`<stem>.plotjuggler.xml`: a PlotJuggler layout for `<stem>.slip.mcap` (`--format plotjuggler`, with mcap).

PlotJuggler's layout file (File, Load layout) is XML under `<root>`: a `tabbed_widget` holds `Tab`s,
a tab a `Container` whose `DockSplitter` (orientation "-" stacks vertically, `sizes` the fractions)
holds `DockArea`s, each with one `plot` of `curve`s. A curve is named by topic and field path joined
by "/" (`/vsfs/slip_magnitude/left/data`), as PlotJuggler's ROS 2 parser names them.
`previouslyLoaded_Datafiles` names the MCAP relative to the layout's folder, with the parameters of
PlotJuggler's MCAP loader (`DataLoad MCAP`: the topics to load, log time as the time axis), so
loading the layout with its data source loads `<stem>.slip.mcap` too.
"""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree as ET

from vsfs_cli.model.signals import Analysis
from vsfs_cli.writers.atomic import atomic_write
from vsfs_cli.writers.base import OutputJob
from vsfs_cli.writers.layouts import Line, extent, mcap_name, panels

SUFFIX = ".plotjuggler.xml"
OUTPUTS = (SUFFIX,)
REQUIRES = ("mcap",)  # the layout describes the MCAP of the same run
LOADER = "DataLoad MCAP"


def write(job: OutputJob) -> list[Path]:
    path = job.out_dir / f"{job.stem}{SUFFIX}"
    text = layout_xml(job.analysis, mcap_name(job.stem), job.detect.slip_threshold if job.detect else None)
    with atomic_write(path) as f:
        f.write(text)
    return [path]


def curve_name(line: Line) -> str:
    return "/".join([line.topic, *line.path])


def layout_xml(analysis: Analysis, mcap_file: str, threshold: float | None = None) -> str:
    root = ET.Element("root")
    tabs = ET.SubElement(root, "tabbed_widget", {"name": "Main Window", "parent": "main_window"})
    tab = ET.SubElement(tabs, "Tab", tab_name="vsfs", containers="1")
    container = ET.SubElement(tab, "Container")
    views = panels(analysis)
    share = ";".join([f"{1 / len(views):.6f}"] * len(views))
    splitter = ET.SubElement(container, "DockSplitter", orientation="-", count=str(len(views)), sizes=share)
    duration = _duration_s(analysis)
    topics: list[str] = []
    for panel in views:
        area = ET.SubElement(splitter, "DockArea", name=panel.title)
        plot = ET.SubElement(area, "plot", mode="TimeSeries", style="Steps" if panel.states else "Lines",
                             flip_x="false", flip_y="false")  # fmt: skip
        bottom, top = extent(analysis, panel, threshold)
        ET.SubElement(plot, "range", left="0.000000", right=f"{duration:.6f}", bottom=f"{bottom:.6f}",
                      top=f"{top:.6f}")  # fmt: skip
        ET.SubElement(plot, "limitY")
        for line in panel.lines:
            ET.SubElement(plot, "curve", name=curve_name(line), color=line.color)
            if line.topic not in topics:
                topics.append(line.topic)
    ET.SubElement(tabs, "currentTabIndex", index="0")
    ET.SubElement(root, "use_relative_time_offset", enabled="1")
    files = ET.SubElement(root, "previouslyLoaded_Datafiles")
    info = ET.SubElement(files, "fileInfo", filename=mcap_file, prefix="")
    plugin = ET.SubElement(info, "plugin", ID=LOADER)
    ET.SubElement(plugin, "parameters", use_timestamp="0", use_mcap_log_time="1", clamp_large_arrays="1",
                  max_array_size="500", selected_topics=";".join(topics))  # fmt: skip
    ET.indent(root, space=" ")
    return "<?xml version='1.0' encoding='UTF-8'?>\n" + ET.tostring(root, encoding="unicode") + "\n"


def _duration_s(analysis: Analysis) -> float:
    stamp = analysis.estimate.stamp_ns
    return (int(stamp[-1]) - int(stamp[0])) / 1e9 if len(stamp) else 1.0
