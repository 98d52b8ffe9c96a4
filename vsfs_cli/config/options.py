"""The options of an analysis: one typed object, validated once, built by the CLI (flags), by batch and
check (the same flags, for every log) and by the Python API (keywords); everything below takes it.

`OPTIONS` is the one table of the analysis options: each row is a field of `Options`, a keyword of
`vsfs_cli.analyze`, and a flag of `vsfs analyze`, `vsfs batch` and `vsfs check` with the same name,
metavar, default and help (cli/options.py makes the flags from it). To add an option: add its row here
and its field to `Options` (the test in tests/config/test_options_table.py checks they match), then use
it where the configuration is settled (`Config.with_options`, config/loading.py).

The checks of a value are the rules of config/rules.py, the same as for the config file's keys; a
value that breaks one raises `ConfigError` naming the flag (`--mass -3: must be greater than 0`),
whether a flag gave it as text or Python as a keyword.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Literal, get_args

from vsfs_cli.config.rules import number_problem
from vsfs_cli.errors import ConfigError
from vsfs_cli.model.params import Detector, Split, TimeSource
from vsfs_cli.model.window import Window, bound_value

SPLITS: tuple[str, ...] = get_args(Split)
TIME_SOURCES: tuple[str, ...] = get_args(TimeSource)
DETECTORS: tuple[str, ...] = get_args(Detector)

Kind = Literal["file", "positive", "non-negative", "choice", "topic", "time"]


@dataclass(frozen=True)
class Option:
    """One analysis option: the `Options` field, its flag's metavar and help, and how it is checked."""

    name: str  # the field of Options and the keyword of analyze(); the flag is --name-with-dashes
    metavar: str
    help: str
    kind: Kind
    choices: tuple[str, ...] = ()
    flag: bool = True  # False: a keyword of the Python API only

    @property
    def flag_name(self) -> str:
        return "--" + self.name.replace("_", "-")

    def check(self, value: Any) -> Any:
        """The value validated and in its type (a number from a flag's text); None: not given."""
        if value is None:
            return None
        if self.kind in ("positive", "non-negative"):
            number, problem = number_problem(value, self.kind)
            if problem is None:
                return number
            shown = value if number is not None and isinstance(value, str) else repr(value)
            raise ConfigError(f"{self.flag_name} {shown}: {problem}")
        if self.kind == "choice":
            if value not in self.choices:
                raise ConfigError(f"{self.flag_name} {value!r}: choose one of " + ", ".join(self.choices))
            return str(value)
        if self.kind == "file":
            return Path(value)
        if self.kind == "time":
            if isinstance(value, bool) or not isinstance(value, str | int | float):
                raise ConfigError(f"{self.flag_name} {value!r}: must be a time (text or seconds)")
            return bound_value(value)
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{self.flag_name} {value!r}: must be a non-empty topic or channel name")
        return value


_TOPIC = "(default: mapped automatically)."
OPTIONS: tuple[Option, ...] = (
    Option(
        "config",
        "FILE",
        "vsfs.toml to use (default: the nearest at or above the log's folder, else the working dir's).",
        "file",
    ),
    Option("mass", "KG", "Robot mass, kg (default: [robot] mass, else the log's metadata).", "positive"),
    Option(
        "com_height",
        "M",
        "CoM height z_c of the inverted pendulum, m (default: [robot] com_height, else the log's metadata).",
        "positive",
    ),
    Option(
        "c_ymax",
        "M",
        "Largest lateral CoM excursion, m (default: recorded at each single support).",
        "positive",
        flag=False,
    ),
    Option("slip_threshold", "N", "|F_slip| that starts a slip event, newtons (default: 15).", "positive"),
    Option("min_slip_duration", "S", "Shortest slip event kept, seconds (default: 0.02).", "non-negative"),
    Option("split", "alpha|fz", "How m·c̈ is shared between the legs (default: fz).", "choice", SPLITS),
    Option(
        "detector",
        "paper|fused",
        "paper: the VSFS slip force alone; fused: with the feet's kinematics"
        " (/tf) and friction. Default: fused when the log has base -> foot TF, else paper.",
        "choice",
        DETECTORS,
    ),
    Option("imu", "TOPIC", f"IMU channel {_TOPIC}", "topic"),
    Option("left", "TOPIC", f"Left foot wrench {_TOPIC}", "topic"),
    Option("right", "TOPIC", f"Right foot wrench {_TOPIC}", "topic"),
    Option("zmp", "TOPIC", "Measured ZMP channel (default: mapped, else from the foot wrenches).", "topic"),
    Option(
        "time_source",
        "header|log",
        "Message header stamps or log receive times (default: header).",
        "choice",
        TIME_SOURCES,
    ),
    Option(
        "start",
        "TIME",
        "Read from here: seconds since the log's first message, ns since the epoch, or ISO 8601.",
        "time",
    ),
    Option("end", "TIME", "Read up to here (inclusive); the same forms as --start.", "time"),
)
OPTION_NAMES: tuple[str, ...] = tuple(o.name for o in OPTIONS)


@dataclass(frozen=True)
class Options:
    """How to analyse: the analysis options (`OPTIONS`, None: not given, the config file or the default
    decides) and where and what to write. Validated when made: a field holds a valid value or None."""

    config: Path | None = None  # None: discovered next to the log, else in `cwd`
    mass: float | None = None  # kg
    com_height: float | None = None  # m
    c_ymax: float | None = None  # m
    slip_threshold: float | None = None  # N
    min_slip_duration: float | None = None  # s
    split: Split | None = None
    detector: Detector | None = None
    imu: str | None = None
    left: str | None = None
    right: str | None = None
    zmp: str | None = None
    time_source: TimeSource | None = None
    start: str | float | None = None  # a window bound as model/window.py's `bound_value` gives it
    end: str | float | None = None
    # --- what is written, and where (the writers check the formats and the compression) -------------
    out_dir: Path = Path("vsfs_out")
    formats: tuple[str, ...] | None = None  # None: the command's default (writers.DEFAULT_FORMATS)
    compression: str = "zstd"  # MCAP chunk compression: zstd | lz4 | none
    include_input: bool = False  # --mcap-include-input: the input's channels into <stem>.slip.mcap
    cwd: Path | None = None  # where to look for vsfs.toml last; None: the process's cwd

    def __post_init__(self) -> None:
        for option in OPTIONS:
            object.__setattr__(self, option.name, option.check(getattr(self, option.name)))
        Window.parse(self.start, self.end)  # a bound that is not a time fails here, before any log
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        if isinstance(self.formats, str):
            object.__setattr__(self, "formats", (self.formats,))
        elif self.formats is not None:
            object.__setattr__(self, "formats", tuple(self.formats))
        if self.config is not None and not self.config.is_file():
            raise ConfigError(f"config file {self.config} not found; check the --config path")

    def given(self) -> dict[str, Any]:
        """The analysis options given (not None), by name."""
        return {o.name: getattr(self, o.name) for o in OPTIONS if getattr(self, o.name) is not None}


def options_fields() -> tuple[str, ...]:
    """Every field of Options (the table's and the output ones)."""
    return tuple(f.name for f in fields(Options))
