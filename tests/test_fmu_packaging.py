"""Every built FMU validates with fmpy, is self-contained and exports only the FMI API."""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from cosim.paths import fmu_dir

FMUS = sorted(fmu_dir().glob("*.fmu"))


def test_fmus_were_built() -> None:
    names = {p.stem for p in FMUS}
    assert "space_robot_plant" in names, f"built FMUs: {names}"


@pytest.mark.parametrize("fmu", FMUS, ids=lambda p: p.stem)
def test_fmpy_validate_finds_no_problem(fmu: Path) -> None:
    assert validate_fmu(str(fmu)) == []


def _binary(fmu: Path, tmp_path: Path) -> Path:
    md = read_model_description(str(fmu))
    ident = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu) as z:
        z.extract(f"binaries/linux64/{ident}.so", tmp_path)
    return tmp_path / "binaries" / "linux64" / f"{ident}.so"


@pytest.mark.parametrize("fmu", FMUS, ids=lambda p: p.stem)
def test_binary_needs_only_libc_and_libm(fmu: Path, tmp_path: Path) -> None:
    out = subprocess.run(["ldd", str(_binary(fmu, tmp_path))], capture_output=True, text=True,
                         check=True).stdout
    libs = {line.split()[0] for line in out.splitlines() if line.strip()}
    allowed = re.compile(r"^(linux-vdso\.so\.1|libc\.so\.6|libm\.so\.6|/lib64/ld-linux.*)$")
    assert all(allowed.match(lib) for lib in libs), libs


@pytest.mark.parametrize("fmu", FMUS, ids=lambda p: p.stem)
def test_only_fmi_functions_are_exported(fmu: Path, tmp_path: Path) -> None:
    out = subprocess.run(["nm", "-D", "--defined-only", str(_binary(fmu, tmp_path))],
                         capture_output=True, text=True, check=True).stdout
    syms = {line.split()[-1] for line in out.splitlines() if " T " in line}
    assert syms, "no exported functions"
    foreign = sorted(s for s in syms if not s.startswith("fmi2"))
    assert not foreign, foreign
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetFMUstate"} <= syms


def test_guids_are_derived_not_typed() -> None:
    """Each GUID is a hash of its description: well formed, different per FMU, and written in
    no source file."""
    uuid = r"\{[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}"
    guids = {read_model_description(str(f)).guid for f in FMUS}
    assert len(guids) == len(FMUS)
    assert all(re.fullmatch(uuid, g) for g in guids)
    root = Path(__file__).resolve().parent.parent
    sources = [p for d in ("fmu_src", "controllers", "cosim") for p in (root / d).rglob("*")
               if p.is_file() and p.suffix in {".c", ".h", ".py", ".txt", ".cmake", ".xml"}]
    assert sources
    for p in sources:
        text = p.read_text(errors="ignore")
        assert not any(g in text or g.strip("{}") in text for g in guids), p
