"""Sensor clocks of a simulation: sampling instants with jitter, log times with transport delay, truth
interpolated at the stamps, and quantisation to a sensor's resolution."""

from __future__ import annotations

import numpy as np

from vsfs_cli.model.signals import F64, I64
from vsfs_cli.sim.gait import GaitSpec, Truth


def sample_clock(
    spec: GaitSpec, truth: Truth, rate: float, rng: np.random.Generator, jitter_cap_ns: int | None = None
) -> tuple[I64, I64]:
    """Header stamps (sampling instants, with jitter clipped at jitter_cap_ns, default 3 sigma) and log
    times (+ transport delay, FIFO order)."""
    period = round(1e9 / rate)
    offset = int(rng.integers(0, spec.max_channel_offset_ns + 1))
    span = int(truth.stamp_ns[-1] - truth.stamp_ns[0])
    jitter_cap = 3 * spec.stamp_jitter_ns if jitter_cap_ns is None else jitter_cap_ns
    count = (span - offset - jitter_cap) // period + 1
    k = np.arange(count, dtype=np.int64)
    jitter = np.clip(rng.normal(0.0, spec.stamp_jitter_ns, count), -jitter_cap, jitter_cap)
    header = spec.start_ns + offset + k * period + np.round(jitter).astype(np.int64)
    # The transport delay wanders (a random walk folded into [lo, hi]) rather than jumping, so the
    # log times keep the sampling order; the FIFO guard below only matters at very high rates.
    lo, hi = spec.transport_delay_ns
    width = max(hi - lo, 1)
    walk = rng.uniform(0, width) + np.cumsum(rng.normal(0.0, width / 60, count))
    folded = width - np.abs(np.mod(walk, 2 * width) - width)
    raw = header + lo + np.round(folded).astype(np.int64)
    step = 1_000  # ns; a FIFO transport delivers in order, at least 1 µs apart
    log = np.maximum.accumulate(raw - k * step) + k * step
    return header, log


def truth_at(truth: Truth, header: I64, values: F64) -> F64:
    """Truth values (N, ...) linearly interpolated at the header stamps."""
    x = (header - truth.stamp_ns[0]).astype(float)
    xp = (truth.stamp_ns - truth.stamp_ns[0]).astype(float)
    flat = values.reshape(len(values), -1)
    out = np.stack([np.interp(x, xp, flat[:, i]) for i in range(flat.shape[1])], axis=-1)
    return out.reshape((len(header), *values.shape[1:]))


def quantise(x: F64, lsb: float) -> F64:
    return np.round(x / lsb) * lsb
