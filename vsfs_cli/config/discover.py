"""Finding logs under directories, and where each one's outputs and configuration live.

A log is a `.mcap`, `.bag`, `.csv` or bare `.db3` file, or a ROS 2 bag directory (one holding
`metadata.yaml`), which counts as ONE log: nothing inside it is listed on its own. Our own outputs
(`*.slip.csv`, `*.events.csv`, `*.slip.mcap`), ground-truth files (`*.truth*.csv`) and batch tables
are never taken for inputs, nor is anything under the output directory.
"""

from __future__ import annotations

import fnmatch
import os
from dataclasses import dataclass
from pathlib import Path

from vsfs_cli.errors import ConfigError

LOG_SUFFIXES = (".mcap", ".bag", ".csv", ".db3")
CONFIG_NAME = "vsfs.toml"
BAG_METADATA = "metadata.yaml"
_NOT_INPUTS = ("*.slip.csv", "*.events.csv", "*.slip.mcap", "*.truth*.csv", "batch_summary.csv")


@dataclass(frozen=True, order=True)
class LogRef:
    """One log found: `path` as the user can open it, `rel` its place under the output root (posix)."""

    rel: str
    path: Path
    root: Path

    @property
    def stem(self) -> str:
        """Name the outputs are given (README, Outputs): a bag directory's name, else the file's stem."""
        return self.path.name if self.path.is_dir() else self.path.stem

    def out_dir(self, out: Path) -> Path:
        """Where this log's outputs go: the input tree mirrored under `out`."""
        parent = Path(self.rel).parent
        return out / parent


def is_bag_dir(path: Path) -> bool:
    return path.is_dir() and (path / BAG_METADATA).is_file()


def _is_input_file(name: str) -> bool:
    low = name.lower()
    if not low.endswith(LOG_SUFFIXES):
        return False
    return not any(fnmatch.fnmatch(low, pat) for pat in _NOT_INPUTS)


def _walk(root: Path, skip: Path | None) -> list[Path]:
    """Every log under `root`, bag directories whole, in sorted order."""
    found: list[Path] = []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        here = Path(dirpath)
        if skip is not None and _inside(here, skip):
            dirnames[:] = []
            continue
        if here != root and (here / BAG_METADATA).is_file():
            found.append(here)  # a ROS 2 bag directory: one log, do not look inside
            dirnames[:] = []
            continue
        if here == root and (here / BAG_METADATA).is_file():
            found.append(here)
            break
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        found.extend(here / f for f in sorted(filenames) if _is_input_file(f))
    return found


def _inside(path: Path, parent: Path) -> bool:
    try:
        path.resolve().relative_to(parent.resolve())
    except ValueError:
        return False
    return True


def _root_prefixes(roots: list[Path]) -> list[str]:
    """With several roots each gets its own top folder in the output tree (its name, made unique)."""
    if len(roots) == 1:
        return [""]
    seen: dict[str, int] = {}
    out = []
    for root in roots:
        name = root.resolve().name or "root"
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}-{seen[name]}")
    return out


def find_logs(paths: list[Path], glob: str | None = None, out: Path | None = None) -> list[LogRef]:
    """Logs under `paths` (directories searched recursively, files taken as they are).

    `glob` narrows the result: matched (case-sensitive, `*` also crossing folders) against the path
    relative to its root (posix) and against the bare name, so both `*.mcap` and `robot_a/*run_*.csv` work.
    Raises ConfigError for a path that does not exist.
    """
    refs: list[LogRef] = []
    for path, prefix in zip(paths, _root_prefixes(paths), strict=True):
        if not path.exists():
            raise ConfigError(f"{path}: no such file or directory; give a directory of logs or a log file")
        if path.is_file() or is_bag_dir(path):
            root = path.parent
            logs = [path]
        else:
            root = path
            logs = _walk(path, out)
        for log in logs:
            rel = log.relative_to(root).as_posix()
            if glob is not None and not _matches(rel, glob):
                continue
            refs.append(LogRef(rel=f"{prefix}/{rel}" if prefix else rel, path=log, root=root))
    return sorted(set(refs), key=lambda r: r.rel)


def _matches(rel: str, pattern: str) -> bool:
    name = rel.rsplit("/", 1)[-1]
    return fnmatch.fnmatchcase(rel, pattern) or fnmatch.fnmatchcase(name, pattern)


def nearest_config(log: Path) -> Path | None:
    """The nearest `vsfs.toml` at or above the log's directory (a bag directory counts as its own).

    The search stops at the top of a git repository (a directory holding `.git`) or the filesystem root,
    so a stray file far up the tree of an unrelated checkout is not picked up.
    """
    here = (log if log.is_dir() else log.parent).resolve()
    while True:
        candidate = here / CONFIG_NAME
        if candidate.is_file():
            return candidate
        if (here / ".git").exists() or here.parent == here:
            return None
        here = here.parent
