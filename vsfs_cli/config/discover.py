"""Finding logs under directories, and where each one's outputs and configuration live.

A log is a `.mcap`, `.bag`, `.csv` or bare `.db3` file, or a ROS 2 bag directory (one holding
`metadata.yaml`), which counts as ONE log: nothing inside it is listed on its own. Our own outputs
(`*.slip.csv`, `*.events.csv`, `*.slip.mcap`), ground-truth files (`*.truth*.csv`) and batch tables
are never taken for inputs, nor is anything under the output directory; `find_logs`' caller can
name more (`exclude`: batch gives every writer's outputs, writers/recognize.py).
"""

from __future__ import annotations

import fnmatch
import os
from collections.abc import Callable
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
        """Name the outputs are given: `output_name` (README, "Output names")."""
        return output_name(self.path)

    def out_dir(self, out: Path) -> Path:
        """Where this log's outputs go: the input tree mirrored under `out`."""
        parent = Path(self.rel).parent
        return out / parent


# Which of the logs sharing a stem in one folder keeps the stem alone (README, "Output names").
# A ROS 2 bag directory comes first: its name is its stem, it has no format suffix to keep.
_NAME_PRIORITY = ("", ".mcap", ".bag", ".db3", ".csv")  # "": a ROS 2 bag directory


def _bare_stem(log: Path) -> str:
    return log.name if log.is_dir() else log.stem


def _priority(log: Path) -> int:
    suffix = "" if log.is_dir() else log.suffix.lower()
    return _NAME_PRIORITY.index(suffix) if suffix in _NAME_PRIORITY else len(_NAME_PRIORITY)


def logs_beside(log: Path) -> list[Path]:
    """The other logs in the folder of `log` (files by suffix, ROS 2 bag directories), sorted."""
    log = Path(log)
    folder = log.resolve().parent if log.is_dir() else log.parent
    name = log.resolve().name if log.is_dir() else log.name
    try:
        entries = sorted(folder.iterdir())
    except OSError:
        return []
    return [
        p for p in entries if p.name != name and ((p.is_file() and _is_input_file(p.name)) or is_bag_dir(p))
    ]


def output_name(log: Path) -> str:
    """The name a log's outputs get (`<name>.slip.csv`, ...), by the one rule of the README's
    "Output names": the log's stem (a bag directory: its name); when other logs in its folder share
    that stem, the first of them in the order bag directory, .mcap, .bag, .db3, .csv keeps the stem
    and the others keep their format, i.e. their full file name (`walk.bag` -> `walk.bag`). A stem
    that equals another log's file name is never used alone either. File names are unique in a folder,
    so two logs of one folder never get one name, whatever command writes their outputs."""
    log = Path(log)
    name = log.resolve().name if log.is_dir() else log.name
    stem = _bare_stem(log.resolve()) if log.is_dir() else log.stem
    for other in logs_beside(log):
        if other.name == stem:
            return name
        if _bare_stem(other) == stem and _priority(other) <= _priority(log):
            return name
    return stem


def is_bag_dir(path: Path) -> bool:
    return path.is_dir() and (path / BAG_METADATA).is_file()


def _is_input_file(name: str) -> bool:
    low = name.lower()
    if not low.endswith(LOG_SUFFIXES):
        return False
    return not any(fnmatch.fnmatch(low, pat) for pat in _NOT_INPUTS)


Exclude = Callable[[Path], bool]  # True: a file that is no log (e.g. one of vsfs's own outputs)


def _walk(root: Path, skip: Path | None, exclude: Exclude | None = None) -> list[Path]:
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
        files = (here / f for f in sorted(filenames) if _is_input_file(f))
        found.extend(f for f in files if exclude is None or not exclude(f))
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


def find_logs(
    paths: list[Path], glob: str | None = None, out: Path | None = None, exclude: Exclude | None = None
) -> list[LogRef]:
    """Logs under `paths` (directories searched recursively, files taken as they are, unless
    `exclude` says a file is no log: then it is a ConfigError).

    `glob` narrows the result: matched (case-sensitive, `*` also crossing folders) against the path
    relative to its root (posix) and against the bare name, so both `*.mcap` and `robot_a/*run_*.csv` work.
    Raises ConfigError for a path that does not exist.
    """
    refs: list[LogRef] = []
    for path, prefix in zip(paths, _root_prefixes(paths), strict=True):
        if not path.exists():
            raise ConfigError(f"{path}: no such file or directory; give a directory of logs or a log file")
        if path.is_file() or is_bag_dir(path):
            if path.is_file() and exclude is not None and exclude(path):
                raise ConfigError(f"{path} is an output of vsfs, not a log; give the log it was made from")
            root = path.parent
            logs = [path]
        else:
            root = path
            logs = _walk(path, out, exclude)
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


def in_logs_folder(log: Path, config: Path) -> bool:
    """Whether a config file lies in the log's own folder (for a ROS 2 bag directory: in it, or in the
    folder that holds it), where it outranks the log's metadata; one further up yields to it."""
    log = log.resolve()
    folders = {log, log.parent} if log.is_dir() else {log.parent}
    return config.resolve().parent in folders
