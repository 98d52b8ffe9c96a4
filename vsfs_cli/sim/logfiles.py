"""Files for simulations: the log (format by suffix), its truth beside it, and a `vsfs.toml`.

    <stem>.mcap | <stem>.csv      the sensor log
    <stem>.truth.csv              one row per 1 ms grid step (see TRUTH_COLUMNS)
    <stem>.truth_events.csv       the injected slips
    vsfs.toml                     [robot] mass, com_height (if the directory has none; one that
                                  disagrees with the simulated robot is refused, never kept)

One writer function per log format in `LOG_WRITERS`; the ROS ones share `rosmsgs.ros_messages`, which builds
format-neutral (topic, msgtype, log_ns, message) tuples from any rosbags typestore, so a ROS 1 `.bag`
(`serialize_ros1`, Stores.ROS1_NOETIC) or a ROS 2 bag directory is one more function each.
Every file is written atomically: a temporary file in the same directory, then os.replace.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vsfs_cli.config.loading import CONFIG_NAME, load_config
from vsfs_cli.errors import ConfigError
from vsfs_cli.model.roles import CSV_ROLE_COLUMNS
from vsfs_cli.model.signals import F64, Channel
from vsfs_cli.sim import bags
from vsfs_cli.sim.gait import LEGS
from vsfs_cli.sim.lipm import Simulation
from vsfs_cli.sim.rosmsgs import ros_messages, simulation_metadata
from vsfs_cli.writers.atomic import atomic_path

# The CSV input columns (README, Inputs), in this order.
CSV_COLUMNS = ("stamp_ns", *CSV_ROLE_COLUMNS)
TRUTH_COLUMNS = (
    "stamp_ns", "time_s", "com_x", "com_y", "com_ax", "com_ay", "zmp_x", "zmp_y",
    "applied_left_x", "applied_left_y", "applied_right_x", "applied_right_y",
    "slip_left_x", "slip_left_y", "slip_right_x", "slip_right_y", "contact_left", "contact_right",
)  # fmt: skip
EVENT_COLUMNS = ("leg", "start_stamp_ns", "end_stamp_ns", "start_s", "end_s", "duration_s", "peak_slip_n")

# Decimals in CSV files: about the sensors' resolution, well below their noise.
_DECIMALS = {"imu_a": 3, "imu_q": 5, "force": 1, "torque": 2, "zmp": 4}


def require_log_name(out: Path) -> None:
    """ConfigError unless `out`'s suffix names a log format (checked before any simulating)."""
    if out.suffix.lower() not in LOG_WRITERS:
        raise ConfigError(
            f"cannot simulate into {out.name!r}: name OUT with one of {', '.join(sorted(LOG_WRITERS))}"
        )


