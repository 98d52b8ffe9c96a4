"""`vsfs check`: rules over batch results, for CI.

Rules live in a `[rules]` table, each optional:

    [rules]
    max_slip_events = 3               # both legs together, per log
    max_slip_events_per_minute = 2.0
    max_peak_slip_n = 40.0            # the larger of the two legs' peaks
    max_slip_time_fraction = 0.05     # share of rows with either foot slipping
    min_duration_s = 10.0
    required_channels = ["zmp"]       # roles (imu, left, right, zmp) or topic / column names
    allow_salvaged = false            # fail a log recovered from a cut-off recording

A log breaks a rule (a failure) or cannot be analysed (an error); either makes the check exit 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vsfs_cli.batch.execute import execute
from vsfs_cli.batch.tasks import AnalyzeFn, BatchResult, TaskOutcome, plural
from vsfs_cli.config.options import Options
from vsfs_cli.config.rules import read_toml
from vsfs_cli.errors import ConfigError

_NUMBER_RULES: dict[str, tuple[type, float, float]] = {
    # name: (type, lowest allowed, highest allowed)
    "max_slip_events": (int, 0, math.inf),
    "max_slip_events_per_minute": (float, 0, math.inf),
    "max_peak_slip_n": (float, 0, math.inf),
    "max_slip_time_fraction": (float, 0, 1),
    "min_duration_s": (float, 0, math.inf),
}
RULE_NAMES = (*_NUMBER_RULES, "required_channels", "allow_salvaged")


@dataclass(frozen=True)
class Rules:
    max_slip_events: int | None = None
    max_slip_events_per_minute: float | None = None
    max_peak_slip_n: float | None = None
    max_slip_time_fraction: float | None = None
    min_duration_s: float | None = None
    required_channels: tuple[str, ...] = ()
    allow_salvaged: bool = True


@dataclass(frozen=True)
class Violation:
    rule: str
    message: str  # what was measured, the limit, and by how much it was missed


@dataclass(frozen=True)
class LogVerdict:
    log: str
    error: str  # non-empty: the log could not be analysed
    violations: tuple[Violation, ...]
    duration_s: float | None

    @property
    def passed(self) -> bool:
        return not self.error and not self.violations


def load_rules(path: Path) -> Rules:
    """Parse and validate a rules file. Raises ConfigError naming the bad key."""
    doc = read_toml(path)
    extra = sorted(k for k in doc if k != "rules")
    if extra:
        raise ConfigError(f"{path}: unknown table or key `{extra[0]}`; rules go in a [rules] table")
    table = doc.get("rules")
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: no [rules] table; add one, e.g. [rules] max_slip_events = 0")
    return parse_rules(table, str(path))


def parse_rules(table: dict[str, Any], where: str = "rules") -> Rules:
    values: dict[str, Any] = {}
    for key, value in table.items():
        if key == "required_channels":
            if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
                raise ConfigError(
                    f"{where}: rules.required_channels must be a list of channel names, "
                    f'e.g. ["imu", "zmp"]; got {value!r}'
                )
            values[key] = tuple(value)
            continue
        if key == "allow_salvaged":
            if not isinstance(value, bool):
                raise ConfigError(f"{where}: rules.allow_salvaged must be true or false; got {value!r}")
            values[key] = value
            continue
        if key not in _NUMBER_RULES:
            known = ", ".join(RULE_NAMES)
            raise ConfigError(f"{where}: unknown rule `rules.{key}`; known rules: {known}")
        kind, low, high = _NUMBER_RULES[key]
        ok_type = isinstance(value, int) if kind is int else isinstance(value, int | float)
        if isinstance(value, bool) or not ok_type or not (low <= value <= high) or value != value:
            span = f"between {low:g} and {high:g}" if high != math.inf else f"at least {low:g}"
            what = "a whole number" if kind is int else "a number"
            raise ConfigError(f"{where}: rules.{key} must be {what} {span}; got {value!r}")
        values[key] = kind(value)
    return Rules(**values)


def evaluate(outcome: TaskOutcome, rules: Rules) -> LogVerdict:
    row = outcome.row
    if row["status"] != "ok":
        return LogVerdict(row["log"], row["error"] or "analysis failed", (), None)
    out: list[Violation] = []
    duration = float(row["duration_s"] or 0.0)
    events = int(row["events_left"] or 0) + int(row["events_right"] or 0)
    if rules.max_slip_events is not None and events > rules.max_slip_events:
        out.append(_over("max_slip_events", events, rules.max_slip_events, "slip events", "{:d}"))
    if rules.max_slip_events_per_minute is not None:
        rate = events / (duration / 60.0) if duration > 0 else (math.inf if events else 0.0)
        if rate > rules.max_slip_events_per_minute:
            out.append(
                _over(
                    "max_slip_events_per_minute",
                    rate,
                    rules.max_slip_events_per_minute,
                    "slip events per minute",
                    "{:.3g}",
                )
            )
    if rules.max_peak_slip_n is not None:
        peak = max(float(row["peak_slip_left_n"] or 0.0), float(row["peak_slip_right_n"] or 0.0))
        if peak > rules.max_peak_slip_n:
            out.append(_over("max_peak_slip_n", peak, rules.max_peak_slip_n, "N peak slip force", "{:.4g}"))
    if rules.max_slip_time_fraction is not None:
        frac = float(row["slip_time_fraction"] or 0.0)
        if frac > rules.max_slip_time_fraction:
            out.append(
                _over(
                    "max_slip_time_fraction",
                    frac,
                    rules.max_slip_time_fraction,
                    "of the time slipping",
                    "{:.4g}",
                )
            )
    if rules.min_duration_s is not None and duration < rules.min_duration_s:
        out.append(
            Violation(
                "min_duration_s",
                f"log lasts {duration:.3f} s < {rules.min_duration_s:g} s "
                f"required (short by {rules.min_duration_s - duration:.3f} s)",
            )
        )
    if rules.required_channels:
        missing = _missing_channels(outcome.extra.get("channels") or {}, rules.required_channels)
        if missing:
            have = ", ".join(f"{k}={v}" for k, v in sorted((outcome.extra.get("channels") or {}).items()))
            out.append(
                Violation(
                    "required_channels",
                    f"missing {', '.join(missing)} "
                    f"({len(missing)} of {len(rules.required_channels)} required; has: {have})",
                )
            )
    salvage = outcome.extra.get("salvage")
    if not rules.allow_salvaged and salvage:
        out.append(
            Violation(
                "allow_salvaged",
                f"the log was cut off mid-write and salvaged ({salvage['reason']}): "
                f"{salvage['messages']} messages from {salvage['bytes_read']} of "
                f"{salvage['bytes_present']} bytes, ending at log time {salvage['last_good_stamp_ns']} ns",
            )
        )
    return LogVerdict(row["log"], "", tuple(out), duration)


def _over(rule: str, value: float, limit: float, what: str, fmt: str) -> Violation:
    v, lim, by = fmt.format(value), fmt.format(limit), fmt.format(value - limit)
    return Violation(rule, f"{v} {what} > {lim} allowed (over by {by})")


def _missing_channels(channels: dict[str, str], required: tuple[str, ...]) -> list[str]:
    """A requirement is met by a role that was fed (e.g. "zmp") or by the name of the channel feeding it."""
    present = set(channels) | set(channels.values())
    return [name for name in required if name not in present]


def format_text(verdicts: list[LogVerdict]) -> list[str]:
    lines = []
    for v in verdicts:
        if v.error:
            lines.append(f"ERROR {v.log}: {v.error}")
        elif v.violations:
            lines.extend(f"FAIL  {v.log}: {x.rule}: {x.message}" for x in v.violations)
        else:
            lines.append(f"ok    {v.log}")
    lines.append(summary_line(verdicts))
    return lines


def format_github(verdicts: list[LogVerdict]) -> list[str]:
    """GitHub Actions workflow commands: one ::error per broken rule or unreadable log."""
    lines = []
    for v in verdicts:
        if v.error:
            lines.append(
                f"::error file={_prop(v.log)},title={_prop('vsfs check: cannot analyse')}::{_data(v.error)}"
            )
        for x in v.violations:
            lines.append(
                f"::error file={_prop(v.log)},title={_prop('vsfs check: ' + x.rule)}::{_data(x.message)}"
            )
    lines.append(summary_line(verdicts))
    return lines


def summary_line(verdicts: list[LogVerdict]) -> str:
    errors = sum(1 for v in verdicts if v.error)
    failures = sum(1 for v in verdicts if v.violations)
    ok = len(verdicts) - errors - failures
    return (
        f"vsfs check: {plural(len(verdicts), 'log')}, {ok} ok, {failures} broke a rule,"
        f" {errors} could not be analysed"
    )


def _data(text: str) -> str:
    return text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def _prop(text: str) -> str:
    return _data(text).replace(":", "%3A").replace(",", "%2C")


@dataclass
class CheckReport:
    verdicts: list[LogVerdict]
    batch: BatchResult

    @property
    def exit_code(self) -> int:
        return 0 if all(v.passed for v in self.verdicts) else 1


def run_check(
    paths: list[Path],
    rules_path: Path,
    out: Path,
    options: Options,
    *,
    glob: str | None = None,
    jobs: int | None = None,
    scheduler: str | None = None,
    show_progress: bool = True,
    analyze: AnalyzeFn | None = None,
) -> CheckReport:
    """Validate the rules (ConfigError before any work), analyse or reuse results, judge every log."""
    rules = load_rules(rules_path)
    result = execute(
        paths, out, options, glob=glob, jobs=jobs, scheduler=scheduler,
        show_progress=show_progress, analyze=analyze, label="vsfs check",
    )  # fmt: skip
    return CheckReport([evaluate(o, rules) for o in result.outcomes], result)
