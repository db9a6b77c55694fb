"""Where the project's files are: built FMUs, scenarios, results."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
RESULTS = ROOT / "results"

#: The FMUs this project builds (scripts/build_fmus.sh), by short name.
FMU_NAMES = {"plant": "space_robot_plant"}
FMU_NAMES["rac"] = "rac_controller"  # eq. (25), individual resolved acceleration control
FMU_NAMES["torque_optimal"] = "torque_optimal_controller"  # eqs. (26)-(32), parameter `phase`


def build_dir() -> Path:
    """The CMake build tree (``$DUALARM_BUILD_DIR`` or ``build/cmake``)."""
    return Path(os.environ.get("DUALARM_BUILD_DIR", ROOT / "build" / "cmake"))


def fmu_dir() -> Path:
    """The folder with the packaged FMUs (``$DUALARM_FMU_DIR`` or ``build/fmus``)."""
    return Path(os.environ.get("DUALARM_FMU_DIR", ROOT / "build" / "fmus"))


def fmu_path(name: str) -> Path:
    """Path of a built FMU given its short name (``plant``) or model identifier."""
    ident = FMU_NAMES.get(name, name)
    path = fmu_dir() / f"{ident}.fmu"
    if not path.exists():
        raise FileNotFoundError(
            f"{path} does not exist: build the FMUs first (bash scripts/build_fmus.sh)"
        )
    return path


def file_version(path: str | Path) -> tuple[str, int, int]:
    """A file's path, size and modification time (ns): what a cache of something read from
    the file is keyed by, so that a changed file is read again."""
    st = Path(path).stat()
    return str(path), st.st_size, st.st_mtime_ns
