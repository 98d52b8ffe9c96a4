"""`vsfs batch`: every log under some directories, analysed in parallel, with a table of the results.

The work for one log is a `LogTask` (plain data, picklable) run by `run_task` in a worker process, local
or on a Dask cluster. `run_task` never raises: a log that cannot be analysed comes back as a failed row
with its reason, so one bad log never stops the batch. A log is up to date when the run record of its
last analysis (`<stem>.vsfs-run.json`, the one every analysis writes last: engine/write.py) is of the
same input and configuration, lists every output the batch asks for, intact: then its row comes from
the record's facts and the log is not read. Otherwise it is analysed as `vsfs analyze` would (staged,
renamed into place together, the record last): an interrupted run leaves no half file, and the next
run redoes exactly the logs without a fresh record, after removing the temporary files and folders a
kill left behind. Each log is hashed once (the hash that tells freshness is the run's).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from vsfs_cli.batch.per_log import analyze_one
from vsfs_cli.config.discover import LogRef, find_logs
from vsfs_cli.config.loading import find_config
from vsfs_cli.config.options import Options
from vsfs_cli.engine.record import up_to_date
from vsfs_cli.errors import ConfigError, VsfsError
from vsfs_cli.writers import output_stem
from vsfs_cli.writers.atomic import remove_dead_staging
from vsfs_cli.writers.recognize import OwnOutputs
from vsfs_cli.writers.stamp import write_text_atomic

# analyze(log, options, input_sha256) -> the run's facts and outputs; see per_log.analyze_one.
AnalyzeFn = Callable[[Path, Options, str | None], dict[str, Any]]

# What a batch writes per log without --format. Not analyze's default (csv, mcap, rrd): a batch is
# for tables over many logs.
BATCH_FORMATS: tuple[str, ...] = ("csv",)

COLUMNS = (
    "log",
    "status",
    "error",
    "duration_s",
    "events_left",
    "events_right",
    "peak_slip_left_n",
    "peak_slip_right_n",
    "slip_time_fraction",
    "warnings",
)
RESULT_KEYS = COLUMNS[3:]
SUMMARY_CSV = "batch_summary.csv"
SUMMARY_JSON = "batch_summary.json"


@dataclass(frozen=True)
class LogTask:
    log: str  # the `log` column: the path as the user gave it
    path: Path
    out_dir: Path
    stem: str
    options: Options  # the batch's, with this log's out_dir (and where its vsfs.toml was found)
    force: bool
    error: str = ""  # set when the log is known to fail before any work


@dataclass
class TaskOutcome:
    row: dict[str, Any]
    skipped: bool = False  # up to date: reused, not analysed
    extra: dict[str, Any] = field(default_factory=dict)  # e.g. channels, for `vsfs check`


def failed_row(log: str, error: str) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(log=log, status="failed", error=" ".join(error.split()) or "failed", warnings=[])
    return row


def ok_row(log: str, result: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"log": log, "status": "ok", "error": ""}
    for key in RESULT_KEYS:
        row[key] = result.get(key)
    row["warnings"] = list(result.get("warnings") or [])
    return row


def run_task(task: LogTask, analyze: AnalyzeFn | None = None) -> TaskOutcome:
    """Analyse one log, or reuse its fresh outputs. Never raises for a bad log."""
    if task.error:
        return TaskOutcome(failed_row(task.log, task.error))
    try:
        options = task.options
        input_sha256 = None
        if not task.force:
            fresh = up_to_date(task.path, options)
            if fresh.facts is not None:
                return _outcome(task.log, fresh.facts, skipped=True)
            input_sha256 = fresh.input_sha256
        result = dict((analyze or analyze_one)(task.path, options, input_sha256))
        if not result.get("outputs"):
            raise VsfsError(f"{task.path}: the analysis wrote no output")
        return _outcome(task.log, result)
    except VsfsError as err:
        return TaskOutcome(failed_row(task.log, str(err)))
    except OSError as err:
        return TaskOutcome(failed_row(task.log, f"{err.filename or task.path}: {err.strerror or err}"))
    except Exception as err:  # a bug must not stop the batch either; the reason says what it was
        return TaskOutcome(failed_row(task.log, f"internal error: {type(err).__name__}: {err}"))


def _outcome(log: str, facts: dict[str, Any], skipped: bool = False) -> TaskOutcome:
    extra = {"channels": facts.get("channels") or {}, "salvage": facts.get("salvage")}
    return TaskOutcome(ok_row(log, facts), skipped=skipped, extra=extra)


def clean_stale(out: Path) -> int:
    """Remove, in `out` and the folders below it, the staging folders and temporary files
    (`.NAME....tmp`) that runs killed outright left (writers.atomic.remove_dead_staging: only those of
    runs certainly dead; another batch or analyze may be writing into `out` meanwhile)."""
    if not out.is_dir():
        return 0
    found = out.rglob(".*.tmp")
    # the folders that hold temporaries, not those inside a staging folder (it goes as a whole)
    folders = {
        p.parent for p in found if not any(part.endswith(".tmp") for part in p.parent.relative_to(out).parts)
    }
    return sum(len(remove_dead_staging(folder)) for folder in sorted(folders))


def own_outputs() -> OwnOutputs:
    """What a batch never takes for a log: any analysis' outputs and records, and its own tables."""
    return OwnOutputs(names=(SUMMARY_CSV, SUMMARY_JSON))  # the run records are known to it already


