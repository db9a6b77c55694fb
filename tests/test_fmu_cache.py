"""The master's loaded-FMU cache (``cosim.master.FmuCache``): runs that share one load each FMU
file once, give tables bit-identical to runs that load their own (FMI 2.0 and 3.0), and leave
the cache's files to its owner; a file changed on disk is loaded again; instances share the
loaded binary and the runs the table memory. The unzip folders are counted in a temp folder of
the test's own."""

from __future__ import annotations

import gc
import shutil
import tempfile
import zipfile
from pathlib import Path

import pandas as pd
import pytest
from conftest import PAPER
from fmpy import read_model_description

from cosim import master, scenario
from cosim.fmu import FmuError, FmuInstance
from cosim.paths import fmu_dir

SHORT = ["path.individual_duration=0.25", "path.phase1_duration=0.25",
         "path.phase2_duration=0.2"]


@pytest.fixture
def unzip_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Where the FMUs are unzipped during the test (tempfile's folder)."""
    root = tmp_path / "tmp"
    root.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(root))
    return root


def _unzipped(root: Path) -> list[Path]:
    return sorted(root.glob("cosim_fmu_*"))


@pytest.fixture(scope="module")
def short() -> scenario.Scenario:
    return scenario.load(PAPER, SHORT)


@pytest.mark.parametrize(("run", "controllers", "files"), [
    ("coordinated", None, {"space_robot_plant", "torque_optimal_controller"}),
    ("individual", {0: "rac_controller_fmi3"}, {"space_robot_plant", "rac_controller_fmi3"}),
])
def test_runs_sharing_a_cache_load_once_and_equal_runs_that_load_their_own(
        short: scenario.Scenario, unzip_root: Path, run: str,
        controllers: dict[int, str] | None, files: set[str]) -> None:
    cold = master.run(short, run, controllers=controllers, progress=False)
    assert _unzipped(unzip_root) == []          # a run without a cache removes what it unzipped
    with master.FmuCache(validate=False) as cache:
        first = master.run(short, run, controllers=controllers, progress=False, cache=cache)
        second = master.run(short, run, controllers=controllers, progress=False, cache=cache)
        # one unzip folder per FMU file, left by the runs for the cache's owner
        assert cache.loads == len(cache) == len(files)
        dirs = _unzipped(unzip_root)
        assert len(dirs) == len(files)
        assert {read_model_description(str(d / "modelDescription.xml")).guid for d in dirs} == {
            read_model_description(str(fmu_dir() / f"{f}.fmu")).guid for f in files}
    assert _unzipped(unzip_root) == []          # cleaned up by the owner
    for res in (first, second):
        pd.testing.assert_frame_equal(res.table, cold.table, check_exact=True)
        assert [(p.t_start, p.t_end, p.steps) for p in res.phases] == [
            (p.t_start, p.t_end, p.steps) for p in cold.phases]
    assert len(cold.table) > 100


def test_planned_runs_share_the_cache_and_instances_are_new_per_run(
        short: scenario.Scenario, unzip_root: Path) -> None:
    with master.FmuCache(validate=False) as cache:
        a = master.plan(short, "coordinated", cache)
        b = master.plan(short, "individual", cache)
        assert a.plant is b.plant and a.plans[0].fmu is a.plans[1].fmu  # one load per file
        assert cache.loads == 3 and len(_unzipped(unzip_root)) == 3
        ra, rb, ra2 = a.run(progress=False), b.run(progress=False), a.run(progress=False)
    pd.testing.assert_frame_equal(ra.table, ra2.table, check_exact=True)
    assert ra.table["phase"].max() == 2 and rb.table["phase"].max() == 1


def test_a_file_changed_on_disk_is_loaded_again(tmp_path: Path, unzip_root: Path) -> None:
    fmu = tmp_path / "plant.fmu"
    shutil.copy(fmu_dir() / "space_robot_plant.fmu", fmu)
    cache = master.FmuCache(validate=False)
    try:
        old = cache.get(fmu)
        assert cache.get(fmu) is old and cache.loads == 1
        with zipfile.ZipFile(fmu, "a") as zf:
            zf.writestr("documentation/note.txt", "rebuilt")
        new = cache.get(fmu)
        assert new is not old and cache.loads == 2 and len(cache) == 1
        assert (new.unzip_dir / "documentation" / "note.txt").read_text() == "rebuilt"
        assert old.unzip_dir.is_dir()           # kept until the owner cleans up
    finally:
        cache.cleanup()
    assert _unzipped(unzip_root) == []


def test_a_missing_or_broken_file_is_an_error_and_not_cached(tmp_path: Path) -> None:
    cache = master.FmuCache(validate=False)
    with pytest.raises(FileNotFoundError, match="FMU not found"):
        cache.get(tmp_path / "nope.fmu")
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not a zip")
    with pytest.raises(FmuError, match="bad.fmu is not an FMU"):
        cache.get(bad)
    assert cache.loads == 0 and len(cache) == 0


def test_instances_share_the_loaded_binary_until_the_last_one_after_cleanup(
        unzip_root: Path) -> None:
    """fmpy loads an FMU's binary per slave object; the cache's LoadedFmu loads it once and its
    instances copy that object. Cleaning up while an instance lives keeps the binary until the
    instance is freed (a sweep's plugin may be torn down while a cancelled case still runs)."""
    cache = master.FmuCache(validate=False)
    f = cache.get(fmu_dir() / "rac_controller.fmu")
    a, b = FmuInstance(f, "a"), FmuInstance(f, "b")
    assert a.slave.dll is b.slave.dll and a.slave.component != b.slave.component
    a.initialize(parameters={"kp": 7.0})
    b.initialize()
    assert a.get_value("kp") == 7.0 and b.get_value("kp") != 7.0  # each its own data
    a.close(terminate=False)
    cache.cleanup()
    assert _unzipped(unzip_root) == [] and f._library is not None  # b still uses it
    assert b.get_value("kp") != 7.0
    b.close(terminate=False)
    assert f._library is None
    with pytest.raises(FmuError, match="unzip folder was removed"):
        FmuInstance(f, "c")


def test_a_finished_runs_table_memory_goes_to_the_next_run_without_the_collector(
        short: scenario.Scenario) -> None:
    """No reference cycle keeps a run's objects alive: with the garbage collector off, the
    cache's table pool gets its memory back as soon as the result is dropped. The next run's
    table is the same bits though the memory still holds (here: poisoned) old values: every
    cell of a committed row is written, or NaN where nothing was read."""
    gc.disable()
    try:
        with master.FmuCache(validate=False) as cache:
            res = master.run(short, "coordinated", progress=False, cache=cache)
            first = res.table.copy()
            del res
            for buf in cache.table_pool._kept:
                buf[...] = 0x7F                     # doubles of about 1.4e306
            del buf                                 # (a reference keeps a buffer in use)
            again = master.run(short, "coordinated", progress=False, cache=cache)
            assert cache.table_pool.reused == 2     # the float table and the Boolean one
            pd.testing.assert_frame_equal(again.table, first, check_exact=True)
    finally:
        gc.enable()
