"""What every test shares: simulated walks, and the check that the suite leaves no temp folders.

Writing a simulated walk costs about a second per format (every message built and serialised), and
several modules want the same walk in many formats. `walk_logs(spec)` simulates each spec once per
session and writes each (spec, format) once, on first use, into a folder of that spec's own (with
the `vsfs.toml` and the truth files write_simulation puts beside its first log: the truth of every
format is the same, and no test reads it there). The logs are shared: a test reads them, and one
that changes a log works on a copy in its own tmp_path.

For the whole session the temp dir (tempfile's and TMPDIR, which the CLI's subprocesses inherit) is a
folder of pytest's own basetemp, so the check sees only what this run made, not what other programs on
the machine make in /tmp meanwhile. At the end, a `vsfs*` or `tmp*` folder still in it is a leak (an
example log, a `tempfile.mkdtemp()` nobody removed): the session fails, naming them. One folder is
made in the machine's temp dir before that: multiprocessing's own (`pymp-*`, the batch pool's
forkserver socket), which its finaliser removes when the process exits. Made in the session's folder,
it died with it: pytest unlocks its basetemp when the session ends, and any other pytest session on
the machine that finishes before this process has exited may remove an unlocked basetemp older than
its three newest, so the finaliser found it gone and printed a FileNotFoundError.
"""

from __future__ import annotations

import multiprocessing.util
import shutil
import sys
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

import pytest

from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import Simulation, simulate
from vsfs_cli.sim.logfiles import LOG_FORMATS, write_simulation

LEAKS = ("vsfs", "tmp")  # names our code and tests give temp folders (vsfs-..., mkdtemp's default tmp...)

# One file (or bag folder) name per format of vsfs_cli.sim.logfiles.LOG_FORMATS.
LOG_NAMES = {
    "mcap": "log.mcap", "mcap-ros1": "log.ros1.mcap", "mcap-json": "log.json.mcap", "csv": "log.csv",
    "bag": "log.bag", "bag-bz2": "log.bz2.bag", "bag-plain": "log.plain.bag",
    "rosbag2-sqlite3": "bag_sqlite", "rosbag2-mcap": "bag_mcap",
    "rosbag2-sqlite3-zstd": "bag_sqlite_zstd", "rosbag2-mcap-zstd": "bag_mcap_zstd", "db3": "log.db3",
}  # fmt: skip
assert set(LOG_NAMES) == set(LOG_FORMATS), "a new log format gets a name here"

# A short walk (about 4.3 s, half the default rates) with one slip: the walk the reader tests write in
# every format to compare the formats' reads and byte counts.
SHORT_WALK = GaitSpec(steps=2, stand_start=0.8, stand_end=0.5, imu_rate=500.0, ft_rate=500.0, zmp_rate=250.0,
                      seed=7, slips=(InjectedSlip("right", 0.9, 0.2, 40.0),))  # fmt: skip

# A walk with TF through the base (world -> base_link -> soles) at 200 Hz: the TF reader tests write it
# in every ROS format to compare the fast and the generic TF decoding, the metering tests count its bytes.
TF_WALK = GaitSpec(
    steps=3, stand_start=0.8, stand_end=0.5, seed=4, publish_tf=True, tf_base=True, tf_rate=200.0
)


class Walk:
    """One spec's simulation and its logs, each format written on first use."""

    def __init__(self, spec: GaitSpec, folder: Path) -> None:
        self.spec = spec
        self.folder = folder
        self.sim: Simulation = simulate(spec)
        self._logs: dict[str, Path] = {}

    def log(self, fmt: str) -> Path:
        if fmt not in self._logs:
            path = self.folder / LOG_NAMES[fmt]
            if self._logs:  # the folder has its vsfs.toml and the walk's truth files: the log alone
                LOG_FORMATS[fmt](self.sim, path)
            else:
                write_simulation(self.sim, path, fmt)
            self._logs[fmt] = path
        return self._logs[fmt]

    def logs(self, formats: Iterable[str]) -> dict[str, Path]:
        """format -> its log, in the order given."""
        return {fmt: self.log(fmt) for fmt in formats}


class Walks:
    """walk_logs(spec) -> the session's Walk of that spec."""

    def __init__(self, factory: pytest.TempPathFactory) -> None:
        self._factory = factory
        self._walks: dict[GaitSpec, Walk] = {}

    def __call__(self, spec: GaitSpec) -> Walk:
        if spec not in self._walks:
            self._walks[spec] = Walk(spec, self._factory.mktemp("walk"))
        return self._walks[spec]


@pytest.fixture(scope="session")
def walk_logs(tmp_path_factory: pytest.TempPathFactory) -> Walks:
    return Walks(tmp_path_factory)


@pytest.fixture(scope="session")
def short_walk(walk_logs: Walks) -> Walk:
    return walk_logs(SHORT_WALK)


@pytest.fixture(scope="session")
def tf_walk(walk_logs: Walks) -> Walk:
    return walk_logs(TF_WALK)


# Session fixtures that cost seconds to build (a simulation, its logs): every test file using one of
# them, and so transitively every file sharing one with those, is one xdist group, run on one worker,
# so each is built once a run. Any other file is a group of its own (as --dist loadfile had it).
SHARED_FIXTURES = ("short_walk", "tf_walk", "layout_sims", "corpus_base")  # corpus_base: tests/badinput


@pytest.hookimpl(tryfirst=True)  # before xdist reads the groups (older xdist reads them in this hook)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    uses: dict[str, set[str]] = {}  # file -> the shared fixtures its tests use
    for item in items:
        names = getattr(item, "fixturenames", ())  # the closure: layout_logs brings layout_sims
        uses.setdefault(item.nodeid.split("::")[0], set()).update(f for f in SHARED_FIXTURES if f in names)
    group = {file: file for file in uses}
    for fixture in SHARED_FIXTURES:  # merge the groups of the files using this fixture, transitively
        users = [f for f, used in uses.items() if fixture in used]
        merged = {group[f] for f in users}
        name = "+".join(sorted({fx for f, g in group.items() if g in merged for fx in uses[f]}))
        for f in group:
            if group[f] in merged:
                group[f] = name
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(group[item.nodeid.split("::")[0]]))


@pytest.fixture(scope="session", autouse=True)
def no_temp_folders_left(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    multiprocessing.util.get_temp_dir()  # made now, in the machine's temp dir (see the module doc)
    temp = tmp_path_factory.mktemp("tempdir", numbered=False)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tempfile, "tempdir", str(temp))
        mp.setenv("TMPDIR", str(temp))
        yield temp
        support = sys.modules.get("batch_support")  # its shared logs last the session, not the process
        if support is not None:
            support.remove_cache()
    left = sorted(p.name for p in temp.iterdir() if p.name.startswith(LEAKS))
    for name in left:
        shutil.rmtree(temp / name, ignore_errors=True)
    assert not left, f"the tests left {len(left)} folder(s) in the temp dir: {', '.join(left)}"
