import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from batch_support import ANALYZE, broken_log, good_log

from vsfs_cli.batch.check import format_github, format_text, load_rules, parse_rules, run_check
from vsfs_cli.batch.junit import junit_xml, write_junit
from vsfs_cli.config.options import Options
from vsfs_cli.errors import ConfigError


def rules_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "rules.toml"
    path.write_text(text)
    return path


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    root = tmp_path / "logs"
    good_log(root / "clean.csv")
    good_log(root / "slippy.csv", slips=True)
    broken_log(root / "bad.csv")
    return root


def check(tree: Path, tmp_path: Path, text: str):
    rules = rules_file(tmp_path, text)
    return run_check([tree], rules, tmp_path / "out", Options(), jobs=2, show_progress=False, analyze=ANALYZE)


def test_rule_breaks_and_unreadable_logs_exit_1_and_go_to_junit(tree: Path, tmp_path: Path) -> None:
    report = check(tree, tmp_path, "[rules]\nmax_slip_events = 0\nmin_duration_s = 1.0\n")
    assert report.exit_code == 1
    by_name = {Path(v.log).name: v for v in report.verdicts}
    assert by_name["clean.csv"].passed
    assert by_name["bad.csv"].error
    (broke,) = by_name["slippy.csv"].violations
    assert broke.rule == "max_slip_events"
    assert "> 0 allowed (over by" in broke.message

    junit = tmp_path / "junit.xml"
    write_junit(junit, report.verdicts)
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("3", "1", "1")
    cases = {Path(c.get("name", "")).name: c for c in suite.iter("testcase")}
    failure = cases["slippy.csv"].find("failure")
    assert failure is not None
    assert "max_slip_events" in failure.get("message", "")
    assert cases["bad.csv"].find("error") is not None
    assert not list(cases["clean.csv"])


def test_all_rules_pass_exit_0_and_reuse_results(tree: Path, tmp_path: Path) -> None:
    broken = tree / "bad.csv"
    broken.unlink()
    first = check(tree, tmp_path, "[rules]\nmax_slip_events = 1000\nmax_peak_slip_n = 1e6\n")
    assert first.exit_code == 0
    second = check(tree, tmp_path, "[rules]\nmax_slip_events = 1000\n")
    assert second.batch.skipped == 2


def test_every_rule_can_fail_and_says_by_how_much(tree: Path, tmp_path: Path) -> None:
    report = check(tree, tmp_path, (
        "[rules]\nmax_slip_events = 0\nmax_slip_events_per_minute = 0.0\nmax_peak_slip_n = 0.0\n"
        "max_slip_time_fraction = 0.0\nmin_duration_s = 1e6\nrequired_channels = ['imu', 'no_such_topic']\n"
    ))  # fmt: skip
    (slippy,) = [v for v in report.verdicts if v.log.endswith("slippy.csv")]
    assert {x.rule for x in slippy.violations} == {
        "max_slip_events", "max_slip_events_per_minute", "max_peak_slip_n", "max_slip_time_fraction",
        "min_duration_s", "required_channels",
    }  # fmt: skip
    assert all(("by" in x.message) or ("missing" in x.message) for x in slippy.violations)
    text = "\n".join(format_text(report.verdicts))
    assert "FAIL" in text
    assert "ERROR" in text
    gh = format_github(report.verdicts)
    assert any(
        line.startswith(f"::error file={tree}/slippy.csv,title=vsfs check%3A max_slip_events::")
        for line in gh
    )


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[rules]\nmax_slips = 1\n", "max_slips"),
        ("[rules]\nmax_slip_events = -1\n", "max_slip_events"),
        ("[rules]\nmax_slip_events = 1.5\n", "max_slip_events"),
        ("[rules]\nmax_peak_slip_n = 'high'\n", "max_peak_slip_n"),
        ("[rules]\nmax_slip_time_fraction = 2\n", "max_slip_time_fraction"),
        ("[rules]\nmin_duration_s = true\n", "min_duration_s"),
        ("[rules]\nrequired_channels = 'imu'\n", "required_channels"),
        ("[rule]\nmax_slip_events = 1\n", "rule"),
        ("max_slip_events = 1\n", "max_slip_events"),
        ("[rules\n", "TOML"),
    ],
)
def test_bad_rules_name_the_key(tmp_path: Path, text: str, key: str) -> None:
    with pytest.raises(ConfigError, match=key) as err:
        load_rules(rules_file(tmp_path, text))
    assert err.value.exit_code == 2
    assert "\n" not in str(err.value)


def test_empty_rules_table_checks_only_that_logs_analyse() -> None:
    assert parse_rules({}) == parse_rules({"required_channels": []})


def test_junit_is_well_formed_with_awkward_names() -> None:
    from vsfs_cli.batch.check import LogVerdict, Violation

    verdicts = [LogVerdict('a "&<b>.mcap', "", (Violation("max_slip_events", "3 > 1 <over>"),), 1.0)]
    root = ET.fromstring(junit_xml(verdicts))
    assert root.find("testsuite/testcase").get("name") == 'a "&<b>.mcap'
