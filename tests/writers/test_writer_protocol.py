"""The writer registry and the `Writer` Protocol: mypy checks the format modules against it through
the TYPE_CHECKING table in writers/__init__.py; these tests keep that table in step with `FORMATS`
and check at run time what mypy cannot (the modules load by name)."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import vsfs_cli.writers as writers
from vsfs_cli.writers import FORMATS, recording_writer, writer_module


def _checked_table() -> dict[str, str]:
    """`_CHECKED` of writers/__init__.py (it exists only for mypy): format name -> module path."""
    tree = ast.parse(Path(writers.__file__).read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", None) == "_CHECKED":
            assert isinstance(node.value, ast.Dict)
            return {
                ast.literal_eval(k): f"vsfs_cli.writers.{v.id}"
                for k, v in zip(node.value.keys, node.value.values, strict=True)
            }
    raise AssertionError("writers/__init__.py has no _CHECKED table")


def test_mypy_table_names_every_format_module() -> None:
    assert _checked_table() == FORMATS


def test_every_format_module_has_the_writer_members() -> None:
    for name, module_path in FORMATS.items():
        module = writer_module(name)
        assert module.__name__ == module_path
        assert isinstance(module.OUTPUTS, tuple), name
        assert module.OUTPUTS, name
        assert all(isinstance(s, str) and s.startswith(".") for s in module.OUTPUTS), name
        assert list(inspect.signature(module.write).parameters) == ["job"], name


def test_recording_writer_is_the_rrd_module() -> None:
    rec = recording_writer()
    assert rec is writer_module("rrd")
    assert list(inspect.signature(rec.log_into).parameters) == ["job", "recording"]
