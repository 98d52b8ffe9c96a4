"""`<stem>.slip.parquet`: the slip CSV's columns, typed, in one Parquet file (pyarrow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.signals import Analysis
from vsfs_cli.writers._outputs import OutputContext, atomic_target


def slip_columns(analysis: Analysis) -> dict[str, NDArray[np.generic]]:
    """The `<stem>.slip.csv` columns of DESIGN.md §2, in order, one row per grid step."""
    e = analysis.estimate
    cols: dict[str, NDArray[np.generic]] = {
        "stamp_ns": e.stamp_ns.astype(np.int64),
        "time_s": (e.stamp_ns - e.stamp_ns[0]) / 1e9 if len(e.stamp_ns) else np.zeros(0),
    }
    for name, arr in (("com", e.com), ("com_v", e.com_vel), ("com_a", e.com_acc), ("com_offset", e.com_offset),
                      ("ext_force", e.ext_force), ("zmp", e.zmp)):
        sep = "" if name in ("com_v", "com_a") else "_"
        cols[f"{name}{sep}x"], cols[f"{name}{sep}y"] = arr[:, 0], arr[:, 1]
    cols["alpha"] = e.alpha
    cols["contact_left"], cols["contact_right"] = e.contact[:, 0].astype(np.int8), e.contact[:, 1].astype(np.int8)
    for kind in ("est", "meas", "slip"):
        for leg in ("left", "right"):
            arr = getattr(e, f"{kind}_{leg}")
            cols[f"{kind}_{leg}_x"], cols[f"{kind}_{leg}_y"] = arr[:, 0], arr[:, 1]
    cols["slip_left"], cols["slip_right"] = e.slipping[:, 0].astype(np.int8), e.slipping[:, 1].astype(np.int8)
    return cols


def write(analysis: Analysis, path: Path, ctx: OutputContext | None = None) -> Path:
    """Write `<stem>.slip.parquet` atomically (zstd), with the time base in the file metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    ctx = ctx or OutputContext()
    table = pa.table(slip_columns(analysis))
    table = table.replace_schema_metadata({"vsfs.timeline": ctx.timeline,
                                           "vsfs.slip_threshold_n": str(ctx.threshold())})
    with atomic_target(Path(path)) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return Path(path)