def plan(
    paths: list[Path], out: Path, options: Options, glob: str | None = None, force: bool = False
) -> list[LogTask]:
    """One task per log found, in a stable order. Raises ConfigError if nothing is found."""
    refs = find_logs(paths, glob=glob, out=out, exclude=own_outputs())
    if not refs:
        where = ", ".join(str(p) for p in paths)
        hint = f" matching --glob {glob!r}" if glob else ""
        raise ConfigError(
            f"no logs{hint} under {where} (looked for .mcap, .bag, .csv, .db3 and ROS 2 bag directories); "
            "check the path or --glob"
        )
    tasks: list[LogTask] = []
    claimed: dict[tuple[Path, str], str] = {}
    for ref in refs:
        tasks.append(_task_for(ref, out, options, force, claimed))
    return tasks


def _task_for(
    ref: LogRef, out: Path, options: Options, force: bool, claimed: dict[tuple[Path, str], str]
) -> LogTask:
    # Absolute paths: a Dask worker's working directory is not ours. The `log` column keeps the
    # path as the user gave it.
    out_dir = ref.out_dir(out).absolute()
    log = str(ref.path)
    stem = output_stem(ref.path)
    key = (out_dir, stem)
    formats = options.formats if options.formats is not None else BATCH_FORMATS
    config = options.config.absolute() if options.config is not None else None
    base = LogTask(log=log, path=ref.path.absolute(), out_dir=out_dir, stem=stem, force=force,
                   options=replace(options, out_dir=out_dir, formats=formats, config=config))  # fmt: skip
    if key in claimed:
        error = (
            f"{log}: its outputs would overwrite those of {claimed[key]} (same name `{stem}` in one "
            "folder); rename one of them or narrow the batch with --glob"
        )
        return replace(base, error=error)
    claimed[key] = log
    try:
        found = find_config(ref.path, config, options.cwd)
    except VsfsError as err:
        return replace(base, error=str(err))
    # discovery finds the file batch found (and ranks it); a file batch found in its working
    # directory is found there again, whatever a (Dask) worker's own working directory is
    cwd = found.absolute().parent if found is not None else ref.path.absolute().parent
    return replace(base, options=replace(base.options, cwd=cwd))


@dataclass
class BatchResult:
    rows: list[dict[str, Any]]
    outcomes: list[TaskOutcome]
    skipped: int

    @property
    def failed(self) -> int:
        return sum(1 for r in self.rows if r["status"] != "ok")

    @property
    def exit_code(self) -> int:
        return 1 if self.failed else 0


Runner = Callable[[list[LogTask], "Progress"], list[TaskOutcome]]


class Progress:
    """What the runners report to: a task started, a task finished. The CLI shows it with rich."""

    def started(self, task: LogTask) -> None:
        pass

    def finished(self, task: LogTask, outcome: TaskOutcome) -> None:
        pass


def run_batch(
    tasks: list[LogTask], out: Path, runner: Runner, progress: Progress | None = None
) -> BatchResult:
    """Run the tasks with `runner` (local processes or Dask), then write the batch summary tables."""
    clean_stale(out)
    outcomes = runner(tasks, progress or Progress())
    rows = [o.row for o in outcomes]
    write_summary(out, rows)
    return BatchResult(rows=rows, outcomes=outcomes, skipped=sum(o.skipped for o in outcomes))


def write_summary(out: Path, rows: Iterable[dict[str, Any]]) -> None:
    rows = list(rows)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _csv_cell(k, row.get(k)) for k in COLUMNS})
    write_text_atomic(out / SUMMARY_CSV, buf.getvalue())
    payload = {"columns": list(COLUMNS), "logs": [{k: row.get(k) for k in COLUMNS} for row in rows]}
    write_text_atomic(out / SUMMARY_JSON, json.dumps(payload, indent=2) + "\n")


def _csv_cell(key: str, value: Any) -> Any:
    if value is None:
        return ""
    if key == "warnings":
        return "; ".join(value)
    if isinstance(value, float):
        return repr(value)
    return value


def plural(n: int, word: str) -> str:
    """`1 log`, `2 logs`."""
    return f"{n} {word}{'' if n == 1 else 's'}"
