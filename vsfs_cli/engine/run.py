"""`vsfs analyze` (and each log of a batch): the output plan checked, then read, compute, write, each
once."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vsfs_cli.config.options import Options
from vsfs_cli.engine.compute import Computed, OnPhase, compute
from vsfs_cli.engine.outputs import plan_outputs
from vsfs_cli.engine.read import require_log
from vsfs_cli.engine.write import Written, write_outputs
from vsfs_cli.model.meter import ReadMeter
from vsfs_cli.writers import output_stem


@dataclass(frozen=True)
class Run:
    computed: Computed
    written: Written


def run_log(
    log: Path | str, options: Options, *, on_phase: OnPhase | None = None, meter: ReadMeter | None = None,
    input_sha256: str | None = None,
) -> Run:  # fmt: skip
    """Analyse `log` with `options` and write its outputs into `options.out_dir`. The outputs are
    planned first (formats, --out writable, no log overwritten), so a bad --out fails in a moment,
    not after the analysis. `input_sha256`: the log's hash if the caller has it already."""
    log = Path(log)
    require_log(log)
    plan = plan_outputs(log, options.out_dir, output_stem(log), options.formats, options.compression,
                        options.include_input)  # fmt: skip
    computed = compute(log, options, include_input=options.include_input, on_phase=on_phase, meter=meter,
                       input_sha256=input_sha256, checked=True)  # fmt: skip
    return Run(computed, write_outputs(computed, plan, on_phase=on_phase))
