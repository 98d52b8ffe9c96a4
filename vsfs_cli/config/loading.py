"""Configuration: `vsfs.toml` loading, validation, discovery and precedence.

Precedence, highest first: command-line flags > `--config FILE` > a `vsfs.toml` in the log's own folder >
the log's metadata (robot only) > a `vsfs.toml` found further up (or in the working directory) > defaults.
Channels, filter and detection parameters are settled before the log is read (`Config.with_overrides`);
the robot's mass and CoM height may still come from the log's metadata afterwards (`Config.robot_params`).

Every problem is a `ConfigError` whose message names the file, the key and the fix.
"""

from __future__ import annotations

import contextlib
import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, get_args

from vsfs_cli.config.discover import in_logs_folder, nearest_config
from vsfs_cli.errors import ConfigError
from vsfs_cli.model.params import (
    ChannelParams,
    Detector,
    DetectParams,
    FilterParams,
    RobotParams,
    Split,
    TimeSource,
)
from vsfs_cli.model.roles import (
    CSV_GYRO_COLUMNS,
    CSV_ROLE_COLUMNS,
    CSV_TIME_COLUMNS,
    PATH_KEYS,
    ROLE_KEYS,
    parse_path,
)
from vsfs_cli.model.window import bound_value

CONFIG_NAME = "vsfs.toml"
# The choices are the parameters' own Literals: one list of names, not two.
SPLITS: tuple[str, ...] = get_args(Split)
TIME_SOURCES: tuple[str, ...] = get_args(TimeSource)
DETECTORS: tuple[str, ...] = get_args(Detector)

# Column names the CSV reader understands; `[channels.columns]` maps them to a file's own names.
CSV_COLUMNS: tuple[str, ...] = (*CSV_TIME_COLUMNS, *CSV_ROLE_COLUMNS, *CSV_GYRO_COLUMNS)


@dataclass(frozen=True)
class RobotConfig:
    """Robot parameters as far as flags and the config file know them; None: not given (yet)."""

    mass: float | None = None  # kg
    com_height: float | None = None  # m
    c_ymax: float | None = None  # m; None: recorded at each single-support start
    ft_sensor_height: float = 0.0  # m, F/T sensor origin above the sole (ZMP from the foot wrenches)


@dataclass(frozen=True)
class Config:
    """Everything an analysis needs besides the log. `source` is the file it came from, if any."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    filter: FilterParams = field(default_factory=FilterParams)
    detect: DetectParams = field(default_factory=DetectParams)
    channels: ChannelParams = field(default_factory=ChannelParams)
    source: Path | None = None
    # robot keys whose value came from a file found above the log's folder: the log's metadata wins
    below_metadata: frozenset[str] = frozenset()

    def with_overrides(self, overrides: Overrides) -> Config:
        """Apply the flags or keyword options (non-None fields of `overrides`) on top of this config."""
        robot = _replace_given(
            self.robot,
            mass=option_number("mass", overrides.mass),
            com_height=option_number("com_height", overrides.com_height),
            c_ymax=option_number("c_ymax", overrides.c_ymax),
        )
        detect = _replace_given(
            self.detect,
            slip_threshold=option_number("slip_threshold", overrides.slip_threshold),
            min_slip_duration=option_number("min_slip_duration", overrides.min_slip_duration),
            split=option_choice("split", overrides.split),
            detector=option_choice("detector", overrides.detector),
        )
        release = detect.slip_release
        if release is not None and release > detect.slip_threshold:
            raise ConfigError(
                f"slip_release {release:g} N exceeds slip_threshold {detect.slip_threshold:g} N"
                f" (from {self._where()} and the options given); lower [detect] slip_release"
                " or raise the slip threshold"
            )
        channels = _replace_given(
            self.channels,
            imu=overrides.imu,
            left=overrides.left,
            right=overrides.right,
            zmp=overrides.zmp,
            time_source=option_choice("time_source", overrides.time_source),
            start=None if overrides.start is None else bound_value(overrides.start),
            end=None if overrides.end is None else bound_value(overrides.end),
            urdf=None if overrides.urdf is None else str(Path(overrides.urdf).expanduser().absolute()),
        )
        channels.window()  # a bound that is not a time fails here, before any log is opened
        flagged = {k for k in ("mass", "com_height", "c_ymax") if getattr(overrides, k) is not None}
        return replace(
            self, robot=robot, detect=detect, channels=channels, below_metadata=self.below_metadata - flagged
        )

    def yielding_to_metadata(self) -> Config:
        """This config as one found above the log's folder: its robot values count only where the
        log's own metadata has none."""
        given = {k for k in ("mass", "com_height", "c_ymax") if getattr(self.robot, k) is not None}
        return replace(self, below_metadata=frozenset(given))

    def robot_params(self, metadata: Mapping[str, str] | None = None, log: str = "the log") -> RobotParams:
        """Resolve the robot: flags/config first, then the log's metadata (which outranks a file found
        above the log's folder: `below_metadata`); mass and CoM height required."""
        metadata = metadata or {}
        values: dict[str, float | None] = {}
        for key in ("mass", "com_height", "c_ymax"):
            value = getattr(self.robot, key)
            if (value is None or key in self.below_metadata) and key in metadata:
                value = _metadata_number(metadata[key], key, log)
            values[key] = value
        missing = [k for k in ("mass", "com_height") if values[k] is None]
        if missing:
            flags = " / ".join("--" + k.replace("_", "-") for k in missing)
            keys = " and ".join(missing)
            raise ConfigError(
                f"robot {keys} unknown for {log}: pass {flags}, or set [robot] {keys} in {CONFIG_NAME}"
                " next to the log"
            )
        mass, com_height = values["mass"], values["com_height"]
        assert mass is not None
        assert com_height is not None
        return RobotParams(
            mass=mass, com_height=com_height, c_ymax=values["c_ymax"],
            ft_sensor_height=self.robot.ft_sensor_height,
        )  # fmt: skip

    def _where(self) -> str:
        return str(self.source) if self.source else "defaults"


