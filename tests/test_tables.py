"""Bounded memory and disk space (issue 9): a run's table beyond the memory limit is kept in a
file on disk (cosim/tables.py) and the CSV writer, the decimation and the summary read it in
chunks, with the same results, bit for bit, as from memory; what an invocation writes must fit
on the results folder's file system, or nothing runs."""

from __future__ import annotations

import dataclasses
import errno
import os
import pickle
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import PAPER, counting

from cosim import checks, master, scenario, tables
from cosim.cli import main
from cosim.summary import summarize

#: The summary's columns that are timings: they differ from one run to the next.
TIMINGS = ["wall_time_s", "fmu_time_s"]
FAST = ["--no-progress", "--no-viewer", "--no-validate"]


def test_byte_counts_and_the_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    assert [tables.parse_bytes(t) for t in ("4096", "1MB", "1.5 kB", "2GiB", "1e3")] == \
        [4096, 10**6, 1500, 2 * 2**30, 1000]
    with pytest.raises(ValueError, match="COSIM_TABLE_MEMORY_LIMIT='lots'"):
        tables.parse_bytes("lots")
    monkeypatch.setenv(tables.LIMIT_VARIABLE, "3MB")
    assert tables.memory_limit() == 3 * 10**6
    monkeypatch.delenv(tables.LIMIT_VARIABLE)
    assert 0 < tables.memory_limit() <= tables.available_memory()


def test_an_invocations_tables_share_the_limit_in_order(tmp_path: Path) -> None:
    """Kept in memory while those before fit, the others on disk: with 1000 bytes, a 600-byte
    table fits, a second one not, a 300-byte one after it again."""
    plan = tables.plan({"a": 600, "b": 600, "c": 300}, tmp_path, limit=1000)
    assert [plan[n].on_disk(b) for n, b in (("a", 600), ("b", 600), ("c", 300))] == \
        [False, True, False]
    assert {s.folder for s in plan.values()} == {tmp_path}


def test_a_table_file_leaves_nothing_behind(tmp_path: Path) -> None:
    """The file is removed from its folder at once; the array keeps its data."""
    a = tables.file_array(tmp_path, (1000, 3), np.dtype(np.float64), "a table")
    a[:] = np.arange(3000.0).reshape(1000, 3)
    assert isinstance(a, np.memmap) and os.listdir(tmp_path) == []
    assert a[999, 2] == 2999.0


def test_a_table_the_disk_cannot_hold_is_refused_at_its_start(tmp_path: Path) -> None:
    """Its blocks are reserved when it is made: no disk holds 16 PB, so the error comes then
    (not as a crash when a later row finds no block), and it names the folder."""
    with pytest.raises(tables.TableSpaceError, match=f"needs .* on disk .* {tmp_path} cannot "
                       "hold it") as e:
        tables.file_array(tmp_path, (2 * 10**14, 10), np.dtype(np.float64), "the result table")
    assert e.value.errno in (errno.ENOSPC, errno.EFBIG)
    assert os.listdir(tmp_path) == []


# ---- a run's table on disk gives the same results as in memory --------------------------------


