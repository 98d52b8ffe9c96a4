"""vsfs: the Virtual Slip Force Sensor for walking-biped logs.

From Python (README, From Python):

    >>> import vsfs_cli
    >>> from vsfs_cli.sim.logfiles import example_log
    >>> result = vsfs_cli.analyze(example_log(), mass=114.0, com_height=0.8)
    >>> sorted(result.summary["legs"])
    ['left', 'right']

The names below are loaded on first use, so `vsfs --help` does not pay for pandas and the stages.
The engine that runs a log through the stages is `vsfs_cli.engine`; the CLI is `vsfs_cli.cli`.
"""

from typing import TYPE_CHECKING

from vsfs_cli.version import __version__

if TYPE_CHECKING:
    from vsfs_cli.api import Result, analyze, analyze_frame
    from vsfs_cli.errors import ConfigError, InputError, VsfsError

del TYPE_CHECKING  # no typing names in the package's namespace (nor `annotations`: no __future__ import)

# the public API: api.__all__ is the same list (tests/api/test_api.py checks it)
__all__ = ["ConfigError", "InputError", "Result", "VsfsError", "__version__", "analyze", "analyze_frame"]

_LAZY = {
    "analyze": "vsfs_cli.api",
    "analyze_frame": "vsfs_cli.api",
    "Result": "vsfs_cli.api",
    "VsfsError": "vsfs_cli.errors",
    "ConfigError": "vsfs_cli.errors",
    "InputError": "vsfs_cli.errors",
}


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'vsfs_cli' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once: later lookups find it without this hook
    return value


def __dir__() -> list[str]:
    """The public names only (not the loader's own `importlib`, `_LAZY`, module dunders)."""
    return sorted(__all__)
