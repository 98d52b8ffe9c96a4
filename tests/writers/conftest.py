"""A hand-built Analysis for the writer tests: known values in every column."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.signals import Analysis, Estimate, SlipEvent

T0 = 1_700_000_000_123_000_000


def make_analysis(n: int = 200, seed: int = 1) -> Analysis:
    rng = np.random.default_rng(seed)
    stamp = T0 + np.arange(n, dtype=np.int64) * 1_000_000

    def xy() -> np.ndarray:
        return rng.normal(scale=10.0, size=(n, 2))

    contact = np.zeros((n, 2), dtype=bool)
    contact[: n // 2, 0] = True
    contact[n // 4 :, 1] = True
    slipping = np.zeros((n, 2), dtype=bool)
    slipping[10:30, 0] = True
    slipping[120:125, 1] = True
    est = Estimate(
        stamp_ns=stamp,
        com=xy(),
        com_vel=xy(),
        com_acc=xy(),
        com_offset=xy() * 1e-3,
        ext_force=xy(),
        zmp=xy(),
        alpha=rng.uniform(-1, 1, size=n),
        contact=contact,
        phase=np.zeros(n, dtype=np.int8),
        est_left=xy(),
        est_right=xy(),
        meas_left=xy(),
        meas_right=xy(),
        slip_left=xy(),
        slip_right=xy(),
        slipping=slipping,
    )
    events = (
        (
            SlipEvent("right", int(stamp[120]), int(stamp[124]), 33.25),
            SlipEvent("left", int(stamp[10]), int(stamp[29]), 41.5),
        )
        if n > 124
        else ()
    )
    return Analysis(estimate=est, events=events, bias=np.array([0.01, -0.02]), c_ymax=0.08, warnings=("w1",))


@pytest.fixture
def analysis() -> Analysis:
    return make_analysis()


@pytest.fixture
def build_analysis():  # type: ignore[no-untyped-def]
    """make_analysis itself, for tests that want another size."""
    return make_analysis
