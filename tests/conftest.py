"""Shared fixtures and helpers: the built FMUs (scripts/build_fmus.sh builds them) and scenario
files written for a test (the paper scenario plus runs of its own)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pytest

from cosim import tables
from cosim.paths import SCENARIOS, fmu_dir

PAPER = SCENARIOS / "paper_scenario.toml"


class ScenarioWriter(Protocol):
    def __call__(self, text: str, name: str = "s.toml") -> Path: ...


def _fmu(ident: str) -> Path:
    path = fmu_dir() / f"{ident}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `bash scripts/build_fmus.sh` first", pytrace=False)
    return path


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    return _fmu("space_robot_plant")


@pytest.fixture(scope="session")
def write_scenario(tmp_path_factory: pytest.TempPathFactory) -> ScenarioWriter:
    """A function (text, file name) that writes a scenario into a new folder beside a copy of
    the reference robot and returns the file."""

    def write(text: str, name: str = "s.toml") -> Path:
        d = tmp_path_factory.mktemp("scn")
        shutil.copy(SCENARIOS / "dual_arm_space_robot.urdf", d)
        f = d / name
        f.write_text(text)
        return f

    return write


def _toml(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    return repr(value)


def runs_toml(name: str, *phases: dict[str, Any], description: str | None = None) -> str:
    """A ``[runs.NAME]`` section with these phases (one ``key = value`` line per item)."""
    lines = ["", f"[runs.{name}]"]
    if description is not None:
        lines.append(f"description = {_toml(description)}")
    for ph in phases:
        lines.append(f"[[runs.{name}.phases]]")
        lines += [f"{k} = {_toml(v)}" for k, v in ph.items()]
    return "\n".join(lines) + "\n"


def short_coordinated_run(name: str, reach: float, phase2: float) -> str:
    """A shortened coordinated run: eq. (25) reach for ``reach`` s, the grasp, then phase II
    for ``phase2`` s."""
    return runs_toml(
        name,
        {"name": "reach", "controller": "rac_controller", "duration": reach,
         "events_at_end": ["grasp"]},
        {"name": "phase2", "controller": "torque_optimal_controller", "duration": phase2,
         "parameters": {"phase": 2}},
        description="a shortened coordinated run: eq. (25) reach, grasp, phase II")



def counting(made: list[tuple[int, int]]) -> Callable[..., np.ndarray]:
    """cosim.tables.file_array (a table kept on disk), noting the shape of each array it makes:
    ``monkeypatch.setattr(tables, "file_array", counting(made))``."""
    real = tables.file_array

    def make(folder: Path, shape: tuple[int, int], dtype: np.dtype, what: str) -> np.ndarray:
        made.append(shape)
        return real(folder, shape, dtype, what)

    return make
