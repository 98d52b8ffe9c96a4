"""(b) of the benchmark: the script a user writes today for the same analysis.

Decode every message with mcap-ros2-support, build pandas frames, resample to 1 ms, and step a
filterpy KalmanFilter (the paper's eq. 7 model, x = [c, ċ, c̈, p^f], z = c̈) once per sample for x and y.
It computes less than `vsfs analyze` (no observer, split, contact or events): a lower bound on the
peer's time, so b/a is conservative.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

GRAVITY = 9.806


def _model(period: float, z_c: float, q: float, r: float):
    from filterpy.kalman import KalmanFilter

    T = period
    kf = KalmanFilter(dim_x=4, dim_z=1, dim_u=1)
    w2 = GRAVITY / z_c
    # The paper's eq. (7) A and B (README), as the user would type them from the paper.
    kf.F = np.array(
        [
            [1.0, T, T * T / 2, 0.0],
            [0.0, 1.0, T, 0.0],
            [0.0, w2 * T, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    kf.B = np.array([[0.0], [0.0], [-w2 * T], [T]])
    kf.H = np.array([[0.0, 0.0, 1.0, 0.0]])
    kf.Q = np.eye(4) * q
    kf.R = np.array([[r]])
    kf.P = np.eye(4) * 1e-3
    return kf


def run(path: Path, topics: dict[str, str], z_c: float = 0.8) -> dict[str, np.ndarray]:
    import pandas as pd
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    rows: dict[str, list[tuple[float, ...]]] = {role: [] for role in topics}
    by_topic = {topic: role for role, topic in topics.items()}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=list(by_topic)):
            role = by_topic[channel.topic]
            t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if role == "imu":
                a = msg.linear_acceleration
                rows[role].append((t, a.x, a.y, a.z))
            elif role == "zmp":
                rows[role].append((t, msg.point.x, msg.point.y))
            else:
                fz = msg.wrench.force
                rows[role].append((t, fz.x, fz.y, fz.z))
    names = {
        "imu": ["ax", "ay", "az"],
        "zmp": ["x", "y"],
        "left": ["fx", "fy", "fz"],
        "right": ["fx", "fy", "fz"],
    }
    frames = []
    for role, data in rows.items():
        df = pd.DataFrame(data, columns=["t", *names[role]])
        df.index = pd.to_datetime(df.pop("t"), unit="ns")
        frames.append(df.add_prefix(f"{role}_").resample("1ms").mean())
    grid = pd.concat(frames, axis=1).interpolate(limit_direction="both")
    out = {}
    for axis in ("x", "y"):
        kf = _model(1e-3, z_c, 1e-10, 1e-4)
        acc = grid[f"imu_a{axis}"].to_numpy()
        zmp = grid[f"zmp_{axis}"].to_numpy()
        states = np.empty((len(grid), 4))
        prev = zmp[0]
        for k in range(len(grid)):
            kf.predict(u=(zmp[k] - prev) / 1e-3)
            kf.update(acc[k])
            states[k] = kf.x[:, 0]
            prev = zmp[k]
        out[axis] = states
    return out
