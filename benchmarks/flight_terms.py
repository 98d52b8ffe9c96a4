# ruff: noqa: E501  (one line per row; the maths as maths)
"""One foot's estimated contact-point velocity split into its terms, each beside the truth's, ms by ms
(issue 23: which term a slide's peak-speed error is in).

    python benchmarks/flight_terms.py patch_one right 6.296 6.332

The fused detector's estimate is v = v_b + mean R(ω × r) + R ṙ (core/motion.py): the smoother's base
velocity, the 10 ms mean of the gyro's turn of the contact point r, and the TF's rate of the foot's
material point at the row's contact point c (held over the ±h rows, align/kinematics.py). The truth is
brought to the same terms at the *estimate's* point c: the foot's world pose from the truth's base pose
and the joints' forward kinematics, its material point at c differenced over the same ±5 rows. So:
- `band` (the judge's 10 ms speed at the truth's own point) against `at_c` (the truth's speed at the
  estimate's point): what the choice of point costs;
- `at_c` against `est`: what the sensors and the estimator cost, split into Δv_b (the smoother's base
  velocity less the truth's 10 ms one), Δturn (mean R(ω × r) less the truth's, with each row's own r as
  the estimate takes it), ΔRṙ (the TF's rate less the truth's joints' at c) and `mix`, the rest: the
  turn's window taking each row's own point where c changes within it, while at_c (and R ṙ) hold row
  k's. Each is its x, y part along the truth's velocity at c, cm/s (negative: the estimate slower);
  they add up to est − at_c. `gyro`: |ω − ω_truth| (rad/s), the truth's base rate from its
  quaternion's central difference.
c and the truth's CoP are in the foot frame (mm; the truth's is (0, 0) in the air: the sole's centre).

Each run is simulated, written as MCAP and analysed in process, with the stage functions wrapped to
keep their inputs (kinematics._held_from_load, fused.relative_velocities, fused.estimate_motion).
"""

from __future__ import annotations

from typing import Any

import bench_physics as bp
import numpy as np

import vsfs_cli.align.kinematics as kinematics
import vsfs_cli.core.fused as fused
from vsfs_cli.model.rotation import conjugate, cross, quat_mul, rotate
from vsfs_cli.sim.physics.score import band_speed, on_truth_grid
from vsfs_cli.sim.physics.truth import PERIOD_S

H = 5  # the estimate's ±rate_rows (MotionParams, RATE_ROWS) on the 1 ms grid


def _kept(captured: dict[str, Any]) -> None:
    """Wrap the stages whose inputs the split needs; what they return is unchanged."""
    held, rel, motion = kinematics._held_from_load, fused.relative_velocities, fused.estimate_motion

    def held_from_load(cop: np.ndarray, *args: Any, **kw: Any) -> np.ndarray:
        out = held(cop, *args, **kw)
        captured.setdefault("cop", []).append(out.copy())  # left, then right (one block on the bench)
        return out

    def relative_velocities(quat: np.ndarray, gyro: np.ndarray, feet: list[Any], *args: Any) -> np.ndarray:
        captured.update(quat=quat.copy(), gyro=gyro.copy(), feet=[(r.copy(), rr.copy()) for r, rr in feet])
        return rel(quat, gyro, feet, *args)

    def estimate_motion(acc: np.ndarray, u: np.ndarray, *args: Any, **kw: Any) -> Any:
        m = motion(acc, u, *args, **kw)
        captured.update(vb=m.base_vel.copy())
        return m

    kinematics._held_from_load = held_from_load  # type: ignore[assignment]
    fused.relative_velocities = relative_velocities  # type: ignore[assignment]
    fused.estimate_motion = estimate_motion  # type: ignore[assignment]


def _window_mean(x: np.ndarray, h: int) -> np.ndarray:
    c = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    k = np.arange(len(x))
    lo, hi = np.maximum(k - h, 0), np.minimum(k + h + 1, len(x))
    return np.asarray((c[hi] - c[lo]) / (hi - lo)[:, None])


