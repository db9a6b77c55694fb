"""The result CSVs: the fast writer (cosim/results.py) writes byte for byte what pandas'
``to_csv`` writes, pandas and ``fmpy.util.read_csv`` read them back; fmpy's validation is done
once per FMU file content (cosim/validation.py)."""

from __future__ import annotations

import io
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fmpy.util import read_csv

from cosim import validation
from cosim.paths import fmu_dir
from cosim.results import write_csv, write_csv_atomic, write_csv_chunks


def _table(rng: np.random.Generator, n: int = 300) -> pd.DataFrame:
    """Floats over many decades with NaN, inf, -0.0 and exact halves, an integer column."""
    x = rng.standard_normal((n, 6)) * 10.0 ** rng.integers(-300, 300, (n, 6))
    x[::7, 1] = np.nan
    x[3, 2], x[4, 2], x[5, 2], x[6, 2] = np.inf, -np.inf, -0.0, 0.5
    x[:, 3] = np.round(x[:, 3] * 0) + np.arange(n) * 0.25  # values exact in few digits
    df = pd.DataFrame(x, columns=["time", "base.r[1]", "q[1]", "tau[15]", "ctrl.sigma_min",
                                  "solver.nRHS"])
    df.insert(1, "phase", (np.arange(n) // 100 + 1).astype(int))
    return df


def _pandas(df: pd.DataFrame, float_format: str) -> str:
    f = io.StringIO()
    df.to_csv(f, index=False, float_format=float_format, na_rep="nan")
    return f.getvalue()


def _fast(df: pd.DataFrame, float_format: str) -> str:
    f = io.StringIO()
    write_csv(df, f, float_format=float_format)
    return f.getvalue()


@pytest.mark.parametrize("float_format", ["%.12g", "%.6g", "%.17g"])
def test_the_fast_writer_writes_what_pandas_writes(float_format: str) -> None:
    df = _table(np.random.default_rng(7))
    assert _fast(df, float_format) == _pandas(df, float_format)
    assert _fast(df.iloc[:0], float_format) == _pandas(df.iloc[:0], float_format)


@pytest.mark.parametrize("size", [1, 7, 100, 1000])
def test_a_table_written_in_chunks_is_the_same_text(size: int) -> None:
    """Chunk by chunk (how a run's table is written), the text of the whole table: one header,
    then the rows, whichever writer (fast or pandas) a chunk takes."""
    df = _table(np.random.default_rng(9))
    df.loc[df.index[250:], "phase"] = 10**13  # the last chunks go through pandas
    f = io.StringIO()
    write_csv_chunks((df.iloc[a:a + size] for a in range(0, len(df), size)), f,
                     float_format="%.12g")
    assert f.getvalue() == _pandas(df, "%.12g")


def test_tables_it_does_not_format_go_through_pandas() -> None:
    df = _table(np.random.default_rng(8), 20)
    df["captured"] = df["phase"] > 1               # bool: pandas writes True/False
    df["name"] = "a,b"                             # text, quoted
    df["big"] = np.arange(20, dtype=np.int64) * 10**13  # integers "%.12g" would round
    df = df.rename(columns={"time": 'time "s", UTC'})
    for cols in (["captured"], ["name"], ["big"], list(df.columns)):
        part = df[["phase", *cols]]
        assert _fast(part, "%.12g") == _pandas(part, "%.12g")


def test_pandas_and_fmpy_read_it_back(tmp_path: Path) -> None:
    df = _table(np.random.default_rng(9))
    df = df[np.isfinite(df.to_numpy(float)).all(axis=1)]
    path = tmp_path / "run.csv"
    write_csv_atomic(df, path, float_format="%.12g")
    back = pd.read_csv(path)
    assert list(back.columns) == list(df.columns)
    np.testing.assert_allclose(back.to_numpy(float), df.to_numpy(float), rtol=1e-11)
    traj = read_csv(path)
    assert list(traj.dtype.names) == list(df.columns)
    np.testing.assert_allclose(traj["q[1]"], df["q[1]"], rtol=1e-11)


def test_an_fmu_is_validated_once_per_content(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COSIM_CACHE_DIR", str(tmp_path / "cache"))
    calls: list[str] = []
    import fmpy.validation

    real = fmpy.validation.validate_fmu
    monkeypatch.setattr(fmpy.validation, "validate_fmu",
                        lambda p: calls.append(p) or real(p))
    monkeypatch.setattr(validation, "_SEEN", {})
    fmu = tmp_path / "c.fmu"
    shutil.copy(fmu_dir() / "rac_controller.fmu", fmu)
    assert validation.validate_fmu(fmu) == [] and validation.validate_fmu(fmu) == []
    assert len(calls) == 1 and len(list((tmp_path / "cache").glob("*.ok"))) == 1
    monkeypatch.setattr(validation, "_SEEN", {})  # another process: the marker answers
    assert validation.validate_fmu(fmu) == [] and len(calls) == 1
    # another content (a member added) is validated again; problems are never remembered
    with zipfile.ZipFile(fmu, "a") as z:
        z.writestr("documentation/note.txt", "changed")
    assert validation.validate_fmu(fmu) == [] and len(calls) == 2
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(fmu_dir() / "rac_controller.fmu") as src, \
            zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'variableNamingConvention="structured"',
                                    b'variableNamingConvention="flat"', 1)
                data = data.replace(b'name="q[1]"', b'name="q[1]" causality="bogus"', 1)
            dst.writestr(item, data)
    first = validation.validate_fmu(broken)
    assert first and validation.validate_fmu(broken) == first
    assert len(list((tmp_path / "cache").glob("*.ok"))) == 2
