"""Safety: no allocation on a chunk's word, no output over an input, no path out of --out, no code
run from a log (nothing unpickled, evaluated or loaded unsafely anywhere in the package)."""

from __future__ import annotations

import ast
import dataclasses
import os
import shutil
import struct
from pathlib import Path

import make_corpus as mc
import pytest
from typer.testing import CliRunner

import vsfs_cli
from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options
from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers import read_log
from vsfs_cli.readers.mcap_reader import MAX_CHUNK_BYTES, check_chunk_sizes
from vsfs_cli.writers import output_stem, safe_name

runner = CliRunner()
PACKAGE = Path(vsfs_cli.__file__).parent
ROBOT = {"mass": 114.0, "com_height": 0.8}


def _copy(src: Path, dst: Path) -> Path:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)
    return dst


# --- chunk sizes ------------------------------------------------------------------------------------


@pytest.mark.parametrize("claimed", [MAX_CHUNK_BYTES + 1, 1 << 50, (1 << 64) - 1])
def test_absurd_chunk_size_is_refused_before_decompressing(
    corpus_base, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, claimed: int
) -> None:
    data = bytearray(corpus_base.mcap.read_bytes())
    off, _ = mc.chunks(bytes(data))[0]
    struct.pack_into("<Q", data, off + 9 + 16, claimed)
    path = tmp_path / "hostile.mcap"
    path.write_bytes(bytes(data))

    import zstandard

    def no_decompress(*args: object, **kw: object) -> bytes:
        raise AssertionError("decompressed a chunk with an absurd size")

    monkeypatch.setattr(zstandard, "decompress", no_decompress)
    with pytest.raises(InputError, match=r"claims \d+ bytes uncompressed .* refuses to decompress"):
        read_log(path, ChannelParams())


def test_sane_chunks_pass_the_size_check(corpus_base) -> None:
    with corpus_base.mcap.open("rb") as f:
        check_chunk_sizes(f, corpus_base.mcap)
        assert f.tell() == 0


def test_a_zstd_frame_claiming_a_huge_size_is_refused(corpus_base, tmp_path: Path) -> None:
    """The chunk header is honest but the zstd frame inside declares 1 TiB of content."""
    import zstandard

    data = bytearray(corpus_base.mcap.read_bytes())
    off, _ = mc.chunks(bytes(data))[0]
    frame_at = off + 9 + 32 + 4 + 8  # "zstd" is 4 bytes
    frame = zstandard.ZstdCompressor().compress(b"\0" * 1000)
    fake = bytes(frame[:4]) + bytes([0xC0]) + struct.pack("<Q", 1 << 40)  # FCS 8 bytes, windowed
    data[frame_at : frame_at + len(fake) + 1] = fake + b"\0"
    path = tmp_path / "frame.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="zstd frame"):
        read_log(path, ChannelParams())


# --- outputs never replace an input ---------------------------------------------------------------------


def test_a_symlinked_log_whose_target_is_an_output_is_refused(corpus_base, tmp_path: Path) -> None:
    out = tmp_path / "out"
    target = _copy(corpus_base.csv, out / "walk.slip.csv")  # the real data, where an output would go
    link_dir = tmp_path / "logs"
    link_dir.mkdir()
    (link_dir / "walk.csv").symlink_to(target)
    before = target.read_bytes()
    with pytest.raises(ConfigError, match="would overwrite the input log"):
        analyze_log(link_dir / "walk.csv", Options(out_dir=out, **ROBOT))
    assert target.read_bytes() == before


def test_a_hard_linked_log_at_an_output_name_is_refused(corpus_base, tmp_path: Path) -> None:
    log = _copy(corpus_base.csv, tmp_path / "logs" / "walk.csv")
    out = tmp_path / "out"
    out.mkdir()
    os.link(log, out / "walk.events.csv")
    with pytest.raises(ConfigError, match="would overwrite the input log"):
        analyze_log(log, Options(out_dir=out, **ROBOT))


def test_out_is_the_log_dir_with_a_csv_log_named_like_an_output(corpus_base, tmp_path: Path) -> None:
    """walk.mcap and a CSV log walk.slip.csv side by side: `--out .` would destroy the CSV log."""
    logs = tmp_path / "logs"
    mcap = _copy(corpus_base.mcap, logs / "walk.mcap")
    csv_log = _copy(corpus_base.csv, logs / "walk.slip.csv")
    before = csv_log.read_bytes()
    result = runner.invoke(app_(), ["analyze", str(mcap), "--out", str(logs), "--mass", "114",
                                    "--com-height", "0.8"])  # fmt: skip
    assert result.exit_code == 2, result.stderr
    assert "walk.slip.csv, which is a log, not a vsfs output" in result.stderr
    assert csv_log.read_bytes() == before
    assert sorted(p.name for p in logs.iterdir()) == ["walk.mcap", "walk.slip.csv"]
    # the CSV log itself can be analysed into its own directory: its outputs are walk.slip.slip.csv ...
    result = runner.invoke(app_(), ["analyze", str(csv_log), "--out", str(logs), "--mass", "114",
                                    "--com-height", "0.8"])  # fmt: skip
    assert result.exit_code == 0, result.stderr
    assert csv_log.read_bytes() == before
    assert (logs / "walk.slip.slip.csv").is_file()


