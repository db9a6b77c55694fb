"""The benchmarks still run against today's API (they print figures and assert none; a
benchmark that no longer runs would go unnoticed until the next profile)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

from cosim.paths import ROOT


@pytest.fixture(scope="module")
def bench_all():  # noqa: ANN201 - the module
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        yield importlib.import_module("bench_all")
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))


def test_stages_and_writing_tail_run(bench_all, tmp_path: Path) -> None:  # noqa: ANN001
    clock = bench_all.stages(tmp_path)
    assert {"imports", "CSVs", "run figures", "viewers", "paper figures"} <= set(clock.wall)
    assert all(v > 0 for v in clock.wall.values())
    tail = bench_all.writing_tail(tmp_path)
    assert all(v > 0 for v in tail.values())
    assert (tmp_path / "tail" / "REPORT.md").is_file()
