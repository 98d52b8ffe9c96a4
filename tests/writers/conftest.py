"""Hand-built Analyses for the writer tests.

make_analysis: known random values in every column (csv, summary).
make_gait: a plausible walking gait with two slips, plus its Signals (mcap, rrd, png, parquet).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np
import pytest

from vsfs_cli.model.params import DetectParams, RobotParams
from vsfs_cli.model.signals import DOUBLE, FLIGHT, LEFT, RIGHT, Analysis, Estimate, Signals, SlipEvent, Step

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
    # drawn after the others, so that those keep their values
    est = dataclasses.replace(
        est,
        vel_left=rng.normal(scale=0.1, size=(n, 2)),
        vel_right=rng.normal(scale=0.1, size=(n, 2)),
        traction=np.where(contact, rng.uniform(0, 0.5, size=(n, 2)), np.nan),
        score=np.where(contact, rng.uniform(0, 1, size=(n, 2)), 0.0),
    )
    events = (
        (
            SlipEvent("right", int(stamp[120]), int(stamp[124]), 33.25, 0.0125, 0.21, -35.5, "double"),
            SlipEvent("left", int(stamp[10]), int(stamp[29]), 41.5, 0.03, 0.4, 170.25, "left"),
        )
        if n > 124
        else ()
    )
    steps = (
        (
            Step("left", 0, int(stamp[0]), int(stamp[n // 2 - 1]), 350.5, 0.25, True, 0.03, 0.4, 41.5, 0.08),
            Step("right", 0, int(stamp[n // 4]), int(stamp[-1]), 300.25, 0.12, False, 0.0, 0.0, 12.0, np.nan),
        )
        if n > 124
        else ()
    )
    return Analysis(estimate=est, events=events, bias=np.array([0.01, -0.02]), c_ymax=0.08, warnings=("w1",),
                    steps=steps)  # fmt: skip


@pytest.fixture
def analysis() -> Analysis:
    return make_analysis()


@pytest.fixture
def build_analysis():  # type: ignore[no-untyped-def]
    """make_analysis itself, for tests that want another size."""
    return make_analysis


START_NS = T0  # an absolute epoch stamp, like a header time base
MASS = 60.0
COM_HEIGHT = 0.8


def make_gait(n: int = 4000, *, period_ns: int = 1_000_000, seed: int = 0) -> tuple[Analysis, Signals]:
    """Walking at 0.3 m/s with 0.5 s steps (0.1 s double support) and two injected slips."""
    rng = np.random.default_rng(seed)
    stamp = START_NS + np.arange(n, dtype=np.int64) * period_ns
    t = (stamp - stamp[0]) / 1e9
    step = 0.5
    k = np.floor(t / step).astype(np.int64)
    in_step = t - k * step
    phase = np.where(in_step < 0.1, DOUBLE, np.where(k % 2 == 0, LEFT, RIGHT)).astype(np.int8)
    contact = np.stack([phase != RIGHT, phase != LEFT], axis=1) & (phase != FLIGHT)[:, None]

    com = np.stack([0.3 * t, 0.04 * np.sin(np.pi * t / step)], axis=1)
    com_vel = np.gradient(com, t, axis=0) if n > 1 else np.zeros_like(com)
    com_acc = np.stack([np.zeros(n), -0.04 * (np.pi / step) ** 2 * np.sin(np.pi * t / step)], axis=1)
    foot_y = np.where(k % 2 == 0, 0.1, -0.1)
    zmp = np.stack([0.3 * (k + 0.5) * step, np.where(phase == DOUBLE, 0.0, foot_y)], axis=1)
    zmp += rng.normal(0, 0.002, zmp.shape)
    alpha = np.clip(com[:, 1] / 0.04, -1, 1)

    total = MASS * com_acc
    share_l = np.where(contact[:, 0], np.where(contact[:, 1], 0.5 * (1 + alpha), 1.0), 0.0)[:, None]
    share_r = np.where(contact[:, 1], np.where(contact[:, 0], 0.5 * (1 - alpha), 1.0), 0.0)[:, None]
    est_left, est_right = share_l * total, share_r * total
    meas_left = est_left + rng.normal(0, 1.0, (n, 2)) * contact[:, :1]
    meas_right = est_right + rng.normal(0, 1.0, (n, 2)) * contact[:, 1:]

    events: list[SlipEvent] = []
    slipping = np.zeros((n, 2), dtype=bool)
    for leg, frac in (("left", 0.3), ("right", 0.7)):
        col = 0 if leg == "left" else 1
        # the middle of the first single support on that leg after `frac` of the log
        want = LEFT if leg == "left" else RIGHT
        cand = np.flatnonzero((phase == want) & (t >= frac * t[-1]))
        if len(cand) < 80:
            continue
        a, b = cand[20], cand[80]
        bump = 40.0 * np.sin(np.linspace(0, np.pi, b - a))
        (meas_left if leg == "left" else meas_right)[a:b, 0] -= bump
        slipping[a:b, col] = True
        events.append(SlipEvent(leg, int(stamp[a]), int(stamp[b - 1]), float(bump.max())))  # type: ignore[arg-type]

    est = Estimate(
        stamp_ns=stamp,
        com=com,
        com_vel=com_vel,
        com_acc=com_acc,
        com_offset=np.full((n, 2), 0.01),
        ext_force=rng.normal(0, 0.5, (n, 2)),
        zmp=zmp,
        alpha=alpha,
        contact=contact,
        phase=phase,
        est_left=est_left,
        est_right=est_right,
        meas_left=meas_left,
        meas_right=meas_right,
        slip_left=est_left - meas_left,
        slip_right=est_right - meas_right,
        slipping=slipping,
    )
    analysis = Analysis(estimate=est, events=tuple(events), bias=np.array([0.01, -0.02]), c_ymax=0.04)

    fz_l = np.where(contact[:, 0], MASS * 9.806 * share_l[:, 0].clip(0.2, 1.0), 0.0)
    fz_r = np.where(contact[:, 1], MASS * 9.806 * share_r[:, 0].clip(0.2, 1.0), 0.0)
    sig = Signals(
        stamp_ns=stamp,
        imu_acc=np.column_stack([com_acc, np.full(n, 9.806)]),
        imu_quat=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        left_force=np.column_stack([meas_left, fz_l]),
        right_force=np.column_stack([meas_right, fz_r]),
        zmp=zmp,
        period_ns=period_ns,
    )
    return analysis, sig


@pytest.fixture(scope="session")
def gait() -> tuple[Analysis, Signals]:
    return make_gait()


@pytest.fixture(scope="session")
def gait_analysis(gait: tuple[Analysis, Signals]) -> Analysis:
    return gait[0]


@pytest.fixture(scope="session")
def gait_signals(gait: tuple[Analysis, Signals]) -> Signals:
    return gait[1]


@pytest.fixture(scope="session")
def robot() -> RobotParams:
    return RobotParams(mass=MASS, com_height=COM_HEIGHT)


@pytest.fixture(scope="session")
def detect() -> DetectParams:
    return DetectParams(slip_threshold=15.0)


@pytest.fixture(scope="session")
def gait_factory():  # type: ignore[no-untyped-def]
    """make_gait itself, for tests that need another length or a big log."""
    return make_gait


def within_budget(run: Callable[[], object], budget_s: float, label: str) -> float:
    """Time `run`; on a miss, once more (2-core CI machines are noisy). Returns the best time."""
    best = float("inf")
    for _ in range(2):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
        if best <= budget_s:
            break
    print(f"{label}: {best:.2f} s (budget {budget_s} s)")
    return best


@pytest.fixture(scope="session")
def budget():  # type: ignore[no-untyped-def]
    return within_budget
