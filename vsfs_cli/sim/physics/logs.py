"""A physics simulation as files: the log through the project's simulate writers, and the truth.

<stem>.mcap | .bag | .csv | <dir>   the log (sim.logfiles.LOG_FORMATS / LOG_WRITERS)
<stem>.truth.csv                    per 1 ms step: CoM, per foot contact, slip label, contact-point
                                    velocity and speed, ground force, CoP, sole centre; the push; the
                                    base (truth) and the leg odometry's base (what the log's /tf says)
<stem>.truth_events.csv             the slips (truth.py): leg, start, end, peak speed, distance, phase
vsfs.toml                           [robot] mass, com_height, ft_sensor_height (if the folder has none)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vsfs_cli.errors import ConfigError
from vsfs_cli.model.signals import Channel
from vsfs_cli.sim.logfiles import LOG_FORMATS, LOG_WRITERS, _fmt, _refuse_disagreeing_config, _write_table
from vsfs_cli.sim.physics.channels import RATES, LogSpec, build_channels, tf_edges
from vsfs_cli.sim.physics.model import FT_HEIGHT
from vsfs_cli.sim.physics.plan import Reference
from vsfs_cli.sim.physics.robot import MAX_TRANSFORMS, MIN_TRANSFORMS
from vsfs_cli.sim.physics.run import Record, run
from vsfs_cli.sim.physics.spec import TF_LAYOUTS, Scenario
from vsfs_cli.sim.physics.truth import LEGS, TruthEvent, slip_events, slip_labels, speeds
from vsfs_cli.writers.atomic import atomic_path

EVENT_COLUMNS = ("leg", "start_stamp_ns", "end_stamp_ns", "start_s", "end_s", "duration_s",
                 "peak_speed_mps", "distance_m", "phase")  # fmt: skip


@dataclass(frozen=True)
class PhysicsSimulation:
    """A simulated log (`channels`, as sim.logfiles' writers take them), its recording and its truth."""

    scenario: Scenario
    spec: LogSpec
    channels: dict[str, Channel]
    csv_channels: dict[str, Channel]
    record: Record
    reference: Reference
    odom: Any  # (N, 3) the leg-odometry base position the log's /tf carries
    events: tuple[TruthEvent, ...]
    generation_s: float = 0.0

    @property
    def stamp_ns(self) -> Any:
        return self.spec.start_ns + np.arange(len(self.record), dtype=np.int64) * 1_000_000

    @property
    def duration_s(self) -> float:
        """The log's length, s (first to last sample), not the time it took to simulate."""
        return (len(self.record) - 1) / 1000

    @property
    def metadata(self) -> dict[str, str]:
        return {"mass": f"{self.spec.mass:g}", "com_height": f"{self.spec.com_height:.4f}"}

    @property
    def extra_metadata(self) -> dict[str, str]:
        return {"generator": "vsfs simulate --engine physics", "scenario": self.scenario.name,
                "tf_layout": self.spec.tf_layout}  # fmt: skip

    @property
    def robot_description(self) -> str:
        """The biped's URDF (sim/physics/urdf.py), as the joints layout's /robot_description has it."""
        from vsfs_cli.sim.physics.urdf import biped_urdf

        return biped_urdf()

    def tf_edges(self, role: str, i: int) -> list[tuple[int, str, str, tuple[float, ...]]]:
        return tf_edges(self.spec, self.channels[role], role, i)


def simulate_physics(
    scn: Scenario,
    tf_layout: str | None = None,
    tf_transforms: int = MIN_TRANSFORMS,
    tf_rate: float | None = None,
) -> PhysicsSimulation:
    """Run the scenario in MuJoCo and build its log channels and truth. tf_layout (default: the
    scenario's): "simple" (base -> feet on /tf), "robot" (robot.py: joint chains, tf_transforms a /tf
    message) or "joints" (the robot layout's /joint_states and /robot_description, /tf with odom ->
    base_link only); tf_rate: /tf's Hz (default: the scenario's tf_rate, else channels.RATES; the
    robot layout's /joint_states too)."""
    import time

    tf_layout = tf_layout or scn.tf_layout
    check_layout(tf_layout, tf_transforms, tf_rate)
    t0 = time.perf_counter()
    rec, ref = run(scn)
    spec = LogSpec(
        mass=rec.mass, com_height=rec.com_height, imu_noise=scn.imu_noise, gyro_noise=scn.gyro_noise,
        force_noise=scn.force_noise, imu_bias=scn.imu_bias, heading_deg=scn.heading_deg, seed=scn.seed,
        publish_zmp=scn.publish_zmp, tf_layout=tf_layout, tf_transforms=tf_transforms,
        tf_rate=tf_rate or scn.tf_rate or RATES["tf"], imu_rate=scn.imu_rate, gyro_bias=scn.gyro_bias,
        force_drift=scn.force_drift, tf_jitter_ns=round(scn.tf_jitter_ms * 1e6),
        tf_offset_ns=round(scn.tf_offset_ms * 1e6), encoder_bits=scn.encoder_bits,
        backlash_deg=scn.backlash_deg,
    )  # fmt: skip
    channels, csv_channels, odom = build_channels(rec, spec)
    events = tuple(slip_events(rec))
    return PhysicsSimulation(scn, spec, channels, csv_channels, rec, ref, odom, events,
                             time.perf_counter() - t0)  # fmt: skip


def check_layout(tf_layout: str, tf_transforms: int, tf_rate: float | None = None) -> None:
    """ConfigError unless the TF layout settings are ones build_channels takes."""
    if tf_layout not in TF_LAYOUTS:
        raise ConfigError(f"--tf-layout {tf_layout!r}: use one of {', '.join(TF_LAYOUTS)}")
    if tf_layout == "robot" and not MIN_TRANSFORMS <= tf_transforms <= MAX_TRANSFORMS:
        raise ConfigError(f"--tf-transforms {tf_transforms}: the robot layout has at least {MIN_TRANSFORMS}"
                          f" and at most {MAX_TRANSFORMS}")  # fmt: skip
    if tf_rate is not None and not 0 < tf_rate <= 1000:
        raise ConfigError(f"TF rate {tf_rate:g} Hz: must be in (0, 1000]")


def with_layout(
    sim: PhysicsSimulation, tf_layout: str, tf_transforms: int = MIN_TRANSFORMS, tf_rate: float | None = None
) -> PhysicsSimulation:
    """The same recording published in another TF layout (no new MuJoCo run; the same noise draws)."""
    check_layout(tf_layout, tf_transforms, tf_rate)
    spec = dataclasses.replace(sim.spec, tf_layout=tf_layout, tf_transforms=tf_transforms,
                               tf_rate=sim.spec.tf_rate if tf_rate is None else tf_rate)  # fmt: skip
    channels, csv_channels, odom = build_channels(sim.record, spec)
    return dataclasses.replace(sim, spec=spec, channels=channels, csv_channels=csv_channels, odom=odom)


def write_physics(sim: PhysicsSimulation, path: Path, fmt: str | None = None) -> list[Path]:
    """Write the log at `path` (format `fmt` of sim.logfiles.LOG_FORMATS, else by suffix), the truth beside
    it and a vsfs.toml if the folder has none. Returns the paths, the log first."""
    path = Path(path)
    writer = LOG_FORMATS.get(fmt) if fmt else LOG_WRITERS.get(path.suffix.lower())
    if writer is None:
        known = ", ".join(sorted(LOG_WRITERS)) + "; formats: " + ", ".join(sorted(LOG_FORMATS))
        raise ConfigError(f"cannot write a simulation to {path} ({fmt or 'by suffix'}): use one of {known}")
    toml = path.parent / "vsfs.toml"
    _refuse_disagreeing_config(toml, sim, path)  # type: ignore[arg-type]  # reads spec.mass, com_height
    path.parent.mkdir(parents=True, exist_ok=True)
    is_csv = fmt == "csv" or (fmt is None and path.suffix.lower() == ".csv")
    view = (
        dataclasses.replace(
            sim, channels=sim.csv_channels, spec=dataclasses.replace(sim.spec, wrench_frame="world")
        )
        if is_csv
        else sim
    )
    writer(view, path)  # type: ignore[arg-type]
    stem = path.parent / (path.name if path.is_dir() else path.stem)
    written = [path, Path(f"{stem}.truth.csv"), Path(f"{stem}.truth_events.csv")]
    if sim.spec.tf_layout == "joints":  # the URDF beside the log too, for `vsfs analyze --urdf`
        urdf = Path(f"{stem}.urdf")
        with atomic_path(urdf) as tmp:
            tmp.write_text(sim.robot_description, encoding="utf-8")
        written.append(urdf)
    write_truth(sim, written[1])
    write_truth_events(sim, written[2])
    if not toml.exists():
        text = (
            "# Robot parameters for the logs in this directory (written by vsfs simulate --engine physics).\n"
            f"[robot]\nmass = {sim.spec.mass!r}\ncom_height = {sim.spec.com_height!r}\n"
            f"ft_sensor_height = {FT_HEIGHT:g}\n"
        )
        with atomic_path(toml) as tmp:
            tmp.write_text(text, encoding="utf-8")
        written.append(toml)
    return written


def truth_columns() -> tuple[str, ...]:
    cols = ["stamp_ns", "time_s", "com_x", "com_y", "com_z", "com_vx", "com_vy"]
    for leg in LEGS:
        cols += [f"contact_{leg}", f"slip_{leg}", f"vel_{leg}_x", f"vel_{leg}_y", f"speed_{leg}",
                 f"grf_{leg}_x", f"grf_{leg}_y", f"grf_{leg}_z", f"cop_{leg}_x", f"cop_{leg}_y",
                 f"sole_{leg}_x", f"sole_{leg}_y"]  # fmt: skip
    return (*cols, "push_x", "push_y", "base_x", "base_y", "base_z", "odom_x", "odom_y", "odom_z")


def write_truth(sim: PhysicsSimulation, path: Path) -> None:
    rec = sim.record
    labels, speed = slip_labels(rec), speeds(rec)
    n = len(rec)
    cols: list[Any] = [sim.stamp_ns.astype(str), _fmt(np.arange(n) / 1000, 3)]
    cols += [_fmt(rec.com[:, j], 5) for j in range(3)] + [_fmt(rec.com_vel[:, j], 4) for j in range(2)]
    for i in (0, 1):
        cols += [rec.contact[:, i].astype(int).astype(str), labels[i].astype(int).astype(str)]
        cols += [_fmt(rec.point_vel[i, :, j], 4) for j in range(2)] + [_fmt(speed[i], 4)]
        cols += [_fmt(rec.grf[i, :, j], 1) for j in range(3)] + [_fmt(rec.cop[i, :, j], 4) for j in range(2)]
        cols += [_fmt(rec.sole[i, :, j], 5) for j in range(2)]
    cols += [_fmt(rec.push[:, j], 1) for j in range(2)]
    cols += [_fmt(rec.base_pos[:, j], 5) for j in range(3)] + [_fmt(sim.odom[:, j], 5) for j in range(3)]
    _write_table(path, truth_columns(), cols)


def write_truth_events(sim: PhysicsSimulation, path: Path) -> None:
    t0 = int(sim.stamp_ns[0])
    rows = [
        [e.leg, str(t0 + e.start * 1_000_000), str(t0 + e.end * 1_000_000), f"{e.start / 1000:.3f}",
         f"{e.end / 1000:.3f}", f"{e.duration_s:.3f}", f"{e.peak_speed:.4f}", f"{e.distance:.4f}", e.phase]
        for e in sim.events
    ]  # fmt: skip
    columns = [np.array(c) for c in zip(*rows, strict=True)] if rows else []
    _write_table(path, EVENT_COLUMNS, columns)