def write_simulation(sim: Simulation, path: Path, fmt: str | None = None) -> list[Path]:
    """Write the log at `path` (`fmt`, a key of LOG_FORMATS, or else its suffix chooses the format),
    the truth files beside it and a `vsfs.toml` if the directory has none. Returns the paths
    written, the log first. A ROS 2 bag is a directory: `path` is its name."""
    path = Path(path)
    writer = LOG_FORMATS.get(fmt) if fmt else LOG_WRITERS.get(path.suffix.lower())
    if writer is None:
        known = ", ".join(sorted(LOG_WRITERS)) + "; formats: " + ", ".join(sorted(LOG_FORMATS))
        raise ConfigError(f"cannot write a simulation to {path} ({fmt or 'by suffix'}): use one of {known}")
    toml = path.parent / CONFIG_NAME
    _refuse_disagreeing_config(toml, sim, path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer(sim, path)
    stem = path.parent / (path.name if path.is_dir() else path.stem)
    written = [path, Path(f"{stem}.truth.csv"), Path(f"{stem}.truth_events.csv")]
    _write_truth(sim, written[1])
    _write_truth_events(sim, written[2])
    if not toml.exists():
        robot = f"mass = {sim.spec.mass!r}\ncom_height = {sim.spec.com_height!r}\n"
        if sim.spec.ft_height:  # its sensors sit above the soles (/tf_static): the analysis needs it
            robot += f"ft_sensor_height = {sim.spec.ft_height!r}\n"
        text = (
            f"# Robot parameters for the logs in this directory (written by vsfs simulate).\n[robot]\n{robot}"
        )
        with atomic_path(toml) as tmp:
            tmp.write_text(text, encoding="utf-8")
        written.append(toml)
    return written


def _refuse_disagreeing_config(toml: Path, sim: Simulation, log: Path) -> None:
    refuse_disagreeing_config(toml, sim.spec.mass, sim.spec.com_height, log)


def refuse_disagreeing_config(toml: Path, mass: float, com_height: float, log: Path) -> None:
    """A `vsfs.toml` already beside the log applies to it (config discovery): if its robot is not the
    simulated one, the log would be analysed with the wrong mass or CoM height, silently. Refuse
    before writing anything (`vsfs simulate` asks before simulating); the user moves the log or edits
    the file."""
    if not toml.is_file():
        return
    robot = load_config(toml).robot
    wrong = [
        f"{key} {given:g} (the simulation: {want:g})"
        for key, given, want in (
            ("mass", robot.mass, mass),
            ("com_height", robot.com_height, com_height),
        )
        if given is not None and not math.isclose(given, want, rel_tol=1e-9)
    ]
    if wrong:
        raise ConfigError(
            f"{toml} sets [robot] {', '.join(wrong)} and would apply to {log.name}; simulate into"
            " another folder, or edit or remove that vsfs.toml"
        )


# ---------------------------------------------------------------------------------------------
# CSV


def _fmt(values: F64, decimals: int) -> Any:
    """Fixed-point text without trailing zeros ("1.25", "0", "-3"): small files, exact to `decimals`."""
    rounded = np.round(np.asarray(values, dtype=float), decimals) + 0.0  # + 0.0 turns −0 into 0
    text = np.char.mod(f"%.{decimals}f", rounded)
    if decimals:
        text = np.char.rstrip(np.char.rstrip(text, "0"), ".")
    return np.where(text == "-0", "0", text)


def _write_table(path: Path, header: tuple[str, ...], columns: list[Any]) -> None:
    rows = np.stack(columns, axis=1) if columns else np.empty((0, len(header)), dtype=str)
    lines = [",".join(header)] + [",".join(row) for row in rows.tolist()]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _interp(channel: Channel, name: str, at_ns: np.ndarray) -> F64:
    t0 = channel.header_ns[0]
    values: F64 = np.interp(
        (at_ns - t0).astype(float), (channel.header_ns - t0).astype(float), channel.fields[name]
    )
    return values


def _write_csv(sim: Simulation, path: Path) -> None:
    """The CSV input of the README: one row per IMU sample (its header stamp), the others interpolated."""
    if "zmp" not in sim.channels or sim.spec.wrench_frame != "world":
        raise ConfigError(f"cannot write {path}: the CSV layout needs a ZMP channel and world-frame wrenches")
    imu = sim.channels["imu"]
    stamp = imu.header_ns
    cols: list[Any] = [stamp.astype(str)]
    cols += [_fmt(imu.fields[k], _DECIMALS["imu_a"]) for k in ("ax", "ay", "az")]
    cols += [_fmt(imu.fields[k], _DECIMALS["imu_q"]) for k in ("qw", "qx", "qy", "qz")]
    for leg in LEGS:
        ch = sim.channels[leg]
        cols += [_fmt(_interp(ch, k, stamp), _DECIMALS["force"]) for k in ("fx", "fy", "fz")]
        cols += [_fmt(_interp(ch, k, stamp), _DECIMALS["torque"]) for k in ("tx", "ty", "tz")]
    cols += [_fmt(_interp(sim.channels["zmp"], k, stamp), _DECIMALS["zmp"]) for k in ("x", "y")]
    _write_table(path, CSV_COLUMNS, cols)


def _write_truth(sim: Simulation, path: Path) -> None:
    tr = sim.truth
    pairs = [(tr.com, 5), (tr.com_acc, 4), (tr.zmp, 5)]
    pairs += [(tr.applied_left, 1), (tr.applied_right, 1), (tr.slip_left, 1), (tr.slip_right, 1)]
    cols: list[Any] = [tr.stamp_ns.astype(str), _fmt(tr.time_s, 3)]
    for values, decimals in pairs:
        cols += [_fmt(values[:, 0], decimals), _fmt(values[:, 1], decimals)]
    cols += [tr.contact[:, 0].astype(int).astype(str), tr.contact[:, 1].astype(int).astype(str)]
    _write_table(path, TRUTH_COLUMNS, cols)


def _write_truth_events(sim: Simulation, path: Path) -> None:
    t0 = int(sim.truth.stamp_ns[0])
    rows = [
        [
            e.leg,
            str(e.start_ns),
            str(e.end_ns),
            f"{(e.start_ns - t0) / 1e9:.3f}",
            f"{(e.end_ns - t0) / 1e9:.3f}",
            f"{e.duration_s:.3f}",
            f"{e.peak_n:.2f}",
        ]
        for e in sim.events
    ]
    columns = [np.array(c) for c in zip(*rows, strict=True)] if rows else []
    _write_table(path, EVENT_COLUMNS, columns)


# ---------------------------------------------------------------------------------------------
# MCAP (ROS 2 profile)


def _write_mcap(sim: Simulation, path: Path) -> None:
    from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
    from mcap.writer import CompressionType, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    with atomic_path(path) as tmp, tmp.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile=Profile.ROS2, library="vsfs simulate")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for role, ch in sim.channels.items():
            if ch.msgtype not in schemas:
                msgdef, _ = store.generate_msgdef(ch.msgtype, ros_version=2)
                schemas[ch.msgtype] = writer.register_schema(ch.msgtype, SchemaEncoding.ROS2, msgdef.encode())
            channels[role] = writer.register_channel(ch.topic, MessageEncoding.CDR, schemas[ch.msgtype])
        by_topic = {ch.topic: channels[role] for role, ch in sim.channels.items()}
        sequence = dict.fromkeys(by_topic, 0)
        for topic, msgtype, log_ns, msg in ros_messages(sim, store):
            data = bytes(store.serialize_cdr(msg, msgtype))
            writer.add_message(by_topic[topic], log_time=log_ns, data=data, publish_time=log_ns,
                               sequence=sequence[topic])  # fmt: skip
            sequence[topic] += 1
        writer.add_metadata("vsfs", sim.metadata)
        writer.add_metadata("vsfs_simulation", simulation_metadata(sim))
        writer.finish()


