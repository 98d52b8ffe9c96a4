"""The one seam between `vsfs batch` and the analysis: `analyze_one(log, options, input_sha256) -> dict`.

Everything tasks.py and check.py know about an analysis goes through here. The dict holds the run's
facts (engine/write.run_facts: the result columns of the batch table, tasks.RESULT_KEYS, and the
channels and salvage `vsfs check` judges) and `outputs` (the files written or kept).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vsfs_cli.config.options import Options

# What an analysis imports on first use (about 1 s). Local workers are forked from a server that has
# imported these once (pool.py), so a worker's first log costs no more than its others. A name that
# is missing is skipped.
PRELOAD = (
    "numpy", "pandas", "mcap.reader", "vsfs_cli.batch.tasks",
    "vsfs_cli.engine.run", "vsfs_cli.readers", "vsfs_cli.align.grid", "vsfs_cli.core.pipeline",
    "vsfs_cli.writers.csv_writer", "vsfs_cli.writers.summary",
)  # fmt: skip


def analyze_one(log: Path, options: Options, input_sha256: str | None = None) -> dict[str, Any]:
    """Analyse `log` into `options.out_dir` (engine/run.py, as `vsfs analyze`); `input_sha256`: its
    hash, taken already to see whether it was up to date."""
    from vsfs_cli.engine.run import run_log

    written = run_log(log, options, input_sha256=input_sha256).written
    return {**written.facts, "outputs": [*written.files, *written.kept]}
