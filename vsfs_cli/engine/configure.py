"""The configuration of one log: the config file (given, or found by the one discovery rule and
ranked against the log's metadata) with the options on top, and the hash of what it settles."""

from __future__ import annotations

import hashlib
from pathlib import Path

from vsfs_cli.config.loading import Config, as_dict, config_for_log
from vsfs_cli.config.options import Options
from vsfs_cli.writers.stamp import config_hash


def resolve_config(log: Path, options: Options) -> Config:
    """Config file (explicit or discovered, ranked against the log's metadata) with the options on top."""
    return config_for_log(log, options.config, options.cwd).with_options(options)


def config_fingerprint(config: Config, compression: str, include_input: bool) -> str:
    """The configuration hash of a run: what the file and the options settle, the output options that
    change a file's bytes, and the package version (the robot values the log's metadata gives are
    covered by the input hash). The output formats are not in it: outputs of other formats of the same
    run are kept beside (the run record lists each file). A URDF file given (`--urdf`, `[channels]
    urdf`) counts by its content, not only its path: an edited URDF moves the feet."""
    from vsfs_cli.version import __version__

    effective = as_dict(config)
    effective.pop("config_file", None)  # the content counts, not where it came from
    if config.below_metadata:  # ... and whether it outranks the log's metadata
        effective["below_metadata"] = sorted(config.below_metadata)
    effective["_vsfs"] = {
        "version": __version__,
        "compression": compression,
        "mcap_include_input": include_input,
    }
    if config.channels.urdf is not None:
        effective["_urdf_sha256"] = _file_digest(Path(config.channels.urdf))
    return config_hash(effective)


def _file_digest(path: Path) -> str:
    """sha256 of a small file's bytes; an unreadable file has none (the read stage says why)."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return "unreadable"