def main() -> None:
    captured: dict[str, Any] = {}
    _kept(captured)
    args, sim, r = bp.slide_window(__doc__)
    leg, i, T = args.leg, ("left", "right").index(args.leg), PERIOD_S
    rec = sim.record
    ns = r.slip["stamp_ns"].to_numpy(np.int64)

    def on_grid(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(len(x), -1)
        return np.column_stack([on_truth_grid(sim.stamp_ns, ns, x[:, j]) for j in range(x.shape[1])])

    quat, gyro = captured["quat"], captured["gyro"]
    r_imu, r_rate = captured["feet"][i]
    turn = on_grid(_window_mean(rotate(quat, cross(gyro, r_imu)), H))
    rate = on_grid(rotate(quat, r_rate))
    vb = on_grid(captured["vb"])
    est = on_grid(np.column_stack([r.slip[f"vel_{leg}_x"], r.slip[f"vel_{leg}_y"]]))
    c = np.nan_to_num(on_grid(captured["cop"][i]))  # the estimate's point, foot frame, on the truth's grid
    # the truth: base pose, the foot's pose from the joints' FK, its material point at c
    pb, qb = rec.base_pos, rec.base_quat
    p_fk, q_fk = rec.fk_pos[i], rec.fk_quat[i]
    pf, qf = pb + rotate(qb, p_fk), quat_mul(qb, q_fk)
    n = len(pb)
    k = np.arange(n)
    hi, lo = np.minimum(k + H, n - 1), np.maximum(k - H, 0)
    span = ((hi - lo) * T)[:, None]
    at_c = ((pf[hi] + rotate(qf[hi], c)) - (pf[lo] + rotate(qf[lo], c))) / span
    vb_true = (pb[hi] - pb[lo]) / span
    w_b = 2 * quat_mul(conjugate(qb), np.gradient(qb, T, axis=0))[:, 1:]  # body rates
    turn_true = _window_mean(rotate(qb, cross(w_b, p_fk + rotate(q_fk, c))), H)
    rate_true = rotate(qb, ((p_fk[hi] + rotate(q_fk[hi], c)) - (p_fk[lo] + rotate(q_fk[lo], c))) / span)
    cop_true = rotate(conjugate(qf), rec.cop[i] - pf)
    band = band_speed(rec.point_vel[i], T)
    weight = rec.mass * 9.81
    speed = np.hypot(at_c[:, 0], at_c[:, 1])
    est_speed = np.hypot(est[:, 0], est[:, 1])
    gyro_err = np.linalg.norm(on_grid(gyro) - w_b, axis=1)
    mix = at_c - (vb_true + turn_true + rate_true)
    print(
        "   ms c  F_z/W  band  at_c   est |  along at_c: Δv_b Δturn ΔRṙ  mix  | gyro  | c mm        truth CoP mm"
    )
    # each term's difference along the truth's velocity at c (cm/s; negative: the estimate slower)
    unit = at_c[:, :2] / np.maximum(np.hypot(at_c[:, 0], at_c[:, 1]), 1e-9)[:, None]
    terms = [(vb - vb_true), (turn - turn_true), (rate - rate_true), -mix]
    along = np.column_stack([100 * np.einsum("ij,ij->i", t[:, :2], unit) for t in terms])
    for j in range(round(args.start_s / T), round(args.stop_s / T)):
        on = int(rec.contact[j, i])
        cop = 1000 * cop_true[j, :2] if on else np.zeros(2)
        parts = " ".join(f"{x:+5.1f}" for x in along[j])
        print(
            f"{j:5d} {on} {rec.grf[i, j, 2] / weight:5.2f} {band[j]:.3f} {speed[j]:.3f} {est_speed[j]:.3f} |"
            f"  {parts} | {gyro_err[j]:.3f} | {1000 * c[j, 0]:+5.0f} {1000 * c[j, 1]:+4.0f}   {cop[0]:+5.0f} {cop[1]:+4.0f}"
        )


if __name__ == "__main__":
    main()