@pytest.fixture(scope="module")
def memory_and_disk(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Both reference runs written twice by ``cosim run``: with the tables in memory (the
    default limit, the default chunks), and with a limit of 1 MB, so both go to disk, read in
    chunks of 1000 rows. Each invocation's table files are counted."""
    out: dict[str, Path] = {}
    for where, limit, chunk in (("memory", None, None), ("disk", "1MB", 1000)):
        folder = tmp_path_factory.mktemp(where) / "results"
        made: list[tuple[int, int]] = []
        with pytest.MonkeyPatch.context() as mp:
            if limit is None:
                mp.delenv(tables.LIMIT_VARIABLE, raising=False)
            else:
                mp.setenv(tables.LIMIT_VARIABLE, limit)
            if chunk is not None:
                mp.setattr(tables, "CHUNK_ROWS", chunk)
            mp.setattr(tables, "file_array", counting(made))
            assert main(["run", "--out", str(folder), *FAST]) == 0
        assert len(made) == (0 if limit is None else 4)  # Real and Boolean tables of 2 runs
        assert not [p for p in folder.parent.iterdir() if p.name.startswith(".cosim-table")]
        out[where] = folder
    return out


@pytest.mark.parametrize("run", ["individual", "coordinated"])
def test_a_table_on_disk_writes_the_same_csv_byte_for_byte(memory_and_disk: dict[str, Path],
                                                           run: str) -> None:
    mem, disk = ((memory_and_disk[w] / f"{run}.csv").read_bytes() for w in ("memory", "disk"))
    assert mem == disk and len(mem) > 10**6
    mem_phases, disk_phases = (pd.read_csv(memory_and_disk[w] / f"{run}.phases.csv", dtype=str)
                               for w in ("memory", "disk"))
    pd.testing.assert_frame_equal(mem_phases.drop(columns=["wall_time", "fmu_time"]),
                                  disk_phases.drop(columns=["wall_time", "fmu_time"]))


def test_a_table_on_disk_gives_the_same_summary(memory_and_disk: dict[str, Path]) -> None:
    """Every figure the same (as text: 6 significant digits; the full doubles below), the
    timings aside."""
    mem, disk = (pd.read_csv(memory_and_disk[w] / "summary.csv", dtype=str)
                 for w in ("memory", "disk"))
    assert list(mem.columns) == list(disk.columns)
    pd.testing.assert_frame_equal(mem.drop(columns=TIMINGS), disk.drop(columns=TIMINGS))


def test_the_table_on_disk_is_the_same_bits_and_its_summary_too(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """master.run with the table in memory and on disk (1 kB limit, chunks of 777 rows): the
    same table bit for bit (a frame over the mapped file, not a copy), the same summary to the
    last bit, whatever the chunking; and the same again when the summary reads the frame
    alone (not the master's array), and for the whole run read at once instead of merged from
    its phases."""
    scn = scenario.load(PAPER)
    monkeypatch.delenv(tables.LIMIT_VARIABLE, raising=False)
    mem = master.run(scn, "coordinated", progress=False, validate=False)
    monkeypatch.setenv(tables.LIMIT_VARIABLE, "1kB")
    monkeypatch.setattr(tables, "CHUNK_ROWS", 777)
    disk = master.run(scn, "coordinated", progress=False, validate=False)
    assert (mem.meta["table_on_disk"], disk.meta["table_on_disk"]) == (False, True)
    assert _mapped(disk.table["time"].to_numpy()) and not _mapped(mem.table["time"].to_numpy())
    assert list(mem.table.columns) == list(disk.table.columns)
    assert (mem.table.dtypes == disk.table.dtypes).all()
    assert np.array_equal(mem.table.to_numpy(float), disk.table.to_numpy(float), equal_nan=True)
    a, b = (summarize(r).drop(columns=TIMINGS) for r in (mem, disk))
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert mem.values is not None and len(mem.phases) == 2
    other = dataclasses.replace(mem, table=mem.table.copy())   # not the master's frame
    assert other.values is None and pickle.loads(pickle.dumps(mem)).values is None
    frame_only = summarize(other).drop(columns=TIMINGS)
    pd.testing.assert_frame_equal(a, frame_only, check_exact=True)
    whole = summarize(dataclasses.replace(mem, phases=[])).drop(columns=TIMINGS)
    pd.testing.assert_frame_equal(a.iloc[[-1]].reset_index(drop=True), whole, check_exact=True)


def test_the_table_pool_reuses_only_free_memory_within_its_bounds() -> None:
    pool = tables.TablePool(buffers=2, max_bytes=10_000)
    a = pool.array((100, 5), np.dtype(np.float64))          # 4000 bytes, kept
    a[...] = 1.0
    frame = pd.DataFrame(a[:10], copy=False)
    del a
    b = pool.array((100, 5), np.dtype(np.float64))          # the first is still in use
    assert pool.reused == 0 and len(pool) == 2
    del frame
    c = pool.array((50, 4), np.dtype(np.int32))             # fits in the first, free again
    assert pool.reused == 1 and c.shape == (50, 4) and c.dtype == np.int32
    del c
    big = pool.array((1000, 5), np.dtype(np.float64))       # beyond max_bytes: not kept,
    assert len(pool) == 2 and big.shape == (1000, 5)        # and the free one stays
    empty = pool.array((0, 3), np.dtype(np.int32))          # nothing to pool
    assert empty.shape == (0, 3) and pool.reused == 1
    c = pool.array((50, 4), np.dtype(np.int32))
    assert pool.reused == 2
    del b, c
    pool.array((200, 5), np.dtype(np.float64))              # 8000 bytes: room made for it
    assert len(pool) == 1 and pool._bytes() == 8000


def _mapped(a: np.ndarray) -> bool:
    """Whether the array is a view of a file mapping."""
    while a is not None:
        if isinstance(a, np.memmap):
            return True
        a = a.base
    return False


def test_the_recorder_owns_the_table_layout() -> None:
    """What the checks plan for (rows, columns, bytes) is the table the run makes."""
    scn = scenario.load(PAPER, ["path.individual_duration=0.05"])
    cache = master.FmuCache(validate=False)
    try:
        planned = master.plan(scn, "individual", cache)
        res = planned.run(progress=False)
    finally:
        cache.cleanup()
    assert planned.table_shape == (51, len(res.table.columns)) == res.table.shape
    assert planned.table_bytes == 51 * (8 * len(res.table.columns) + 4)


# ---- the disk space an invocation needs -------------------------------------------------------

def test_a_disk_without_room_for_the_results_is_refused_before_anything_runs(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """The CSV files (rows x columns x 25 bytes), the figures and the tables kept on disk must
    fit in what the file system has free (stubbed: 5 MB): one line naming the folder, the bytes
    needed and the bytes free; nothing runs, nothing is written."""
    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    monkeypatch.setattr(checks, "free_bytes", lambda folder: 5 * 10**6)
    rc = main(["run", "--out", str(out), *FAST])
    captured = capsys.readouterr()
    errors = [ln for ln in captured.err.splitlines() if ln.startswith("cosim: error:")]
    assert rc == 2 and len(errors) == 1, captured.err
    assert f"cosim: error: results folder {out}: the invocation needs about " in errors[0]
    needed = int(errors[0].split(" (")[1].split(" bytes")[0])
    assert needed > 5 * 10**6 and "CSV files" in errors[0] and "figures" in errors[0]
    assert "which has 5 MB (5000000 bytes) free" in errors[0]
    assert "steps" not in captured.out
    assert sorted(os.listdir(out)) == ["notes.txt"] and len(os.listdir(tmp_path)) == 1


def test_the_estimate_counts_what_a_run_writes(memory_and_disk: dict[str, Path]) -> None:
    """The estimate bounds what the reference runs write (CSV files, figures), not by much."""
    written = sum(p.stat().st_size for p in memory_and_disk["memory"].iterdir())
    scn = scenario.load(PAPER)
    cache = master.FmuCache(validate=False)
    try:
        shapes = {r: (*master.plan(scn, r, cache).table_shape, len(scn.runs[r]))
                  for r in ("individual", "coordinated")}
    finally:
        cache.cleanup()
    need = checks.space_needed(shapes, 10, 0, figures=True, viewer=False, paper=True)
    assert written < sum(need.values()) < 3 * written


def test_a_table_on_disk_is_drawn_from_every_nth_row() -> None:
    """A figure or viewer draws at most about jobs.DRAW_ROWS rows of a table on disk: every
    n-th row, each phase's first row and the last, with the phases' rows renumbered; a table
    in memory is drawn whole."""
    from cosim import jobs

    n = 1001
    table = pd.DataFrame({"time": np.arange(n) * 1e-3, "x": np.arange(n, dtype=float)})
    phases = [master.PhaseRecord(1, "a", "c.fmu", 0.0, 0.4, 0, 400),
              master.PhaseRecord(2, "b", "c.fmu", 0.4, 1.0, 400, 1000)]
    res = master.RunResult("r", table, phases, meta={"table_on_disk": True})
    shown = jobs.drawable(res, max_rows=100)
    assert 50 <= len(shown.table) <= 100 + len(phases) + 1 and shown.table.index.equals(
        pd.RangeIndex(len(shown.table)))
    for before, after in zip(res.phases, shown.phases, strict=True):
        assert shown.table["time"].iloc[after.row_start] == before.t_start
        assert shown.table["x"].iloc[after.row_end] == before.row_end
    assert shown.table["x"].iloc[-1] == n - 1
    assert jobs.drawable(res, max_rows=n) is res
    in_memory = master.RunResult("r", table, phases, meta={"table_on_disk": False})
    assert jobs.drawable(in_memory, max_rows=100) is in_memory