def _bags(name: str) -> Callable[[Simulation, Path], None]:
    def write(sim: Simulation, path: Path) -> None:
        getattr(bags, name)(sim, path)

    return write


LOG_WRITERS: dict[str, Callable[[Simulation, Path], None]] = {
    ".mcap": _write_mcap,
    ".csv": _write_csv,
    ".bag": _bags("write_rosbag1"),
    ".db3": _bags("write_db3"),
}
# Every format by name (bags.py has the ROS 1 / ROS 2 bag and the other MCAP profiles).
LOG_FORMATS: dict[str, Callable[[Simulation, Path], None]] = {
    "mcap": _write_mcap,
    "csv": _write_csv,
    "mcap-ros1": _bags("write_mcap_ros1"),
    "mcap-json": _bags("write_mcap_json"),
    "bag": _bags("write_rosbag1"),
    "bag-bz2": _bags("write_rosbag1_bz2"),
    "bag-plain": _bags("write_rosbag1_plain"),
    "rosbag2-sqlite3": _bags("write_rosbag2_sqlite3"),
    "rosbag2-mcap": _bags("write_rosbag2_mcap"),
    "rosbag2-sqlite3-zstd": _bags("write_rosbag2_sqlite3_zstd"),
    "rosbag2-mcap-zstd": _bags("write_rosbag2_mcap_zstd"),
    "db3": _bags("write_db3"),
}


def example_log(directory: Path | str | None = None, suffix: str = ".csv") -> Path:
    """A short simulated walk (2 steps, about 7 s; 114 kg, CoM at 0.8 m, with its `vsfs.toml`) written
    as `walk<suffix>` into `directory` (None: a new temporary folder, removed when Python exits): for
    examples and quick tries.

        >>> example_log().name
        'walk.csv'
    """
    from vsfs_cli.sim.gait import GaitSpec
    from vsfs_cli.sim.lipm import simulate

    folder = _temporary_folder() if directory is None else Path(directory)
    return write_simulation(simulate(GaitSpec(steps=2)), folder / f"walk{suffix}")[0]


def _temporary_folder() -> Path:
    """A new folder in the temp dir that goes when the interpreter does: examples leave nothing behind."""
    import atexit
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="vsfs-example-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder
