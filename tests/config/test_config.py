from __future__ import annotations

from pathlib import Path

import pytest

from vsfs_cli.config.loading import Config, as_dict, find_config, load_config, parse_config
from vsfs_cli.config.options import Options
from vsfs_cli.errors import ConfigError
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams

FULL = """
[robot]
mass = 42.5
com_height = 0.8
c_ymax = 0.09

[channels]
imu = "/imu/data"
left = "/ft/left"
right = "/ft/right"
zmp = "/zmp"
time_source = "log"
max_gap = 0.05

[channels.columns]
left_fx = "lf_x"
time_s = "t"

[filter]
q = 1e-9
r = 2e-4
tau1 = 2.0
tau2 = 0.1
bias_lock = false
walking_line_window = 4

[detect]
slip_threshold = 20
slip_release = 8
min_slip_duration = 0.03
split = "alpha"
contact_on = 40
contact_off = 20
contact_debounce = 0.01
"""


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_full_file_loads(tmp_path: Path) -> None:
    cfg = load_config(write(tmp_path / "vsfs.toml", FULL))
    assert cfg.robot.mass == 42.5
    assert cfg.robot.com_height == 0.8
    assert cfg.robot.c_ymax == 0.09
    assert cfg.channels == ChannelParams(
        imu="/imu/data", left="/ft/left", right="/ft/right", zmp="/zmp", time_source="log",
        columns=(("left_fx", "lf_x"), ("time_s", "t")), max_gap=0.05,
    )  # fmt: skip
    assert cfg.filter == FilterParams(
        q=1e-9, r=2e-4, tau1=2.0, tau2=0.1, bias_lock=False, walking_line_window=4.0
    )
    assert cfg.detect == DetectParams(
        slip_threshold=20.0, slip_release=8.0, min_slip_duration=0.03, split="alpha",
        contact_on=40.0, contact_off=20.0, contact_debounce=0.01,
    )  # fmt: skip
    assert isinstance(cfg.filter.walking_line_window, float)
    assert as_dict(cfg)["channels"]["columns"] == {"left_fx": "lf_x", "time_s": "t"}


def test_defaults_without_file() -> None:
    cfg = load_config(None)
    assert cfg == Config()
    assert cfg.robot.mass is None
    assert cfg.detect.split == "fz"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[robots]\nmass = 1\n", r"unknown section \[robots\] \(did you mean 'robot'\?\)"),
        ("[filter]\ntua1 = 1\n", r"unknown key 'tua1' in \[filter\] \(did you mean 'tau1'\?\)"),
        ("[robot]\nmass = -3\n", r"\[robot\] mass = -3: must be greater than 0"),
        ('[robot]\nmass = "heavy"\n', r"\[robot\] mass = 'heavy': must be a number"),
        ("[robot]\nmass = true\n", r"\[robot\] mass = true: must be a number"),
        ("[filter]\ntau1 = 0.05\ntau2 = 0.05\n", r"tau1 = 0.05 must be greater than tau2 = 0.05"),
        ("[filter]\ntau1 = 0.01\n", r"tau1 = 0.01 must be greater than tau2 = 0.05"),
        ("[filter]\nbias_lock = 1\n", r"\[filter\] bias_lock = 1: must be true or false"),
        ('[detect]\nsplit = "beta"\n', r"\[detect\] split = 'beta': must be one of 'alpha', 'fz'"),
        ("[detect]\nslip_threshold = 10\nslip_release = 12\n", r"slip_release = 12 must not exceed"),
        ("[detect]\ncontact_on = 10\ncontact_off = 12\n", r"contact_off = 12 must not exceed"),
        ("[detect]\nmin_slip_duration = -1\n", r"min_slip_duration = -1: must be 0 or greater"),
        ('[channels]\ntime_source = "wall"\n', r"time_source = 'wall': must be one of 'header', 'log'"),
        ("[channels]\nimu = 3\n", r"\[channels\] imu = 3: must be a topic name or a table"),
        (
            '[channels]\nleft = { topic = "/a", forse = "x" }\n',
            r"left.forse: unknown key \(did you mean 'force'\?\)",
        ),
        ('[channels]\nleft = { topic = "/a", force = "x..y" }\n', r"left.force = 'x..y': bad step"),
        ('[channels]\nleft = { force = "a.b" }\n', r"\[channels\] left: field paths need the topic too"),
        (
            '[channels.columns]\nleft_fxx = "a"\n',
            r"columns.left_fxx: unknown column \(did you mean 'left_fx'\?\)",
        ),
        ("robot = 3\n", r"robot must be a table"),
        ("[robot\nmass = 1\n", r"invalid TOML"),
    ],
)
def test_bad_files_name_file_and_key(tmp_path: Path, text: str, expected: str) -> None:
    path = write(tmp_path / "vsfs.toml", text)
    with pytest.raises(ConfigError, match=expected) as info:
        load_config(path)
    assert str(path) in str(info.value)
    assert "\n" not in str(info.value)


def test_unknown_key_lists_known_keys() -> None:
    with pytest.raises(ConfigError, match="known keys: mass, com_height, c_ymax"):
        parse_config({"robot": {"weight": 3}}, Path("x.toml"))


def test_missing_explicit_config_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found; check the --config path"):
        find_config(tmp_path / "log.mcap", tmp_path / "nope.toml")


def test_discovery_next_to_log_before_cwd(tmp_path: Path) -> None:
    log = write(tmp_path / "logs" / "walk.mcap", "")
    cwd = tmp_path / "cwd"
    cwd_cfg = write(cwd / "vsfs.toml", "")
    assert find_config(log, cwd=cwd) == cwd_cfg
    beside = write(tmp_path / "logs" / "vsfs.toml", "")
    assert find_config(log, cwd=cwd) == beside
    explicit = write(tmp_path / "other.toml", "")
    assert find_config(log, explicit, cwd=cwd) == explicit
    assert find_config(log, cwd=tmp_path / "empty") == beside


def test_discovery_for_bag_directory(tmp_path: Path) -> None:
    bag = tmp_path / "runs" / "rosbag2_x"
    bag.mkdir(parents=True)
    empty = tmp_path / "empty"
    assert find_config(bag, cwd=empty) is None
    parent = write(tmp_path / "runs" / "vsfs.toml", "")
    assert find_config(bag, cwd=empty) == parent
    inside = write(bag / "vsfs.toml", "")
    assert find_config(bag, cwd=empty) == inside


def test_precedence_flags_over_file_over_metadata(tmp_path: Path) -> None:
    cfg = load_config(write(tmp_path / "vsfs.toml", "[robot]\nmass = 40\n[detect]\nslip_threshold = 25\n"))
    meta = {"mass": "30", "com_height": "0.7"}
    robot = cfg.robot_params(meta)
    assert (robot.mass, robot.com_height) == (40.0, 0.7)  # file beats metadata; metadata fills the gap
    flagged = cfg.with_options(Options(mass=50.0, com_height=0.9, split="alpha", imu="/i"))
    robot = flagged.robot_params(meta)
    assert (robot.mass, robot.com_height) == (50.0, 0.9)
    assert flagged.detect.slip_threshold == 25.0
    assert flagged.detect.split == "alpha"
    assert flagged.channels.imu == "/i"
    again = flagged.with_options(Options(slip_threshold=30.0))
    assert again.detect.slip_threshold == 30.0
    assert Config().robot_params(meta).mass == 30.0  # metadata beats nothing
    assert Config().detect == DetectParams()  # defaults


def test_missing_mass_is_config_error() -> None:
    with pytest.raises(ConfigError, match=r"mass unknown for walk.mcap: pass --mass.*\[robot\] mass") as info:
        Config().robot_params({"com_height": "0.8"}, log="walk.mcap")
    assert info.value.exit_code == 2
    with pytest.raises(ConfigError, match="--mass / --com-height"):
        Config().robot_params({})


def test_bad_metadata_value(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="metadata mass = 'abc': must be a number; pass --mass"):
        Config().robot_params({"mass": "abc", "com_height": "1"}, log="w.mcap")


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"mass": -1.0}, r"--mass -1.0: must be greater than 0"),
        ({"com_height": 0.0}, r"--com-height 0.0: must be greater than 0"),
        ({"split": "beta"}, r"--split 'beta': choose one of alpha, fz"),
        ({"time_source": "now"}, r"--time-source 'now': choose one of header, log"),
        ({"min_slip_duration": -0.1}, r"--min-slip-duration -0.1: must be 0 or greater"),
    ],
)
def test_bad_flags(overrides: dict[str, object], expected: str) -> None:
    with pytest.raises(ConfigError, match=expected):
        Config().with_options(Options(**overrides))  # type: ignore[arg-type]


def test_threshold_flag_below_file_release(tmp_path: Path) -> None:
    cfg = load_config(write(tmp_path / "vsfs.toml", "[detect]\nslip_release = 10\n"))
    with pytest.raises(ConfigError, match=r"slip_release = 10 must not exceed slip_threshold = 5"):
        cfg.with_options(Options(slip_threshold=5.0))


def test_analyze_finds_the_nearest_vsfs_toml_up_the_tree_as_batch_does(tmp_path, monkeypatch) -> None:
    """Issue 14, item 5: one discovery rule for every command."""
    from vsfs_cli.api import analyze_log
    from vsfs_cli.config.options import Options

    sample = Path(__file__).resolve().parents[2] / "sample_logs" / "slow_gait_slips.csv"
    log = tmp_path / "tree" / "robot_a" / "day1" / "log.csv"
    log.parent.mkdir(parents=True)
    log.write_bytes(sample.read_bytes())
    (tmp_path / "tree" / ".git").mkdir()  # the search stops at a repository's top
    toml = tmp_path / "tree" / "robot_a" / "vsfs.toml"
    toml.write_text("[robot]\nmass = 114.0\ncom_height = 0.8\n")
    monkeypatch.chdir(tmp_path)
    result = analyze_log(log, Options(out_dir=tmp_path / "out", formats=("csv",)))
    assert result.robot.mass == 114.0
    assert result.config.source == toml
    assert find_config(log) == toml  # the rule batch uses for each log
