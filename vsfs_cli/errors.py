"""The project's error types: the only exceptions the CLI turns into exit codes.

The Python API raises them with the CLI's messages, one line each:

    >>> import vsfs_cli
    >>> try:
    ...     vsfs_cli.analyze("missing.mcap", mass=42.0, com_height=0.8)
    ... except vsfs_cli.InputError as err:
    ...     print(err, err.exit_code)
    log missing.mcap not found; check the path 3
"""

from __future__ import annotations


class VsfsError(Exception):
    """Base class. The message is one line: what is wrong, where, and how to fix it."""

    exit_code = 3

    def __str__(self) -> str:
        # One line whatever the cause embeds (parser messages often span lines).
        return " ".join(super().__str__().split())


class ConfigError(VsfsError):
    """A usage or configuration problem (exit 2): a bad flag, key or value."""

    exit_code = 2


class InputError(VsfsError):
    """A log that cannot be analysed (exit 3): unreadable, missing channels, bad data."""

    exit_code = 3


class CheckFailed(VsfsError):
    """A check rule failed or a batch had failures (exit 1)."""

    exit_code = 1
