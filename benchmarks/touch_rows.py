# ruff: noqa: E501  (one line per row)
"""One foot's rows, ms by ms, around a moment of a physics scenario: the truth's contact and load beside
the sensor's, the truth's contact-point speed (raw and at 10 ms) beside the estimate's, and what the
fused detector made of each row (issue 23: where a slide's peak-speed error comes from).

    python benchmarks/touch_rows.py imperfect_tf_offset_slip right 6.270 6.335

Columns: the row (ms of the truth grid), truth contact (the floor pushing with > 1 % of the weight) and
slip label, truth F_z and the F/T sensor's F_z in its own axes (/ m·g: the sensor reads the foot's
inertia too), the truth's material-point speed, its 10 ms band (score.band_speed: the judge's),
the estimate's horizontal speed, the detector's contact and score.
"""

from __future__ import annotations

import bench_physics as bp
import numpy as np

from vsfs_cli.sim.physics.score import band_speed, on_truth_grid
from vsfs_cli.sim.physics.truth import PERIOD_S, slip_labels


def main() -> None:
    args, sim, r = bp.slide_window(__doc__)
    leg, i = args.leg, ("left", "right").index(args.leg)
    rec, t0, weight = sim.record, int(sim.stamp_ns[0]), sim.spec.mass * 9.81
    ns = r.slip["stamp_ns"].to_numpy(np.int64)

    def on_grid(values: np.ndarray) -> np.ndarray:
        return np.asarray(on_truth_grid(sim.stamp_ns, ns, values))

    est = on_grid(np.hypot(r.slip[f"vel_{leg}_x"], r.slip[f"vel_{leg}_y"]).to_numpy())
    contact = on_grid(r.slip[f"contact_{leg}"].to_numpy(float))
    score = on_grid(r.slip[f"score_{leg}"].to_numpy(float))
    band = band_speed(rec.point_vel[i], PERIOD_S)
    raw = np.hypot(rec.point_vel[i, :, 0], rec.point_vel[i, :, 1])
    labels = slip_labels(rec)
    for e in r.events.itertuples():
        a, b = (e.start_stamp_ns - t0) / 1e9, (e.end_stamp_ns - t0) / 1e9
        if e.leg == leg and a < args.stop_s and b > args.start_s:
            print(f"event {a:.3f}..{b:.3f} s, peak {e.peak_speed_mps:.3f} m/s")
    print("  ms  truth_contact label truth_Fz/W sensor_Fz/W truth_speed band_10ms estimate contact score")
    for k in range(round(args.start_s / PERIOD_S), round(args.stop_s / PERIOD_S)):
        print(
            f"{k:5d} {int(rec.contact[k, i]):13d} {int(labels[i, k]):5d} {rec.grf[i, k, 2] / weight:10.3f} {rec.force[i, k, 2] / weight:11.3f} "
            f"{raw[k]:11.3f} {band[k]:9.3f} {est[k]:8.3f} {contact[k]:7.0f} {score[k]:5.2f}"
        )


if __name__ == "__main__":
    main()
