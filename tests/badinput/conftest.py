"""The bad-input corpus, built once per session into a temporary directory (see make_corpus.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import make_corpus


@pytest.fixture(scope="session")
def corpus_base(tmp_path_factory: pytest.TempPathFactory) -> make_corpus.Base:
    """The healthy MCAP and CSV every case is derived from."""
    return make_corpus.make_base(tmp_path_factory.mktemp("corpus_base"))


@pytest.fixture(scope="session")
def corpus(tmp_path_factory: pytest.TempPathFactory, corpus_base: make_corpus.Base) -> dict[str, Path]:
    """case name -> the log to analyse (each in its own directory with its vsfs.toml)."""
    root = tmp_path_factory.mktemp("corpus")
    return {case.name: make_corpus.build_case(case, root, corpus_base) for case in make_corpus.CASES}
