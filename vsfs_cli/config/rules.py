"""The rules a parameter must keep, each in one place, whoever gives the value (a flag, a keyword, a
config file's key, the log's metadata): the callers only say where the value came from.

The numpy core trusts what it is given: every rule it relies on is checked here, before any log is read
(or, for the contact levels, which default to a share of the robot's weight, once the robot is known).
Also the one TOML reader of the project.
"""

from __future__ import annotations

import contextlib
import math
import tomllib
from pathlib import Path
from typing import Any, Literal

from vsfs_cli.errors import ConfigError
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams

Least = Literal["positive", "non-negative"]


def number_problem(value: Any, least: Least, text: bool = True) -> tuple[float | None, str | None]:
    """(the number, None) if `value` is a number (or, with `text`, a number's text: a flag, the log's
    metadata) that keeps `least`, else (the number or None, what is wrong). One rule for the robot's
    mass, the thresholds, every number; a TOML file has numbers of its own (`text=False`)."""
    number: float | None = None
    if isinstance(value, str) and text:
        with contextlib.suppress(ValueError):
            number = float(value)
    elif isinstance(value, int | float) and not isinstance(value, bool):
        number = float(value)
    if number is None:
        return None, "must be a number"
    if not math.isfinite(number):
        return number, "must be a finite number"
    if least == "positive" and number <= 0:
        return number, "must be greater than 0"
    if number < 0:
        return number, "must be 0 or greater"
    return number, None


def check_filter(filt: FilterParams, where: str) -> None:
    """The observer needs the slow offset filter slower than the acceleration filter."""
    if filt.tau1 <= filt.tau2:
        raise ConfigError(
            f"{where}: [filter] tau1 = {filt.tau1:g} must be greater than tau2 = {filt.tau2:g}"
            " (tau1 is the slow offset filter); swap or change them"
        )


def check_detect(detect: DetectParams, where: str) -> None:
    """A slip ends below where it starts (force and speed); contact ends below where it starts."""
    if detect.slip_speed_release >= detect.slip_speed:
        raise ConfigError(
            f"{where}: [detect] slip_speed_release = {detect.slip_speed_release:g} must be below slip_speed"
            f" = {detect.slip_speed:g}; lower slip_speed_release"
        )
    release = detect.slip_release
    if release is not None and release > detect.slip_threshold:
        raise ConfigError(
            f"{where}: [detect] slip_release = {release:g} must not exceed slip_threshold"
            f" = {detect.slip_threshold:g}; lower [detect] slip_release or raise the slip threshold"
        )
    if detect.contact_on is not None and detect.contact_off is not None:
        check_contact(detect.contact_on, detect.contact_off, where)


def check_contact(on: float, off: float, where: str) -> None:
    if off > on:
        raise ConfigError(
            f"{where}: [detect] contact_off = {off:g} must not exceed contact_on = {on:g}; lower"
            " contact_off (unset, they are 4 % and 8 % of the robot's weight)"
        )


def check_robot_detect(robot: RobotParams, detect: DetectParams, where: str) -> None:
    """The contact levels once the robot's weight is known (their defaults are shares of it)."""
    on, off = detect.contact_levels(robot.mass)
    check_contact(on, off, where)


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file as data; ConfigError (the file, what is wrong, the fix) if it cannot be read."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as err:
        reason = err.strerror or err
        raise ConfigError(f"cannot read {path}: {reason}; check the path and permissions") from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}; fix the syntax") from err


def parse_toml(text: str, where: str) -> dict[str, Any]:
    """TOML text as data; ConfigError naming `where` if it is not valid TOML."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{where}: invalid TOML: {err}; fix the syntax") from err
