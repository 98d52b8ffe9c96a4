"""Telling vsfs's own outputs from logs, for the commands that search folders for logs (`batch`,
`check`): a file is an output when its name ends in a suffix of some format's `OUTPUTS` (the writers'
own tables, so a new format is recognised without a list to keep up), the summary's or a run record's,
or when a run record in its folder names it."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from vsfs_cli.errors import ConfigError
from vsfs_cli.writers import FORMATS, writer_module
from vsfs_cli.writers.stamp import RECORD_SUFFIX
from vsfs_cli.writers.summary import SUFFIX as SUMMARY_SUFFIX


def output_suffixes() -> tuple[str, ...]:
    """Every ending vsfs gives the files of one analysis: each format's, the summary's, the record's."""
    suffixes = {SUMMARY_SUFFIX, RECORD_SUFFIX}
    for name in FORMATS:
        try:
            suffixes.update(writer_module(name).OUTPUTS)
        except ConfigError:  # pragma: no cover - a format whose dependency is not installed
            continue
    return tuple(sorted(suffixes))


class OwnOutputs:
    """`own(path)`: whether a file is one vsfs wrote. `names` and `records` add the endings of what
    the caller itself writes (batch tables; records of its own that name outputs too)."""

    def __init__(self, names: Iterable[str] = (), records: Iterable[str] = ()) -> None:
        self._records = (RECORD_SUFFIX, *records)
        self._endings = (*output_suffixes(), *self._records, *names)
        self._named: dict[Path, frozenset[str]] = {}  # folder -> the outputs its records name

    def __call__(self, path: Path) -> bool:
        if path.name.endswith(self._endings):
            return True
        folder = path.parent
        if folder not in self._named:
            self._named[folder] = self._recorded_in(folder)
        return path.name in self._named[folder]

    def _recorded_in(self, folder: Path) -> frozenset[str]:
        names: set[str] = set()
        try:
            records = [p for p in folder.iterdir() if p.name.endswith(self._records) and p.is_file()]
        except OSError:
            return frozenset()
        for record in records:
            try:
                outputs = json.loads(record.read_text(encoding="utf-8")).get("outputs")
            except (OSError, ValueError, AttributeError):
                continue
            if isinstance(outputs, dict):
                names.update(str(name) for name in outputs)
        return frozenset(names)