def test_an_mcap_log_named_like_the_mcap_output_is_kept(corpus_base, tmp_path: Path) -> None:
    """walk.csv and an MCAP log walk.slip.mcap (written by the simulator, not by vsfs analyze)."""
    logs = tmp_path / "logs"
    csv_log = _copy(corpus_base.csv, logs / "walk.csv")
    mcap_log = _copy(corpus_base.mcap, logs / "walk.slip.mcap")
    with pytest.raises(ConfigError, match=r"walk.slip.mcap, which is a log"):
        analyze_log(csv_log, Options(out_dir=logs, formats=("csv", "mcap"), **ROBOT))
    assert mcap_log.read_bytes() == corpus_base.mcap.read_bytes()
    # its own earlier .slip.mcap is replaced without complaint
    out = tmp_path / "out"
    for _ in range(2):
        analyze_log(csv_log, Options(out_dir=out, formats=("csv", "mcap"), **ROBOT))


def test_rerunning_replaces_own_outputs(corpus_base, tmp_path: Path) -> None:
    log = _copy(corpus_base.csv, tmp_path / "walk.csv")
    for _ in range(2):
        result = analyze_log(log, Options(out_dir=tmp_path, **ROBOT))
    names = [p.name for p in result.outputs]
    assert names[-1] == "walk.summary.json"
    assert {"walk.slip.csv", "walk.events.csv"} <= set(names)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*names, "walk.csv", "walk.vsfs-run.json"])


def app_() -> object:
    from vsfs_cli.cli.app import app

    return app


# --- names ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("walk", "walk"),
        ("walk 2024-05-01", "walk 2024-05-01"),
        ("..", "log"),
        ("...", "log"),
        (".hidden", "hidden"),
        ("../../etc/passwd", "_.._etc_passwd"),
        ("a/b\\c", "a_b_c"),
        ("new\nline\x00nul", "new_line_nul"),
        ('win<>:"|?*', "win_"),
        ("", "log"),
        ("é" * 300, "é" * 100),
    ],
)
def test_safe_name(name: str, expected: str) -> None:
    got = safe_name(name)
    assert got == expected
    assert "/" not in got
    assert got not in ("", ".", "..")
    assert len(got.encode()) <= 200


def test_output_stem_of_dot_and_dotdot(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    work = tmp_path / "bags" / "run1"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    assert output_stem(Path(".")) == "run1"
    assert output_stem(Path("..")) == "bags"


@pytest.mark.parametrize("name", ["..odd;$(rm -rf).csv", "-dash .csv", "new\nline.csv", "ü ñ 漢字.csv",
                                  "x" * 240 + ".csv"])  # fmt: skip
def test_odd_log_names_write_only_inside_out(corpus_base, tmp_path: Path, name: str) -> None:
    logs = tmp_path / "logs"
    log = _copy(corpus_base.csv, logs / name)
    out = tmp_path / "deep" / "out"
    result = analyze_log(log, Options(out_dir=out, **ROBOT))
    for path in result.outputs:
        assert path.parent == out
        assert path.is_file()
        assert not path.name.startswith(".")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["deep", "logs"]
    assert sorted(p.name for p in logs.iterdir()) == [name]


def test_topic_names_with_path_parts_stay_inside_out(corpus_base, tmp_path: Path) -> None:
    sim = corpus_base.sim()
    topics = {
        "imu": "../../imu",
        "left": "/../left/../../x",
        "right": "right\\..\\..",
        "zmp": "/zmp/../../..",
    }
    renamed = {r: dataclasses.replace(ch, topic=topics[r]) for r, ch in sim.channels.items()}
    (tmp_path / "logs").mkdir()
    log = mc.write_mcap(dataclasses.replace(sim, channels=renamed), tmp_path / "logs" / "t.mcap")
    out = tmp_path / "out"
    overrides = {"mass": 114.0, "com_height": 0.8, **topics}
    result = analyze_log(log, Options(out_dir=out, **overrides))
    assert {p.parent for p in result.outputs} == {out}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["logs", "out"]


# --- nothing from a log is ever executed ------------------------------------------------------------

_BANNED_MODULES = {"pickle", "cPickle", "dill", "cloudpickle", "marshal", "shelve", "joblib"}
_BANNED_CALLS = {"eval", "exec", "compile", "__import__", "input"}
_BANNED_ATTRS = {
    ("yaml", "load"), ("yaml", "unsafe_load"), ("yaml", "full_load"), ("yaml", "load_all"),
    ("pd", "read_pickle"), ("pandas", "read_pickle"), ("os", "system"), ("os", "popen"),
    ("torch", "load"),
}  # fmt: skip


def _findings(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        where = f"{path.relative_to(PACKAGE.parent)}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] + ([node.module] if isinstance(node, ast.ImportFrom) and
                                                     node.module else [])  # fmt: skip
            bad = [n for n in names if n.split(".")[0] in _BANNED_MODULES]
            if bad:
                found.append(f"{where}: imports {bad}")
        elif isinstance(node, ast.Call):
            f = node.func
            if isinstance(f, ast.Name) and f.id in _BANNED_CALLS:
                found.append(f"{where}: calls {f.id}()")
            if (
                isinstance(f, ast.Attribute)
                and isinstance(f.value, ast.Name)
                and (f.value.id, f.attr) in _BANNED_ATTRS
            ):
                found.append(f"{where}: calls {f.value.id}.{f.attr}()")
            for kw in node.keywords:
                if kw.arg in ("allow_pickle", "shell") and not (
                    isinstance(kw.value, ast.Constant) and kw.value.value is False
                ):
                    found.append(f"{where}: {kw.arg}=...")
    return found


def test_the_package_never_unpickles_evaluates_or_loads_unsafely() -> None:
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 20
    findings = [f for path in files for f in _findings(path)]
    assert findings == []


def test_the_checker_catches_what_it_bans(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("test_safety.PACKAGE", tmp_path / "pkg")
    probe = tmp_path / "pkg" / "probe.py"
    probe.parent.mkdir()
    src = "import pickle\nimport yaml\nyaml.load(x)\neval('1')\nnp.load(p, allow_pickle=True)\n"
    probe.write_text(src)
    assert len(_findings(probe)) == 4
