"""The run record read back (`<stem>.vsfs-run.json`, written last by write.py): whether the outputs in
a folder are those of this log and configuration, still intact (`vsfs view` reuses them, `vsfs batch`
and `vsfs check` skip the log), and which files a run would replace."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vsfs_cli.config.options import Options
from vsfs_cli.engine.configure import config_fingerprint, resolve_config
from vsfs_cli.engine.outputs import Plan
from vsfs_cli.engine.read import require_log
from vsfs_cli.engine.write import all_outputs
from vsfs_cli.writers import DEFAULT_FORMATS, output_stem, parse_formats
from vsfs_cli.writers.stamp import content_hash, intact_outputs, read_record, same_run
from vsfs_cli.writers.summary import SUFFIX as SUMMARY_SUFFIX

VIEW_DIR = ".vsfs-view"  # in --out: the runs `vsfs view` made beside another run's outputs


def _fingerprint(log: Path, options: Options, input_sha256: str | None = None) -> tuple[str, str]:
    """(input hash, configuration hash) of a run of `log` with `options` (writers/stamp.py)."""
    config = resolve_config(log, options)
    sha256 = input_sha256 if input_sha256 is not None else content_hash(log)
    return sha256, config_fingerprint(config, options.compression, options.include_input)


def fresh_outputs(log: Path | str, options: Options | None = None) -> list[Path] | None:
    """The outputs in `options.out_dir` of the last run of this log, if that run had the same input
    and effective configuration and every output is still intact (what `vsfs view` may reuse)."""
    options = options or Options()
    log = Path(log)
    require_log(log)
    record = read_record(options.out_dir, output_stem(log))
    if record is None or not same_run(record, *_fingerprint(log, options)):  # hash only if needed
        return None
    return intact_outputs(record, options.out_dir)


@dataclass(frozen=True)
class Freshness:
    """A log's outputs against its last run: `facts` (write.run_facts) when they are up to date."""

    input_sha256: str  # the log's content hash, for the run that follows when they are not
    facts: dict[str, Any] | None


def up_to_date(log: Path, options: Options) -> Freshness:
    """Whether the last run in `options.out_dir` is of this input and configuration with every file
    of `options.formats` among its intact outputs (a batch's freshness). Hashes the log once; `log` is
    one the batch found (checked by run.run_log when it is analysed)."""
    sha256, config_sha256 = _fingerprint(log, options)
    stem = output_stem(log)
    record = read_record(options.out_dir, stem)
    if record is None or not same_run(record, sha256, config_sha256):
        return Freshness(sha256, None)
    intact = intact_outputs(record, options.out_dir)
    facts = record.get("facts")
    planned = Plan(options.out_dir, stem, parse_formats(options.formats or DEFAULT_FORMATS)).files()
    have = {p.name for p in intact or ()}
    if intact is None or not isinstance(facts, dict) or not {p.name for p in planned} <= have:
        return Freshness(sha256, None)
    return Freshness(sha256, facts)


def outputs_at_stake(log: Path | str, options: Options | None = None) -> list[Path]:
    """The files in `options.out_dir` that a run of this log and configuration would remove or
    replace because they are of another run (or of no recorded run): what `vsfs view` must not touch."""
    options = options or Options()
    log = Path(log)
    require_log(log)
    out_dir, stem = options.out_dir, output_stem(log)
    record = read_record(out_dir, stem)
    if record is not None and same_run(record, *_fingerprint(log, options)):
        return []
    names = set(record["outputs"]) if record is not None else set()
    names.update(p.name for p in all_outputs(out_dir, stem))  # also files of no recorded run
    names.add(f"{stem}{SUMMARY_SUFFIX}")
    return [out_dir / name for name in sorted(names) if (out_dir / name).is_file()]


def view_dir(log: Path | str, options: Options | None = None) -> Path:
    """Where `vsfs view` analyses a log when --out holds outputs of another run of its name: a hidden
    folder in --out named by the configuration's hash, so the next view with the same options reuses it."""
    options = options or Options()
    log = Path(log)
    require_log(log)
    config = resolve_config(log, options)
    fingerprint = config_fingerprint(config, options.compression, options.include_input)
    return options.out_dir / VIEW_DIR / fingerprint[:12]
