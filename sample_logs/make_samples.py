"""Regenerate the sample logs in this directory, deterministically: python sample_logs/make_samples.py

Both logs are the same walk with the same seed, so they differ only inside the injected slips.
See README.md in this directory for what each file holds.
"""

from __future__ import annotations

import os
import sys
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # run from a checkout without installing


from vsfs_cli.model.signals import Channel  # noqa: E402
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip  # noqa: E402
from vsfs_cli.sim.lipm import Simulation, simulate  # noqa: E402
from vsfs_cli.sim.logfiles import write_simulation  # noqa: E402

# Every sample starts with the robot standing still long enough for the IMU bias lock (0.5 s of
# stillness before the exact LIPM's CoM starts to lean into the first weight shift), so a first
# analysis gives no warning.
# The paper's slow gait (SURALP, 114 kg, SS 0.6 s, DS 0.9 s), three steps. The sensor rates are halved
# from the simulator's defaults (IMU and F/T 500 Hz, ZMP 250 Hz) to keep the samples small; the
# analysis grid stays 1 ms. For full-rate samples drop the three rate arguments (about twice the size).
GAIT = GaitSpec(
    mass=114.0,
    com_height=0.8,
    steps=3,
    single_support=0.6,
    double_support=0.9,
    stand_start=2.0,
    stand_end=0.5,
    imu_rate=500.0,
    ft_rate=500.0,
    zmp_rate=250.0,
    seed=2025,
)

# Friction deficits during stance, on both legs, along x and y of the heading frame.
SLIPS = (
    InjectedSlip(leg="right", start_s=2.15, duration_s=0.3, force_n=25.0, direction_deg=-90.0),
    InjectedSlip(leg="left", start_s=3.6, duration_s=0.2, force_n=40.0, direction_deg=0.0),
    InjectedSlip(leg="right", start_s=5.1, duration_s=0.25, force_n=35.0, direction_deg=90.0),
    InjectedSlip(leg="left", start_s=6.1, duration_s=0.12, force_n=50.0, direction_deg=180.0),
)

SAMPLES = {
    "slow_gait_slips": replace(GAIT, slips=SLIPS),
    "clean_gait": GAIT,
}
FORMATS = (".mcap", ".csv")

# ROS 2 bags (zstd file compression) of a short walk: one step, 200 Hz sensors, 100 Hz ZMP, one slip.
SHORT = replace(
    GAIT,
    steps=1,
    stand_start=1.5,
    stand_end=0.2,
    imu_rate=200.0,
    ft_rate=200.0,
    zmp_rate=100.0,
    seed=5,
    slips=(InjectedSlip(leg="right", start_s=1.65, duration_s=0.3, force_n=40.0, direction_deg=0.0),),
)
ROS2_BAGS = {"rosbag2-sqlite3-zstd": "short_gait_ros2_sqlite3", "rosbag2-mcap-zstd": "short_gait_ros2_mcap"}

# Feet known only through TF: no ZMP channel, wrenches in the sensor frames l_ft / r_ft (30° heading),
# 0.1 m above the soles (so the torques are not zero); one step, sensors at 250 Hz, TF at 100 Hz.
TF_FEET = replace(
    GAIT,
    steps=1,
    stand_start=1.3,
    stand_end=0.3,
    imu_rate=250.0,
    ft_rate=250.0,
    heading_deg=30.0,
    publish_zmp=False,
    publish_tf=True,
    ft_height=0.1,
    wrench_frame="foot",
    seed=7,
    slips=(InjectedSlip(leg="right", start_s=1.4, duration_s=0.3, force_n=40.0, direction_deg=0.0),),
)
# A log with a 100 ms gap in every channel (a recorder stall) at 2.1 s: two segments.
GAP = replace(GAIT, steps=1, stand_start=1.5, stand_end=0.3, imu_rate=250.0, ft_rate=250.0, seed=11)
GAP_S = (2.1, 0.1)


def with_gap(sim: Simulation, start_s: float, duration_s: float) -> Simulation:
    """The simulation with every sample whose header stamp falls in the gap removed."""
    t0 = sim.spec.start_ns + round(start_s * 1e9)
    t1 = t0 + round(duration_s * 1e9)
    channels = {}
    for role, ch in sim.channels.items():
        keep = (ch.header_ns < t0) | (ch.header_ns >= t1)
        fields = {k: v[keep] for k, v in ch.fields.items()}
        channels[role] = Channel(
            ch.topic, ch.msgtype, ch.header_ns[keep], ch.log_ns[keep], fields, ch.frame_id
        )
    return replace(sim, channels=channels)


def _show(paths: list[Path]) -> None:
    for path in paths:
        size = sum(f.stat().st_size for f in path.rglob("*")) if path.is_dir() else path.stat().st_size
        print(f"{path.relative_to(HERE.parent)}  {size / 1e3:8.1f} kB")


def main() -> None:
    for stem, spec in SAMPLES.items():
        sim = simulate(spec)
        for suffix in FORMATS:
            _show(write_simulation(sim, HERE / f"{stem}{suffix}"))
    # ROS 1: the slip gait itself (lz4 chunks); its truth is slow_gait_slips.truth*.csv, rewritten unchanged
    _show(write_simulation(simulate(SAMPLES["slow_gait_slips"]), HERE / "slow_gait_slips.bag")[:1])
    short = simulate(SHORT)
    for fmt, name in ROS2_BAGS.items():
        written = write_simulation(short, HERE / name, fmt)
        _show(written[:1])
    for suffix in (".truth.csv", ".truth_events.csv"):  # one truth for both bags: short_gait.*
        os.replace(HERE / f"short_gait_ros2_sqlite3{suffix}", HERE / f"short_gait{suffix}")
        (HERE / f"short_gait_ros2_mcap{suffix}").unlink()
    _show([HERE / "short_gait.truth.csv"])
    _show(write_simulation(simulate(TF_FEET), HERE / "tf_feet.mcap"))
    _show(write_simulation(with_gap(simulate(GAP), *GAP_S), HERE / "gap_gait.mcap"))


if __name__ == "__main__":
    main()
