"""Speed and accuracy of the fast Kalman path (run `python benchmarks/bench_kalman.py`).

Prints samples/s per axis for a few lengths (best of several runs, gains already cached) and the
largest difference from the reference loop on a 100k-sample noisy LIPM gait, relative to each state's
largest magnitude.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core"))  # the gait and the oracle
import kalman_reference as oracle
from core_gait import ZC, T, gait

from vsfs_cli.core import kalman as kf

Q, R = 1e-10, 1e-4


def speed(n: int, repeat: int = 7) -> tuple[float, float]:
    """(wall, CPU) samples/s per axis, best of `repeat`. CPU time sums both threads, so it shows the
    work per sample whatever else loads the machine."""
    rng = np.random.default_rng(0)
    pf, acc = rng.normal(0, 0.01, n), rng.normal(0, 1.0, n)
    wall = cpu = np.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        kf.filter_fast(pf, acc, T, ZC, Q, R)
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return n / wall, n / cpu


def match(n: int = 100_000) -> dict[str, float]:
    g = gait(duration=n * T, acc_noise=0.02)
    zmp = g.sig.zmp + np.random.default_rng(1).normal(0, 0.002, g.sig.zmp.shape)
    out = {}
    for ax in range(2):
        ref = oracle.filter_reference(zmp[:, ax], g.sig.imu_acc[:, ax], T, ZC, Q, R)
        fast = kf.filter_fast(zmp[:, ax], g.sig.imu_acc[:, ax], T, ZC, Q, R)
        for name in kf.States._fields:
            a, b = getattr(fast, name), getattr(ref, name)
            key = f"{'xy'[ax]}.{name}"
            out[key] = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
    return out


if __name__ == "__main__":
    t0 = time.perf_counter()
    kf.gain_schedule(T, ZC, Q, R)
    print(
        f"gain schedule: {len(kf.gain_schedule(T, ZC, Q, R).K)} transient steps, "
        f"{time.perf_counter() - t0:.3f} s once per process"
    )
    for n in (10_000, 100_000, 1_000_000, 10_000_000):
        wall, cpu = speed(n)
        print(f"N = {n:>10,}: {wall / 1e6:6.1f} M samples/s per axis (wall), {cpu / 1e6:6.1f} M/s of CPU")
    if "--no-match" not in sys.argv:
        worst = match()
        print(
            "max |fast − ref| / max |ref| over 100k samples:",
            ", ".join(f"{k} {v:.1e}" for k, v in worst.items()),
        )
