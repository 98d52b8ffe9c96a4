"""Results never mix: a URDF file given to a run (--urdf, [channels] urdf) enters its configuration
hash by its content, not only its path, so an edited URDF makes earlier outputs stale."""

from __future__ import annotations

from pathlib import Path

from vsfs_cli.config.loading import Config, load_config
from vsfs_cli.engine.configure import config_fingerprint
from vsfs_cli.model.params import ChannelParams

URDF = '<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="fixed">' \
       '<parent link="a"/><child link="b"/><origin xyz="0 0 {z}"/></joint></robot>'  # fmt: skip


def _hash(config: Config) -> str:
    return config_fingerprint(config, "zstd", False)


def test_the_urdf_s_content_enters_the_hash(tmp_path: Path) -> None:
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(URDF.format(z=-0.35))
    config = Config(channels=ChannelParams(urdf=str(urdf)))
    before = _hash(config)
    assert _hash(config) == before  # the same file, the same hash
    urdf.write_text(URDF.format(z=-0.37))  # the same path, a longer shank
    assert _hash(config) != before
    urdf.write_text(URDF.format(z=-0.35))
    assert _hash(config) == before
    assert _hash(Config()) != before  # no URDF at all is another configuration still


def test_the_config_file_s_urdf_counts_by_content_too(tmp_path: Path) -> None:
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(URDF.format(z=-0.35))
    toml = tmp_path / "vsfs.toml"
    toml.write_text('[channels]\nurdf = "robot.urdf"\n')
    before = _hash(load_config(toml))
    urdf.write_text(URDF.format(z=-0.30))
    assert _hash(load_config(toml)) != before


def test_a_missing_urdf_file_still_hashes(tmp_path: Path) -> None:
    """An unreadable URDF is the read stage's error to report (one line, exit 2), not the hash's."""
    config = Config(channels=ChannelParams(urdf=str(tmp_path / "none.urdf")))
    assert _hash(config) == _hash(config)
