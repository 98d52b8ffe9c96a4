import csv
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from batch_support import ANALYZE, batch_command, broken_log, good_log

from vsfs_cli.batch.execute import execute
from vsfs_cli.batch.tasks import COLUMNS
from vsfs_cli.config.options import Options
from vsfs_cli.errors import ConfigError
from vsfs_cli.writers.stamp import RECORD_SUFFIX as STAMP_SUFFIX


def run(paths, out, settings=None, **kw):
    kw.setdefault("jobs", 2)
    return execute(list(paths), out, settings or Options(), show_progress=False, analyze=ANALYZE, **kw)


def table(out: Path) -> list[dict[str, str]]:
    with (out / "batch_summary.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    root = tmp_path / "logs"
    good_log(root / "robot_a" / "walk1.csv", slips=True)
    good_log(root / "robot_a" / "day2" / "walk2.csv")
    broken_log(root / "robot_b" / "bad.csv")
    return root


def test_good_and_broken_logs_give_the_table_and_exit_1(tree: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = run([tree], out)
    assert result.exit_code == 1
    rows = table(out)
    assert [r["log"] for r in rows] == [
        str(tree / "robot_a/day2/walk2.csv"), str(tree / "robot_a/walk1.csv"), str(tree / "robot_b/bad.csv"),
    ]  # fmt: skip
    assert list(rows[0]) == list(COLUMNS)
    assert [r["status"] for r in rows] == ["ok", "ok", "failed"]
    assert "bad.csv" in rows[2]["error"]
    assert int(rows[1]["events_left"]) + int(rows[1]["events_right"]) > 0
    doc = json.loads((out / "batch_summary.json").read_text())
    assert [r["status"] for r in doc["logs"]] == ["ok", "ok", "failed"]
    # the output tree mirrors the input tree
    for rel in ("robot_a/walk1", "robot_a/day2/walk2"):
        for suffix in (".slip.csv", ".events.csv", ".summary.json", STAMP_SUFFIX):
            assert (out / f"{rel}{suffix}").is_file(), rel + suffix
    assert not list(out.rglob("bad.*"))


def test_up_to_date_logs_are_skipped_unless_forced(tree: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = run([tree], out)
    assert first.skipped == 0
    slip = out / "robot_a/walk1.slip.csv"
    mtime = slip.stat().st_mtime_ns
    second = run([tree], out)
    assert second.skipped == 2  # the broken log is tried again: it has no stamp
    assert slip.stat().st_mtime_ns == mtime
    assert table(out) == [{**r} for r in table(out)]
    assert [r["status"] for r in second.rows] == [r["status"] for r in first.rows]
    forced = run([tree], out, force=True)
    assert forced.skipped == 0
    assert slip.stat().st_mtime_ns != mtime


def test_changed_input_or_configuration_is_redone(tree: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    run([tree], out)
    good_log(tree / "robot_a" / "day2" / "walk2.csv", slips=True)  # new content
    assert run([tree], out).skipped == 1
    assert run([tree], out, Options(slip_threshold=30.0)).skipped == 0
    assert run([tree], out, Options(slip_threshold=30.0)).skipped == 2


def test_glob_narrows_the_batch(tree: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = run([tree], out, glob="robot_a/*")
    assert result.exit_code == 0
    assert [Path(r["log"]).name for r in table(out)] == ["walk2.csv", "walk1.csv"]
    with pytest.raises(ConfigError, match="--glob"):
        run([tree], out, glob="*.mcap")


def test_nearest_vsfs_toml_wins_per_subtree(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    (root / "heavy").mkdir(parents=True)
    (root / "vsfs.toml").write_text("[robot]\nmass = 114.0\ncom_height = 0.8\n")
    (root / "heavy" / "vsfs.toml").write_text("[robot]\nmass = 150.0\ncom_height = 0.8\n")
    good_log(root / "top.csv", write_config=False)
    good_log(root / "heavy" / "deep" / "h.csv", write_config=False)
    good_log(root / "heavy" / "h2.csv", write_config=False)
    out = tmp_path / "out"
    assert run([root], out).exit_code == 0
    mass = {
        p.name: json.loads(p.read_text())["parameters"]["robot"]["mass"] for p in out.rglob("*.summary.json")
    }
    assert mass == {"top.summary.json": 114.0, "h.summary.json": 150.0, "h2.summary.json": 150.0}
    # flags win over every file
    run([root], out, Options(mass=99.0))
    mass = {json.loads(p.read_text())["parameters"]["robot"]["mass"] for p in out.rglob("*.summary.json")}
    assert mass == {99.0}


def test_same_stem_in_one_folder_gets_names_that_keep_the_format(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    good_log(root / "walk.csv")
    good_log(root / "walk.mcap")
    result = run([root], tmp_path / "out")
    assert [r["status"] for r in result.rows] == ["ok", "ok"]
    assert (tmp_path / "out" / "walk.slip.csv").is_file()  # the MCAP keeps the stem
    assert (tmp_path / "out" / "walk.csv.slip.csv").is_file()


def _outputs_valid(out: Path, logs: list[Path], root: Path) -> None:
    assert not [p for p in out.rglob("*") if p.name.startswith(".")], "temporary files left behind"
    for log in logs:
        base = out / log.relative_to(root).with_suffix("")
        stamp = json.loads(Path(f"{base}{STAMP_SUFFIX}").read_text())
        for name, size in stamp["outputs"].items():
            assert (base.parent / name).stat().st_size == size
        with Path(f"{base}.slip.csv").open(newline="") as fh:
            rows = list(csv.reader(fh))
        assert len(rows) > 10
        assert all(len(r) == len(rows[0]) for r in rows)
        json.loads(Path(f"{base}.summary.json").read_text())


# python -c _SIGINT_DEFAULT ARGS...: `python ARGS...` with SIGINT's default disposition, whatever this one's
_SIGINT_DEFAULT = (
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL);"
    " os.execv(sys.executable, [sys.executable, *sys.argv[1:]])"
)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["kill-9", "ctrl-c"])
def test_a_killed_batch_resumes_cleanly(tmp_path: Path, sig: signal.Signals) -> None:
    root = tmp_path / "logs"
    logs = [good_log(root / f"g{i // 4}" / f"walk{i}.{'mcap' if i % 2 else 'csv'}", slips=i % 3 == 0)
            for i in range(12)]  # fmt: skip
    out = tmp_path / "out"
    # One job: after the first stamp eleven logs remain, one at a time, so a loaded machine that is
    # slow to deliver the signal still kills the batch mid-run rather than after it finished.
    cmd, env = batch_command(root, out, jobs=1)
    if sig == signal.SIGINT:
        # Ctrl-C as a terminal's foreground job gets it: a test runner started in the background of a
        # script (`pytest &`, nohup) ignores SIGINT, its children inherit that, and the batch would
        # rightly ignore Ctrl-C too and finish with 0.
        cmd = [cmd[0], "-c", _SIGINT_DEFAULT, *cmd[1:]]
    proc = subprocess.Popen(
        cmd, env=env, start_new_session=True, stderr=subprocess.PIPE, stdout=subprocess.PIPE
    )
    deadline = time.monotonic() + 60
    while not list(out.rglob(f"*{STAMP_SUFFIX}")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no log finished in time"
        time.sleep(0.02)
    # The whole job, mid-run: the CLI and its workers (as kill -9 -PGID, or Ctrl-C in a terminal).
    os.killpg(proc.pid, sig)
    _, stderr = proc.communicate(timeout=30)
    if sig == signal.SIGINT:
        assert proc.returncode == 130
        assert b"vsfs: error: interrupted" in stderr
    # The job is dead: a stamp here is final (written last, atomically), so its log is finished.
    finished = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in out.rglob(f"*{STAMP_SUFFIX}")}
    assert len(finished) < len(logs), "the batch finished before it was killed"
    assert not (out / "batch_summary.csv").exists()

    # The rerun (in-process, default settings, as the CLI's) reuses exactly the finished logs.
    result = run([root], out)
    assert result.exit_code == 0
    assert result.skipped == len(finished)
    assert {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in finished} == finished
    assert [r["status"] for r in table(out)] == ["ok"] * len(logs)
    _outputs_valid(out, logs, root)


def test_a_crashing_worker_fails_its_log_only(tmp_path: Path) -> None:
    from batch_support import crashing_log, fake_analyze, fake_log

    root = tmp_path / "logs"
    for name in ("a", "c", "e", "f"):
        fake_log(root / f"{name}.csv")
    crashing_log(root / "b.csv")
    crashing_log(root / "d.csv")
    result = execute([root], tmp_path / "out", Options(), jobs=2, show_progress=False, analyze=fake_analyze)
    status = {Path(r["log"]).stem: (r["status"], r["error"]) for r in result.rows}
    assert {k: v[0] for k, v in status.items()} == {
        "a": "ok", "b": "failed", "c": "ok", "d": "failed", "e": "ok", "f": "ok"
    }  # fmt: skip
    assert "died" in status["b"][1]
    assert "died" in status["d"][1]


def test_a_pool_that_breaks_as_a_task_is_submitted_is_replaced(tmp_path: Path, monkeypatch) -> None:
    # A worker that dies between two waits can leave the pool closing its pipes: its next submit
    # raises OSError ("handle is closed") rather than BrokenProcessPool. The batch must go on.
    from batch_support import fake_analyze, fake_log

    from vsfs_cli.batch import pool

    made: list[object] = []
    real = pool._executor

    class ClosingPool:
        def __init__(self, jobs: int) -> None:
            self.inner = real(jobs)
            self.closing = not made  # the first pool is the broken one
            made.append(self)

        def submit(self, *args, **kwargs):
            if self.closing:
                raise OSError("handle is closed")
            return self.inner.submit(*args, **kwargs)

        def shutdown(self, **kwargs) -> None:
            self.inner.shutdown(**kwargs)

    monkeypatch.setattr(pool, "_executor", ClosingPool)
    root = tmp_path / "logs"
    for name in ("a", "b", "c"):
        fake_log(root / f"{name}.csv", slips=1)
    result = execute([root], tmp_path / "out", Options(), jobs=2, show_progress=False, analyze=fake_analyze)
    assert [row["status"] for row in result.rows] == ["ok", "ok", "ok"]
    assert len(made) == 2


def test_the_pools_socket_folder_is_not_in_pytests_basetemp(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The batch pool's forkserver keeps its socket in multiprocessing's temp folder until this process
    exits; under pytest's basetemp (unlocked when the session ends) another session's clean-up could
    remove it first, and multiprocessing's finaliser then printed a FileNotFoundError (tests/conftest.py)."""
    import multiprocessing.util

    folder = Path(multiprocessing.util.get_temp_dir())
    assert folder.is_dir()
    assert not folder.is_relative_to(tmp_path_factory.getbasetemp())