@dataclass(frozen=True)
class Overrides:
    """Command-line flags that override the config file. None: not given."""

    mass: float | None = None
    com_height: float | None = None
    c_ymax: float | None = None
    slip_threshold: float | None = None
    min_slip_duration: float | None = None
    split: str | None = None
    detector: str | None = None
    imu: str | None = None
    left: str | None = None
    right: str | None = None
    zmp: str | None = None
    time_source: str | None = None
    start: str | float | None = None  # --start / --end: text or a number of seconds (model/window.py)
    end: str | float | None = None
    urdf: str | Path | None = None  # --urdf FILE: the URDF for /joint_states (readers/kinematics_source.py)


# --- discovery ------------------------------------------------------------------------------------


def find_config(log: Path, explicit: Path | None = None, cwd: Path | None = None) -> Path | None:
    """The config file to use, by the one discovery rule of every command (README, Parameters):
    `explicit` (must exist), else the nearest `vsfs.toml` at or above the log's folder (a ROS 2 bag
    directory counts as its own folder; the search stops at the top of a git repository), else the one
    in the working directory `cwd`."""
    if explicit is not None:
        if not explicit.is_file():
            raise ConfigError(f"config file {explicit} not found; check the --config path")
        return explicit
    found = nearest_config(Path(log))
    if found is not None:
        return found
    candidate = Path(cwd if cwd is not None else Path.cwd()) / CONFIG_NAME
    return candidate if candidate.is_file() else None


def config_for_log(log: Path, explicit: Path | None = None, cwd: Path | None = None) -> Config:
    """The config of `log` by the one rule (`find_config`), ranked: an explicit file or one in the log's
    own folder outranks the log's metadata; one found further up (or in `cwd`) yields to it."""
    path = find_config(log, explicit, cwd)
    config = load_config(path)
    if path is not None and explicit is None and not in_logs_folder(Path(log), path):
        return config.yielding_to_metadata()
    return config


def load_config(path: Path | None) -> Config:
    """Load and validate a config file; None gives the defaults."""
    if path is None:
        return Config()
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as err:
        raise ConfigError(f"cannot read config file {path}: {err.strerror or err}") from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}; fix the syntax") from err
    return parse_config(data, Path(path))


# --- parsing and validation -----------------------------------------------------------------------

Check = Callable[[Any, str], Any]  # (value, "where [section] key") -> converted value, or raises


def _fail(where: str, value: Any, problem: str) -> ConfigError:
    return ConfigError(f"{where} = {_show(value)}: {problem}")


