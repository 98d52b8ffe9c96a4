"""IMU bias lock: a robot standing still has zero CoM acceleration, so what the IMU reads then, in
world-frame horizontal terms, is bias (sensor offset plus orientation error times g)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vsfs_cli.model.signals import F64, Bool

MIN_STILL_S = 0.5  # s of standing needed before a lock is trusted
BLOCK_S = 0.1  # s; stillness is judged per block
STILL_STD = 0.05  # m/s²; a block is still if each horizontal axis varies less than this ...
# ... and its mean stays within DRIFT_SIGMAS standard errors (at least STILL_DRIFT) of the level of the
# first MIN_STILL_S. Tight on purpose: before a first step the LIPM CoM starts accelerating towards the
# stance foot while both feet are still loaded, growing like e^{ωt} from well below the noise.
STILL_DRIFT = 0.005  # m/s²
DRIFT_SIGMAS = 5.0
_HINT = (
    "an IMU bias, if any, stays in the estimates: record the robot standing still for 1 s before it"
    " moves, or set [filter] bias_lock = false if the IMU has no bias"
)


@dataclass(frozen=True)
class BiasLock:
    """bias: (2,) world horizontal acceleration to subtract (zeros if none); rows: standing rows used;
    reason: why no lock was made ("" if one was)."""

    bias: F64
    rows: int
    reason: str = ""

    @property
    def locked(self) -> bool:
        return not self.reason


def standing_bias(acc_h: F64, contact: Bool, T: float) -> BiasLock:
    """Bias from the standing start of a segment. acc_h: (N, 2) world horizontal acceleration,
    contact: (N, 2) [left, right], T: period (s)."""
    block = max(1, round(BLOCK_S / T))
    need = max(1, round(MIN_STILL_S / T))
    both = contact[:, 0] & contact[:, 1]
    n_both = len(both) if both.all() else int(np.argmin(both))  # leading rows with both feet down
    if n_both < need:
        return BiasLock(
            np.zeros(2),
            0,
            f"no standing period at the start ({n_both * T:.2f} s with both "
            f"feet in contact, {MIN_STILL_S} s needed): bias lock skipped; {_HINT}",
        )
    nb = n_both // block
    blocks = acc_h[: nb * block].reshape(nb, block, 2)
    mean = blocks.mean(axis=1)
    std = blocks.std(axis=1)
    first = max(1, need // block)
    level = np.median(mean[:first], axis=0)  # (2,)
    # The standard error of a block mean counts independent samples, not grid rows: a sensor slower
    # than the grid is interpolated, so neighbouring rows are correlated (AR(1) estimate of the
    # effective count from the standing start's lag-1 correlation; 1 for white noise on the grid).
    head = blocks[:first] - mean[:first, None, :]
    lag = (head[:, 1:, :] * head[:, :-1, :]).sum(axis=(0, 1))
    power = (head[:, :-1, :] ** 2).sum(axis=(0, 1))
    rho = np.clip(np.divide(lag, power, out=np.zeros(2), where=power > 0), 0.0, 0.95)
    n_eff = np.maximum(1.0, block * (1.0 - rho) / (1.0 + rho))
    tol = np.maximum(STILL_DRIFT, DRIFT_SIGMAS * np.median(std[:first], axis=0) / np.sqrt(n_eff))
    still = (std < STILL_STD).all(axis=1) & (np.abs(mean - level) < tol).all(axis=1)
    n_still = nb if still.all() else int(np.argmin(still))  # leading still blocks
    rows = n_still * block
    if rows < need:
        return BiasLock(
            np.zeros(2),
            0,
            f"no standing period at the start (robot moving within "
            f"{max(rows, block) * T:.2f} s, {MIN_STILL_S} s of stillness needed): bias lock skipped; {_HINT}",
        )
    return BiasLock(acc_h[:rows].mean(axis=0), rows)
