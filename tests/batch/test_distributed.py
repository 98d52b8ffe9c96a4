import builtins
import csv
from pathlib import Path

import pytest
from batch_support import ANALYZE, broken_log, good_log

from vsfs_cli.batch.execute import execute
from vsfs_cli.config.options import Options
from vsfs_cli.errors import ConfigError

distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")


@pytest.fixture(scope="module")
def cluster():
    # Loopback only, no dashboard: nothing is bound to 0.0.0.0.
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, scheduler_port=0, worker_dashboard_address=None,
    ) as c:  # fmt: skip
        yield c


def rows(out: Path) -> list[dict[str, str]]:
    with (out / "batch_summary.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_dask_run_matches_local_run(tmp_path: Path, cluster) -> None:
    root = tmp_path / "logs"
    good_log(root / "a" / "walk1.csv", slips=True)
    good_log(root / "a" / "walk2.csv")
    good_log(root / "b" / "walk3.csv", slips=True)
    broken_log(root / "b" / "bad.csv")
    local, remote = tmp_path / "local", tmp_path / "dask"
    r_local = execute([root], local, Options(), jobs=2, show_progress=False, analyze=ANALYZE)
    r_dask = execute([root], remote, Options(), scheduler=cluster.scheduler_address,
                     show_progress=False, analyze=ANALYZE)  # fmt: skip
    assert r_local.exit_code == r_dask.exit_code == 1
    assert rows(local) == rows(remote)
    slips = sorted(p.relative_to(local) for p in local.rglob("*.slip.csv"))
    assert len(slips) == 3
    for rel in slips:
        assert (local / rel).read_bytes() == (remote / rel).read_bytes(), rel
    # and a Dask run resumes from the stamps like a local one
    again = execute([root], remote, Options(), scheduler=cluster.scheduler_address,
                    show_progress=False, analyze=ANALYZE)  # fmt: skip
    assert again.skipped == 3


def test_without_dask_the_error_says_how_to_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real_import = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name == "distributed" or name.startswith(("distributed.", "dask")):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    good_log(tmp_path / "logs" / "a.csv")
    with pytest.raises(ConfigError, match=r'pip install "vsfs-cli\[dask\]"') as err:
        execute([tmp_path / "logs"], tmp_path / "out", Options(), scheduler="tcp://127.0.0.1:1",
                show_progress=False)  # fmt: skip
    assert err.value.exit_code == 2


def test_unreachable_scheduler_is_a_usage_error(tmp_path: Path) -> None:
    good_log(tmp_path / "logs" / "a.csv")
    import vsfs_cli.batch.distributed as d

    old, d.CONNECT_TIMEOUT_S = d.CONNECT_TIMEOUT_S, 1
    try:
        with pytest.raises(ConfigError, match="cannot reach"):
            execute([tmp_path / "logs"], tmp_path / "out", Options(), scheduler="tcp://127.0.0.1:9",
                    show_progress=False)  # fmt: skip
    finally:
        d.CONNECT_TIMEOUT_S = old


def test_relative_paths_work_on_workers_with_another_cwd(
    tmp_path: Path, cluster, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The cluster's workers started in another working directory, as remote workers would.
    monkeypatch.chdir(tmp_path)
    good_log(Path("logs") / "walk.csv", slips=True)
    result = execute([Path("logs")], Path("out"), Options(), scheduler=cluster.scheduler_address,
                     show_progress=False, analyze=ANALYZE)  # fmt: skip
    assert [(r["log"], r["status"]) for r in result.rows] == [("logs/walk.csv", "ok")]
    assert (tmp_path / "out" / "walk.slip.csv").is_file()
