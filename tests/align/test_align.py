"""Alignment onto the 1 ms grid: known answers, rates, offsets, jitter, duplicates, gaps, quaternions."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.align.grid import MIN_ROWS, to_grid
from vsfs_cli.errors import InputError
from vsfs_cli.model.signals import Channel, RawLog

MS = 1_000_000
T0 = 1_700_000_000_000_000_000


def ramp(t_ns: np.ndarray, slope: float, offset: float = 0.0) -> np.ndarray:
    """A linear signal of time in seconds since T0: what linear interpolation must reproduce exactly."""
    return offset + slope * (t_ns - T0) / 1e9


def channel(role: str, t: np.ndarray, log: np.ndarray | None = None, **fields: np.ndarray) -> Channel:
    t = np.asarray(t, dtype=np.int64)
    if not fields:
        names = {"imu": ("ax", "ay", "az"), "zmp": ("x", "y")}.get(role, ("fx", "fy", "fz"))
        fields = {f: ramp(t, 10.0 * (i + 1), i) for i, f in enumerate(names)}
    return Channel(f"/{role}", "test", t, t.copy() if log is None else np.asarray(log, np.int64), fields)


def log(
    n: int = 1000, rates: dict[str, int] | None = None, starts: dict[str, int] | None = None, **chs
) -> RawLog:
    """Four ramp channels; rates in Hz, starts in ns after T0. Channels given as kwargs replace defaults."""
    rates, starts = rates or {}, starts or {}
    out = {}
    for role in ("imu", "left", "right", "zmp"):
        if role in chs:
            out[role] = chs[role]
            continue
        step = 1_000_000_000 // rates.get(role, 1000)
        out[role] = channel(role, T0 + starts.get(role, 0) + np.arange(n * MS // step) * step)
    return RawLog(path="test.mcap", channels=out)


def test_known_answer_interpolation_off_grid() -> None:
    # samples 0.3 ms off the grid: the grid values are the ramp at the grid stamps, exactly
    sig = to_grid(log(starts=dict.fromkeys(("imu", "left", "right", "zmp"), 300_000)))
    assert sig.stamp_ns[0] == T0 + MS
    assert sig.stamp_ns[-1] == T0 + 999 * MS
    np.testing.assert_allclose(sig.imu_acc[:, 0], ramp(sig.stamp_ns, 10.0), rtol=0, atol=1e-9)
    np.testing.assert_allclose(sig.imu_acc[:, 2], ramp(sig.stamp_ns, 30.0, 2), rtol=0, atol=1e-9)
    np.testing.assert_allclose(sig.left_force[:, 1], ramp(sig.stamp_ns, 20.0, 1), rtol=0, atol=1e-9)
    np.testing.assert_allclose(sig.zmp[:, 1], ramp(sig.stamp_ns, 20.0, 1), rtol=0, atol=1e-9)
    assert sig.segments == ((0, len(sig)),)
    assert sig.imu_quat is None
    assert sig.warnings == ()


def test_grid_on_multiples_of_the_period_within_the_common_span() -> None:
    starts = {"imu": 123_457, "left": 2 * MS + 1, "right": 0, "zmp": 999_999}
    raw = log(starts=starts)
    sig = to_grid(raw)
    assert (sig.stamp_ns % MS == 0).all()
    assert (np.diff(sig.stamp_ns) == MS).all()
    assert sig.stamp_ns[0] == T0 + 3 * MS  # first multiple at or after the latest start
    latest_end = min(int(c.header_ns[-1]) for c in raw.channels.values())
    assert sig.stamp_ns[-1] <= latest_end < sig.stamp_ns[-1] + MS
    assert to_grid(raw, period_ns=2 * MS).stamp_ns[0] % (2 * MS) == 0


def test_different_rates_and_start_offsets() -> None:
    # IMU 1 kHz, forces 1 kHz, ZMP 500 Hz starting 20 ms late, a sine that interpolation must follow
    t_imu = T0 + np.arange(2000) * MS + 400_000
    t_zmp = T0 + 20 * MS + np.arange(1000) * 2 * MS
    sine = lambda t: np.sin(2 * np.pi * 2.0 * (t - T0) / 1e9)  # noqa: E731
    imu = channel("imu", t_imu, ax=sine(t_imu), ay=sine(t_imu), az=sine(t_imu) + 9.8)
    zmp = channel("zmp", t_zmp, x=sine(t_zmp), y=-sine(t_zmp))
    sig = to_grid(log(2000, imu=imu, zmp=zmp))
    assert sig.stamp_ns[0] == T0 + 20 * MS
    np.testing.assert_allclose(sig.imu_acc[:, 0], sine(sig.stamp_ns), atol=1e-4)
    np.testing.assert_allclose(sig.zmp[:, 0], sine(sig.stamp_ns), atol=4e-4)  # 2 ms chords of a 2 Hz sine
    assert sig.warnings == ()  # 20 ms is below the clock-offset warning


def test_jitter() -> None:
    rng = np.random.default_rng(1)
    t = T0 + np.arange(1000) * MS + rng.integers(-300_000, 300_000, 1000)
    chs = {r: channel(r, t) for r in ("imu", "left", "right", "zmp")}
    sig = to_grid(log(**chs))
    np.testing.assert_allclose(sig.right_force[:, 2], ramp(sig.stamp_ns, 30.0, 2), atol=1e-9)
    assert sig.segments == ((0, len(sig)),)


def test_duplicates_and_out_of_order_are_counted_and_fixed() -> None:
    t = T0 + np.arange(500) * MS
    clean = to_grid(log(500))
    messy_t = np.concatenate([t[:100], t[95:100], t[200:300], t[100:200], t[300:]])  # 5 dups, one jump back
    sig = to_grid(log(500, left=channel("left", messy_t)))
    np.testing.assert_array_equal(sig.stamp_ns, clean.stamp_ns)
    np.testing.assert_allclose(sig.left_force, clean.left_force)
    warnings = "\n".join(sig.warnings)
    assert "left (/left): 2 samples out of order (header time), sorted" in warnings
    assert "left (/left): 5 duplicate header stamps" in warnings


def test_a_clock_stepping_back_is_refused_with_what_to_do() -> None:
    """A sensor's header clock reset 200 ms back at sample 300 (its driver re-synced): sorting would
    interleave two stretches of the walk, so it is one error naming --time-source log; the log time,
    steady, analyses. Messages merely stored out of order (the test above) are still sorted."""
    t = T0 + np.arange(1000) * MS
    stepped = np.concatenate([t[:300], t[300:] - 200 * MS])
    with pytest.raises(InputError, match=r"imu \(/imu\): its header time steps back 0\.200 s after sample"
                       r" 300 of 1000.*--time-source log"):  # fmt: skip
        to_grid(log(1000, imu=channel("imu", stepped, log=t)))
    sig = to_grid(log(1000, imu=channel("imu", stepped, log=t)), "log")
    assert len(sig) == 1000


def test_nan_short_gap_is_interpolated() -> None:
    t = T0 + np.arange(500) * MS
    fx = ramp(t, 10.0)
    fx[100:110] = np.nan  # 11 ms between good samples: below max_gap (20 ms)
    sig = to_grid(log(500, left=channel("left", t, fx=fx, fy=fx * 0, fz=fx * 0 + 1)))
    assert len(sig) == 500
    assert sig.segments == ((0, 500),)
    np.testing.assert_allclose(sig.left_force[:, 0], ramp(sig.stamp_ns, 10.0), atol=1e-9)
    assert any("10 samples with NaN/inf treated as missing" in w for w in sig.warnings)


def test_long_gap_splits_into_segments() -> None:
    t = T0 + np.arange(1000) * MS
    keep = (t < T0 + 400 * MS) | (t >= T0 + 450 * MS)  # 50 ms hole in the IMU
    sig = to_grid(log(imu=channel("imu", t[keep])))
    assert sig.segments == ((0, 400), (400, 950))
    assert sig.stamp_ns[399] == T0 + 399 * MS
    assert sig.stamp_ns[400] == T0 + 450 * MS
    assert not ((sig.stamp_ns > T0 + 399 * MS) & (sig.stamp_ns < T0 + 450 * MS)).any()
    np.testing.assert_allclose(sig.imu_acc[:, 0], ramp(sig.stamp_ns, 10.0), atol=1e-9)
    assert any("50 of 1000 grid rows fall in gaps longer than 20 ms (in imu)" in w for w in sig.warnings)
    # max_gap decides: with 60 ms the same hole is interpolated over
    assert to_grid(log(imu=channel("imu", t[keep])), max_gap_s=0.06).segments == ((0, 1000),)


def test_nan_long_gap_and_short_segment_dropped() -> None:
    t = T0 + np.arange(1000) * MS
    x = ramp(t, 1.0)
    x[300:330] = np.nan
    x[335:370] = np.nan  # leaves a 5-row island between two long gaps: too short to analyse
    sig = to_grid(log(zmp=channel("zmp", t, x=x, y=x)))
    assert len(sig.segments) == 2
    assert all(b - a >= MIN_ROWS for a, b in sig.segments)
    assert not ((sig.stamp_ns >= T0 + 300 * MS) & (sig.stamp_ns < T0 + 370 * MS)).any()


def test_quaternion_nlerp_with_sign_continuity() -> None:
    t = T0 + np.arange(200) * 2 * MS  # 500 Hz IMU: every other grid row is interpolated
    yaw = np.linspace(0, np.pi / 2, 200)
    q = np.column_stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)])
    q[1::2] *= -1  # the same rotations, every other one with the opposite sign
    imu = channel("imu", t, ax=yaw, ay=yaw, az=yaw, qw=q[:, 0], qx=q[:, 1], qy=q[:, 2], qz=q[:, 3])
    sig = to_grid(log(400, imu=imu))
    assert sig.imu_quat is not None
    np.testing.assert_allclose(np.linalg.norm(sig.imu_quat, axis=1), 1.0)
    # consecutive rows close: no sign jumps, and the yaw follows the interpolated ramp
    assert (np.einsum("ij,ij->i", sig.imu_quat[1:], sig.imu_quat[:-1]) > 0.999).all()
    got_yaw = 2 * np.arctan2(sig.imu_quat[:, 3], sig.imu_quat[:, 0])
    got_yaw = np.where(got_yaw < -np.pi / 2, got_yaw + 2 * np.pi, got_yaw)  # sign of q is arbitrary
    got_yaw = np.where(got_yaw > 3 * np.pi / 2, got_yaw - 2 * np.pi, got_yaw)
    wrapped = np.angle(np.exp(1j * (got_yaw - sig.imu_acc[:, 0])))
    np.testing.assert_allclose(wrapped, 0, atol=1e-6)


def test_invalid_orientation_samples_are_bridged() -> None:
    t = T0 + np.arange(300) * MS
    qw = np.ones(300)
    qw[50:60] = np.nan
    z = np.zeros(300)
    imu = channel("imu", t, ax=z, ay=z, az=z + 9.8, qw=qw, qx=z, qy=z, qz=z)
    sig = to_grid(log(300, imu=imu))
    assert sig.imu_quat is not None
    assert np.isfinite(sig.imu_quat).all()
    assert len(sig) == 300
    assert any("10 samples without valid orientation, interpolated" in w for w in sig.warnings)


def test_torques_reach_the_cop_on_the_grid(monkeypatch: pytest.MonkeyPatch) -> None:
    """The torques go onto the grid for the CoP (align.feet.world_feet), and no further: Signals does
    not carry them (nothing after align reads them; an hour's two would be 172 MB)."""
    import vsfs_cli.align.grid as grid

    seen: dict[str, object] = {}
    world_feet = grid.world_feet

    def spy(stamps, feet, *args, **kwargs):  # type: ignore[no-untyped-def]
        seen.update(stamps=stamps.copy(), right=feet["right"].torque)
        seen["left"] = None if feet["left"].torque is None else feet["left"].torque.copy()
        return world_feet(stamps, feet, *args, **kwargs)

    monkeypatch.setattr(grid, "world_feet", spy)
    t = T0 + np.arange(100) * MS
    left = channel(
        "left", t, fx=t * 0.0, fy=t * 0.0, fz=t * 0.0 + 1, tx=ramp(t, 1), ty=ramp(t, 2), tz=ramp(t, 3)
    )
    sig = to_grid(log(100, left=left))
    assert isinstance(seen["left"], np.ndarray)
    assert seen["right"] is None
    np.testing.assert_allclose(seen["left"][:, 2], ramp(seen["stamps"], 3), atol=1e-12)  # type: ignore[arg-type]
    assert not hasattr(sig, "left_torque")


def test_time_source_header_or_log() -> None:
    t = T0 + np.arange(500) * MS
    chs = {r: channel(r, t, log=t + 5 * MS + 250_000) for r in ("imu", "left", "right", "zmp")}
    header = to_grid(log(**chs))
    by_log = to_grid(log(**chs), time_source="log")
    assert header.stamp_ns[0] == T0
    assert by_log.stamp_ns[0] == T0 + 6 * MS
    np.testing.assert_allclose(
        by_log.imu_acc[:, 0], ramp(by_log.stamp_ns - 5 * MS - 250_000, 10.0), atol=1e-9
    )


def test_clock_offset_warnings() -> None:
    sig = to_grid(log(starts={"zmp": 120 * MS}))
    assert any("channel start times differ by up to 120 ms (zmp starts last)" in w for w in sig.warnings)
    t = T0 + np.arange(500) * MS
    chs = {
        r: channel(r, t, log=t + (200 * MS if r == "imu" else MS)) for r in ("imu", "left", "right", "zmp")
    }
    sig = to_grid(log(**chs))
    assert any("differs between channels (imu 200 ms, left 1 ms" in w and "--time-source log" in w
               for w in sig.warnings)  # fmt: skip
    chs = {r: channel(r, t, log=t + 80 * MS) for r in ("imu", "left", "right", "zmp")}
    assert any("disagree consistently (imu 80 ms" in w for w in to_grid(log(**chs)).warnings)


def test_raw_warnings_come_first() -> None:
    raw = log(100)
    raw = RawLog(raw.path, raw.channels, warnings=("from the reader",))
    assert to_grid(raw).warnings[0] == "from the reader"


def test_too_short_or_not_overlapping() -> None:
    with pytest.raises(InputError, match=r"test.mcap: the channels share only 5 grid steps of 1 ms"):
        to_grid(log(5))
    with pytest.raises(InputError, match=r"share only 0 grid steps.*try --time-source"):
        to_grid(log(100, starts={"zmp": 10**9}))


def test_missing_channel_or_field() -> None:
    raw = log(100)
    channels = dict(raw.channels)
    del channels["zmp"]
    with pytest.raises(InputError, match="no zmp channel"):
        to_grid(RawLog("x.mcap", channels))
    t = T0 + np.arange(100) * MS
    with pytest.raises(InputError, match=r"/left \(left\): no field\(s\) fz"):
        to_grid(log(100, left=channel("left", t, fx=t * 0.0, fy=t * 0.0)))


def test_slow_channel_everywhere_a_gap() -> None:
    t = T0 + np.arange(20) * 50 * MS  # 20 Hz ZMP, slower than max_gap allows
    with pytest.raises(InputError, match=r"zmp every 50 ms.*raise max_gap"):
        to_grid(log(1000, zmp=channel("zmp", t)))


@pytest.mark.slow  # speed is measured by benchmarks; run with -m slow
def test_vectorized_speed() -> None:
    import time

    raw = log(200_000)  # 200 s at 1 kHz
    start = time.perf_counter()
    sig = to_grid(raw)
    assert len(sig) == 200_000
    assert time.perf_counter() - start < 2.0


def test_fast_paths_equal_the_generic_ones() -> None:
    """_series skips sorting a clean channel, _interp uses np.interp: same results as the generic
    sort-and-filter path and the row-gathering blend they replaced."""
    from vsfs_cli.align.grid import _interp, _Series, _series

    rng = np.random.default_rng(3)
    t = np.cumsum(rng.integers(500_000, 1_500_000, size=5000)).astype(np.int64) + 1_700_000_000 * 10**9
    v = rng.normal(size=(5000, 3)) * 100
    fast, bad, dups = _series(t, v)
    # the same samples, shuffled and with a NaN row added: the generic path must give the same series
    order = rng.permutation(5001)
    t2 = np.append(t, t[10] + 1)[order]
    v2 = np.vstack([v, [np.nan, 1.0, 2.0]])[order]
    generic, bad2, dups2 = _series(t2, v2)
    assert (bad, dups, bad2, dups2) == (0, 0, 1, 0)
    np.testing.assert_array_equal(fast.t, generic.t)
    np.testing.assert_array_equal(fast.v, generic.v)
    grid = np.arange(t[0] - 5_000_000, t[-1] + 5_000_000, 1_000_000, dtype=np.int64)
    i, j, w = _locate(fast.t, grid)
    blend = fast.v[i] + w[:, None] * (fast.v[j] - fast.v[i])
    np.testing.assert_allclose(_interp(_Series(fast.t, fast.v), grid), blend, rtol=1e-15, atol=1e-12)


def test_absurd_and_covered_shortcuts_equal_the_full_checks() -> None:
    """_absurd's min/max shortcut and _covered (no blend weights) against the plain definitions."""
    from vsfs_cli.align.grid import _absurd, _covered, _Series

    rng = np.random.default_rng(5)
    limit = 1e3
    base = rng.uniform(-limit, limit, size=(400, 3))
    base[7, 1] = limit  # at the limit: not absurd
    base[8, 2] = -limit
    for row, value in [(None, 0.0), (3, np.nan), (4, np.inf), (5, -2e3), (6, 1e3 + 1e-9)]:
        v = base.copy()
        if row is not None:
            v[row, 1] = value
        with np.errstate(invalid="ignore"):
            want = (np.isfinite(v) & (np.abs(v) > limit)).any(axis=1)
        np.testing.assert_array_equal(_absurd(v, limit), want)
    assert not _absurd(np.zeros((0, 3)), limit).any()

    t = np.cumsum(rng.integers(1, 40_000_000, size=3000)).astype(np.int64) + 10**18
    grid = np.arange(t[0] - 50_000_000, t[-1] + 50_000_000, 1_000_000, dtype=np.int64)
    grid[::97] = t[: len(grid[::97])]  # some stamps exactly on samples (grid need not be regular here)
    grid.sort()
    for gap in (0, 5_000_000, 20_000_000):
        i, j, _ = _locate(t, grid)
        inside = (t[i] <= grid) & (grid <= t[j])
        want = (t[i] == grid) | (inside & (t[j] - t[i] <= gap))
        got = _covered(_Series(t, np.zeros((len(t), 1))), grid, gap)
        np.testing.assert_array_equal(got, want)
        assert 0 < got.sum() < len(grid)


def _locate(t: np.ndarray, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plain definition the fast paths are checked against: for each grid stamp, the sample at or
    before it, the one after, and the blend weight."""
    i = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 1)
    j = np.minimum(i + 1, len(t) - 1)
    span = (t[j] - t[i]).astype(np.float64)
    w = np.divide((grid - t[i]).astype(np.float64), span, out=np.zeros(len(grid)), where=span > 0)
    return i, j, np.clip(w, 0.0, 1.0)


def _all_medians(raw: RawLog, roles: set[str]) -> dict[str, float]:
    """The lags as computed before the shortcut: every channel's median."""
    out = {}
    for role, ch in raw.channels.items():
        d = ch.log_ns - ch.header_ns
        if role in roles and len(d) and d.any():
            out[role] = float(np.median(d))
    return out


@pytest.mark.parametrize(
    "lags_ms",
    [
        {"imu": 1, "left": 2, "right": 1, "zmp": 0},  # the usual log: the shortcut, no warning
        {"imu": 0, "left": 0, "right": 0, "zmp": 0},  # no lag at all
        {"imu": 30, "left": -30, "right": 0, "zmp": 0},  # spread 60 ms: the channels disagree
        {"imu": 60, "left": 60, "right": 60, "zmp": 60},  # consistent 60 ms: robot vs recorder
        {"imu": 49, "left": 0, "right": 0, "zmp": 0},  # close to the limit: no warning
        {"imu": 1, "left": 1, "right": 1, "zmp": "spikes"},  # outliers widen the range, not the median
    ],
)
def test_clock_warnings_shortcut_equals_every_median(monkeypatch, lags_ms: dict) -> None:
    """_lags skips the medians when no warning can come of them; the warnings must be exactly those of
    computing every median."""
    from vsfs_cli.align import grid as align

    rng = np.random.default_rng(len(str(lags_ms)))
    chans = {}
    for role in ("imu", "left", "right", "zmp"):
        t = T0 + np.arange(2000, dtype=np.int64) * MS
        lag = lags_ms[role]
        if lag == "spikes":
            d = np.full(len(t), MS, dtype=np.int64)
            d[::97] = 400 * MS
        else:
            d = lag * MS + rng.integers(-200_000, 200_000, len(t)) if lag else np.zeros(len(t), np.int64)
        chans[role] = channel(role, t, log=t + d)
    raw = RawLog(path="test.mcap", channels=chans)
    got = to_grid(raw).warnings
    monkeypatch.setattr(align, "_lags", _all_medians)
    assert to_grid(raw).warnings == got
    warned = any("clock" in w for w in got)
    assert warned == (lags_ms["imu"] in (30, 60))


def test_since_subtracts_in_int64_then_casts() -> None:
    """_since must equal (t - t0).astype(float64): exact int64 differences, one rounding each, also
    for differences beyond 2^53 ns and negative ones."""
    from vsfs_cli.align.grid import _since

    rng = np.random.default_rng(8)
    t = np.sort(rng.integers(0, 2**62, 10_000, dtype=np.int64))
    t0 = t[5000]
    big = np.array([2**53 - 1, 2**53 + 1, 2**60 + 3, -(2**53) - 1], dtype=np.int64) + t0
    for arr in (t, big):
        got = _since(arr, t0)
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, (arr - t0).astype(np.float64))
    assert _since(big, t0)[1] == float(2**53 + 1)  # rounded once, from the exact difference