def _show(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(where, value, "must be a number")
    number = float(value)
    if not math.isfinite(number):
        raise _fail(where, value, "must be a finite number")
    return number


def _positive(value: Any, where: str) -> float:
    number = _number(value, where)
    if number <= 0:
        raise _fail(where, value, "must be greater than 0")
    return number


def _non_negative(value: Any, where: str) -> float:
    number = _number(value, where)
    if number < 0:
        raise _fail(where, value, "must be 0 or greater")
    return number


def _boolean(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise _fail(where, value, "must be true or false")
    return value


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise _fail(where, value, "must be a non-empty string (a topic or channel name)")
    return value


def _choice(options: tuple[str, ...]) -> Check:
    def check(value: Any, where: str) -> str:
        if value not in options:
            raise _fail(where, value, "must be one of " + ", ".join(repr(o) for o in options))
        return str(value)

    return check


def _columns(value: Any, where: str) -> tuple[tuple[str, str], ...]:
    if not isinstance(value, dict):
        raise _fail(where, value, 'must be a table, e.g. [channels.columns] left_fx = "lf_x"')
    pairs = []
    for ours, theirs in value.items():
        key_where = f"{where}.{ours}"
        if ours not in CSV_COLUMNS:
            raise ConfigError(
                f"{key_where}: unknown column{_suggest(ours, CSV_COLUMNS)}; known columns: "
                + ", ".join(CSV_COLUMNS)
            )
        pairs.append((ours, _string(theirs, key_where)))
    return tuple(sorted(pairs))


PATH_ROLES: tuple[str, ...] = tuple(ROLE_KEYS)  # the roles that take field paths


def _role(role: str) -> Check:
    """A topic name, or a table: { topic = "...", time_source = "log", force = "feet[0].wrench.force" }."""

    def check(value: Any, where: str) -> Any:
        if isinstance(value, str):
            return _string(value, where)
        if not isinstance(value, dict):
            raise _fail(where, value, 'must be a topic name or a table, e.g. { topic = "/x", force = "a.b" }')
        allowed = ("topic", "time_source", *(k for keys in ROLE_KEYS[role] for k in keys))
        out: dict[str, Any] = {"paths": []}
        for key, item in value.items():
            key_where = f"{where}.{key}"
            if key not in allowed:
                raise ConfigError(f"{key_where}: unknown key{_suggest(key, allowed)}; {role} takes: "
                                  + ", ".join(allowed))  # fmt: skip
            if key == "topic":
                out["topic"] = _string(item, key_where)
            elif key == "time_source":
                out["time_source"] = _choice(TIME_SOURCES)(item, key_where)
            else:
                assert key in PATH_KEYS
                try:
                    parse_path(_string(item, key_where))
                except ValueError as err:
                    raise _fail(key_where, item, str(err)) from None
                out["paths"].append((key, item))
        if out["paths"] and "topic" not in out:
            raise ConfigError(f'{where}: field paths need the topic too: add topic = "/your/topic"')
        return out

    return check


SCHEMA: dict[str, dict[str, Check]] = {
    "robot": {
        "mass": _positive,
        "com_height": _positive,
        "c_ymax": _positive,
        "ft_sensor_height": _non_negative,
    },
    "channels": {
        **{role: _role(role) for role in PATH_ROLES},
        "tf": _string,
        "tf_static": _string,
        "left_frame": _string,
        "right_frame": _string,
        "world_frame": _string,
        "base_frame": _string,
        "imu_frame": _string,
        "joint_states": _string,
        "robot_description": _string,
        "urdf": _string,  # a path, relative to the config file's folder
        "time_source": _choice(TIME_SOURCES),
        "max_gap": _positive,
        "columns": _columns,
    },
    "filter": {
        "q": _positive,
        "r": _positive,
        "tau1": _positive,
        "tau2": _positive,
        "bias_lock": _boolean,
        "walking_line_window": _positive,
    },
    "detect": {
        "slip_threshold": _positive,
        "slip_release": _non_negative,
        "min_slip_duration": _non_negative,
        "split": _choice(SPLITS),
        "contact_on": _positive,
        "contact_off": _non_negative,
        "contact_debounce": _non_negative,
        "detector": _choice(DETECTORS),
        "slip_speed": _positive,
        "slip_speed_release": _non_negative,
    },
}


def _suggest(name: str, known: Any) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def parse_config(data: Mapping[str, Any], source: Path | None = None) -> Config:
    """Validate a parsed TOML document into a Config."""
    name = str(source) if source else "config"
    sections: dict[str, dict[str, Any]] = {}
    for section, table in data.items():
        if section not in SCHEMA:
            raise ConfigError(
                f"{name}: unknown section [{section}]{_suggest(section, SCHEMA)}; known sections: "
                + ", ".join(f"[{s}]" for s in SCHEMA)
            )
        if not isinstance(table, dict):
            raise ConfigError(f"{name}: {section} must be a table: write [{section}] on its own line")
        checks = SCHEMA[section]
        values = {}
        for key, value in table.items():
            if key not in checks:
                raise ConfigError(
                    f"{name}: unknown key {key!r} in [{section}]{_suggest(key, checks)}; known keys: "
                    + ", ".join(checks)
                )
            values[key] = checks[key](value, f"{name}: [{section}] {key}")
        sections[section] = values

    filt = FilterParams(**sections.get("filter", {}))
    if filt.tau1 <= filt.tau2:
        raise ConfigError(
            f"{name}: [filter] tau1 = {filt.tau1:g} must be greater than tau2 = {filt.tau2:g}"
            " (tau1 is the slow offset filter); swap or change them"
        )
    detect = DetectParams(**sections.get("detect", {}))
    if detect.slip_speed_release >= detect.slip_speed:
        raise ConfigError(
            f"{name}: [detect] slip_speed_release = {detect.slip_speed_release:g} must be below slip_speed"
            f" = {detect.slip_speed:g}; lower slip_speed_release"
        )
    if detect.slip_release is not None and detect.slip_release > detect.slip_threshold:
        raise ConfigError(
            f"{name}: [detect] slip_release = {detect.slip_release:g} must not exceed slip_threshold"
            f" = {detect.slip_threshold:g}; lower slip_release"
        )
    if (
        detect.contact_on is not None
        and detect.contact_off is not None
        and detect.contact_off > detect.contact_on
    ):
        raise ConfigError(
            f"{name}: [detect] contact_off = {detect.contact_off:g} must not exceed contact_on"
            f" = {detect.contact_on:g}; lower contact_off"
        )
    chans = sections.get("channels", {})
    if "urdf" in chans and source is not None:  # relative to the vsfs.toml's folder, as written there
        chans["urdf"] = str((Path(source).parent / Path(chans["urdf"]).expanduser()).absolute())
    return Config(
        robot=RobotConfig(**sections.get("robot", {})),
        filter=filt,
        detect=detect,
        channels=_channel_params(sections.get("channels", {})),
        source=source,
    )


def _channel_params(values: dict[str, Any]) -> ChannelParams:
    """Role tables -> topic, per-role time source and field paths."""
    paths, sources = [], []
    for role in PATH_ROLES:
        value = values.get(role)
        if isinstance(value, dict):
            values[role] = value.get("topic")
            if value["paths"]:
                paths.append((role, tuple(value["paths"])))
            if "time_source" in value:
                sources.append((role, value["time_source"]))
    return ChannelParams(**values, paths=tuple(paths), time_sources=tuple(sources))


# --- helpers for overrides ------------------------------------------------------------------------


def _replace_given(obj: Any, **changes: Any) -> Any:
    given = {k: v for k, v in changes.items() if v is not None}
    return replace(obj, **given) if given else obj


# --- options: flags on the command line, keywords in Python ------------------------------------------

# The options that take a number, and the least each may be (positive: more than 0)
NUMBER_OPTIONS: dict[str, str] = {
    "mass": "positive",
    "com_height": "positive",
    "c_ymax": "positive",
    "slip_threshold": "positive",
    "min_slip_duration": "non-negative",
}
CHOICE_OPTIONS: dict[str, tuple[str, ...]] = {
    "split": SPLITS,
    "detector": DETECTORS,
    "time_source": TIME_SOURCES,
}


def _option(name: str, value: Any, number: float | None) -> str:
    """An option and its value, the same whether a flag gave it as text or Python as a keyword:
    `--mass -3` for `--mass -3` and `mass=-3`, `--mass '114kg'` for `--mass 114kg` and `mass="114kg"`."""
    shown = value if number is not None and isinstance(value, str) else repr(value)
    return f"--{name.replace('_', '-')} {shown}"


def option_number(name: str, value: Any) -> float | None:
    """The one rule for a number given as an option: a flag's text (`--mass 114`, cli/common.py) or a
    keyword of the Python API (`mass=114.0`), with one message for both. None: not given."""
    if value is None:
        return None
    number: float | None = None
    if isinstance(value, str):
        with contextlib.suppress(ValueError):
            number = float(value)
    elif isinstance(value, int | float) and not isinstance(value, bool):
        number = float(value)
    if number is None:
        problem = "must be a number"
    elif not math.isfinite(number):
        problem = "must be a finite number"
    elif NUMBER_OPTIONS[name] == "positive" and number <= 0:
        problem = "must be greater than 0"
    elif number < 0:
        problem = "must be 0 or greater"
    else:
        return number
    raise ConfigError(f"{_option(name, value, number)}: {problem}")


def option_choice(name: str, value: Any) -> str | None:
    """A choice option (`--split fz`, `split="fz"`) checked against its choices; None: not given."""
    if value is None:
        return None
    choices = CHOICE_OPTIONS[name]
    if value not in choices:
        raise ConfigError(f"--{name.replace('_', '-')} {value!r}: choose one of " + ", ".join(choices))
    return str(value)


def _metadata_number(text: str, key: str, log: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        flag = "--" + key.replace("_", "-")
        raise ConfigError(
            f"{log}: metadata {key} = {text!r} is not a positive number; pass {flag} or set [robot] {key}"
            f" in {CONFIG_NAME}"
        )
    return value


def as_dict(config: Config) -> dict[str, Any]:
    """The parameters as plain data, for the summary JSON."""

    def plain(obj: Any) -> dict[str, Any]:
        out = {}
        for f in fields(obj):
            value = getattr(obj, f.name)
            out[f.name] = dict(value) if f.name == "columns" else value
        return out

    return {
        "config_file": str(config.source) if config.source else None,
        "robot": plain(config.robot),
        "filter": plain(config.filter),
        "detect": plain(config.detect),
        "channels": plain(config.channels),
    }
