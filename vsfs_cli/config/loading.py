"""Configuration: `vsfs.toml` loading, validation, discovery and precedence.

Precedence, highest first: command-line flags > `--config FILE` > a `vsfs.toml` in the log's own folder >
the log's metadata (robot only) > a `vsfs.toml` found further up (or in the working directory) > defaults.
Channels, filter and detection parameters are settled before the log is read (`Config.with_overrides`);
the robot's mass and CoM height may still come from the log's metadata afterwards (`Config.robot_params`).

Every problem is a `ConfigError` whose message names the file, the key and the fix.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from vsfs_cli.config.discover import in_logs_folder, nearest_config
from vsfs_cli.config.options import DETECTORS, SPLITS, TIME_SOURCES, Options
from vsfs_cli.config.rules import (
    Least,
    check_detect,
    check_filter,
    check_robot_detect,
    number_problem,
    read_toml,
)
from vsfs_cli.errors import ConfigError
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams, RobotParams
from vsfs_cli.model.roles import (
    CSV_GYRO_COLUMNS,
    CSV_ROLE_COLUMNS,
    CSV_TIME_COLUMNS,
    PATH_KEYS,
    ROLE_KEYS,
    parse_path,
)

CONFIG_NAME = "vsfs.toml"
ROBOT_KEYS = ("mass", "com_height", "c_ymax")  # the robot values a flag, the file and the log's metadata give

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
    # what the options replaced of this config's robot (mass, com_height, c_ymax) and its [channels] urdf:
    # key -> the file's value, for the warning that a flag disagrees with the file (engine/agreement.py)
    replaced: tuple[tuple[str, float | str], ...] = ()

    def with_options(self, options: Options) -> Config:
        """The analysis options given (validated already: config/options.py) on top of this config."""
        robot = _replace_given(self.robot, mass=options.mass, com_height=options.com_height,
                               c_ymax=options.c_ymax)  # fmt: skip
        detect = _replace_given(
            self.detect,
            slip_threshold=options.slip_threshold,
            min_slip_duration=options.min_slip_duration,
            split=options.split,
            detector=options.detector,
        )
        check_detect(detect, f"{self._where()} and the options given")
        channels = _replace_given(
            self.channels,
            imu=options.imu,
            left=options.left,
            right=options.right,
            zmp=options.zmp,
            time_source=options.time_source,
            start=options.start,
            end=options.end,
            urdf=None if options.urdf is None else str(options.urdf.expanduser().absolute()),
        )
        flagged = {k for k in ROBOT_KEYS if getattr(options, k) is not None}
        replaced: list[tuple[str, float | str]] = [
            (k, v) for k in ROBOT_KEYS if k in flagged and (v := getattr(self.robot, k)) is not None
        ]
        if options.urdf is not None and self.channels.urdf is not None:
            replaced.append(("urdf", self.channels.urdf))
        return replace(
            self, robot=robot, detect=detect, channels=channels, below_metadata=self.below_metadata - flagged,
            replaced=(*self.replaced, *replaced),
        )  # fmt: skip

    def yielding_to_metadata(self) -> Config:
        """This config as one found above the log's folder: its robot values count only where the
        log's own metadata has none."""
        given = {k for k in ROBOT_KEYS if getattr(self.robot, k) is not None}
        return replace(self, below_metadata=frozenset(given))

    def robot_params(self, metadata: Mapping[str, str] | None = None, log: str = "the log") -> RobotParams:
        """Resolve the robot: flags/config first, then the log's metadata (which outranks a file found
        above the log's folder: `below_metadata`); mass and CoM height required."""
        metadata = metadata or {}
        values: dict[str, float | None] = {}
        for key in ROBOT_KEYS:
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
        robot = RobotParams(
            mass=mass, com_height=com_height, c_ymax=values["c_ymax"],
            ft_sensor_height=self.robot.ft_sensor_height,
        )  # fmt: skip
        check_robot_detect(robot, self.detect, f"{self._where()} for {log}")
        return robot

    def _where(self) -> str:
        return str(self.source) if self.source else "defaults"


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
    data = read_toml(Path(path))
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


def _least(least: Least) -> Check:
    def check(value: Any, where: str) -> float:
        number, problem = number_problem(value, least, text=False)
        if problem is not None:
            raise _fail(where, value, problem)
        assert number is not None
        return number

    return check


_positive = _least("positive")
_non_negative = _least("non-negative")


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
        "creep_z": _positive,
        "creep_share": _non_negative,
        "slip_z_release": _non_negative,
        "join_share": _non_negative,
        "min_slip_distance": _non_negative,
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
    check_filter(filt, name)
    detect = DetectParams(**sections.get("detect", {}))
    check_detect(detect, name)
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


def _metadata_number(text: str, key: str, log: str) -> float:
    value, problem = number_problem(text, "positive")
    if problem is not None or value is None:
        flag = "--" + key.replace("_", "-")
        raise ConfigError(
            f"{log}: metadata {key} = {text!r}: {problem}; pass {flag} or set [robot] {key} in {CONFIG_NAME}"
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
