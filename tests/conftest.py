"""What every test shares: the check that the suite leaves no folders in the temp dir.

For the whole session the temp dir (tempfile's and TMPDIR, which the CLI's subprocesses inherit) is a
folder of pytest's own basetemp, so the check sees only what this run made, not what other programs on
the machine make in /tmp meanwhile. At the end, a `vsfs*` or `tmp*` folder still in it is a leak (an
example log, a `tempfile.mkdtemp()` nobody removed): the session fails, naming them.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

LEAKS = ("vsfs", "tmp")  # names our code and tests give temp folders (vsfs-..., mkdtemp's default tmp...)


@pytest.fixture(scope="session", autouse=True)
def no_temp_folders_left(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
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
