"""JUnit XML for `vsfs check --junit FILE`: one testcase per log.

A broken rule is a <failure> (type = the rule, message = what was measured and by how much it was
missed); a log that cannot be analysed is an <error>. CI systems (GitHub, GitLab, Jenkins) show these.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from vsfs_cli.batch.check import LogVerdict
from vsfs_cli.writers.stamp import write_text_atomic

SUITE = "vsfs check"


def junit_xml(verdicts: list[LogVerdict]) -> str:
    failures = sum(1 for v in verdicts if v.violations)
    errors = sum(1 for v in verdicts if v.error)
    suites = ET.Element(
        "testsuites", name=SUITE, tests=str(len(verdicts)), failures=str(failures), errors=str(errors)
    )
    suite = ET.SubElement(
        suites,
        "testsuite",
        name=SUITE,
        tests=str(len(verdicts)),
        failures=str(failures),
        errors=str(errors),
        skipped="0",
    )
    for v in verdicts:
        case = ET.SubElement(suite, "testcase", classname="vsfs.check", name=v.log, file=v.log)
        if v.error:
            err = ET.SubElement(case, "error", type="analysis", message=v.error)
            err.text = v.error
        elif v.violations:
            rules = ", ".join(x.rule for x in v.violations)
            message = "; ".join(f"{x.rule}: {x.message}" for x in v.violations)
            fail = ET.SubElement(case, "failure", type=rules, message=message)
            fail.text = "\n".join(f"{x.rule}: {x.message}" for x in v.violations)
    ET.indent(suites)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(suites, encoding="unicode") + "\n"


def write_junit(path: Path, verdicts: list[LogVerdict]) -> None:
    write_text_atomic(path, junit_xml(verdicts))
