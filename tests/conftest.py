"""Shared fixtures: the built FMUs (scripts/build_fmus.sh builds them)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.paths import fmu_dir


def _fmu(ident: str) -> Path:
    path = fmu_dir() / f"{ident}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `bash scripts/build_fmus.sh` first", pytrace=False)
    return path


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    return _fmu("space_robot_plant")
