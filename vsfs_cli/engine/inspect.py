"""What `vsfs info` shows: the log's channels and the role each maps to (or why not), and what was
salvaged of a cut-off log; nothing analysed."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from vsfs_cli.config.options import Options
from vsfs_cli.engine.configure import resolve_config
from vsfs_cli.engine.read import require_log
from vsfs_cli.model.params import ChannelParams

if TYPE_CHECKING:
    from vsfs_cli.readers import Inspection


def inspect_log(log: Path | str, options: Options | None = None) -> Inspection:
    """The channels of `log` and their roles, mapped with the options' channel flags and config."""
    options = options or Options()
    log = Path(log)
    require_log(log)
    return _inspect(log, resolve_config(log, options).channels)


def _inspect(log: Path, channels: ChannelParams) -> Inspection:
    from vsfs_cli.readers import inspect

    return inspect(log, channels)
