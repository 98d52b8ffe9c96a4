"""`<stem>.slip.parquet`: the slip CSV's columns, typed, in one Parquet file (pyarrow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.model.signals import Analysis
from vsfs_cli.writers.base import OutputContext, OutputJob, atomic_target, context


def slip_columns(analysis: Analysis) -> dict[str, NDArray[np.generic]]:
    """Exactly the `<stem>.slip.csv` columns (csv_writer.slip_columns), in order."""
    from vsfs_cli.writers.csv_writer import slip_columns as csv_columns

    return csv_columns(analysis.estimate)


SUFFIX = ".slip.parquet"
OUTPUTS = (SUFFIX,)


def write(job: OutputJob) -> list[Path]:
    """The parquet format for the writer registry: `<stem>.slip.parquet` in the output directory."""
    return [write_file(job.analysis, job.out_dir / f"{job.stem}{SUFFIX}", context(job))]


def write_file(analysis: Analysis, path: Path, ctx: OutputContext | None = None) -> Path:
    """Write `<stem>.slip.parquet` atomically (zstd), with the time base in the file metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    ctx = ctx or OutputContext()
    table = pa.table(slip_columns(analysis))
    table = table.replace_schema_metadata(
        {"vsfs.timeline": ctx.timeline, "vsfs.slip_threshold_n": str(ctx.threshold())}
    )
    with atomic_target(Path(path)) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return Path(path)
