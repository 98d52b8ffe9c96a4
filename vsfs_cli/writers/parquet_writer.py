"""`<stem>.slip.parquet`: the slip CSV's columns, typed, in one Parquet file (pyarrow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.model.signals import Analysis
from vsfs_cli.writers.base import OutputJob, atomic_target


def slip_columns(analysis: Analysis) -> dict[str, NDArray[np.generic]]:
    """Exactly the `<stem>.slip.csv` columns (csv_writer.slip_columns), in order."""
    from vsfs_cli.writers.csv_writer import slip_columns as csv_columns

    return csv_columns(analysis.estimate)


SUFFIX = ".slip.parquet"
OUTPUTS = (SUFFIX,)


def write(job: OutputJob) -> list[Path]:
    """`<stem>.slip.parquet` in the output directory, written atomically (zstd), with the time base in
    the file metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = job.path(SUFFIX)
    table = pa.table(slip_columns(job.analysis))
    table = table.replace_schema_metadata(
        {"vsfs.timeline": job.timeline, "vsfs.slip_threshold_n": str(job.threshold())}
    )
    with atomic_target(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return [path]
