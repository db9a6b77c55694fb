"""Parameter sweeps on Dask: a real ``dask scheduler`` with two ``dask worker`` processes that
cannot see the build tree, results identical to the master run case by case, failing cases as
rows, resume, an interrupted sweep that keeps what finished, strict sweep files, the maps and
the claim-map section of REPORT.md in step with its committed table; each worker loads each FMU
file once (warm cases equal cold ones), and a rebuilt FMU's cases run again."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from conftest import PAPER
from fmpy import read_model_description

from cosim import master, scenario, sweep, sweep_case, sweep_spec
from cosim.cli import main
from cosim.paths import RESULTS, ROOT, fmu_dir
from cosim.summary import summarize
from cosim.sweep import FileShipper, SweepInterrupted, run_sweep
from cosim.sweep_case import run_case
from cosim.sweep_report import SECTION_TITLE, claim_map_section
from cosim.sweep_spec import SweepError

DASK = Path(sys.executable).with_name("dask")
SHORT = ["path.individual_duration=0.25", "path.phase1_duration=0.25",
         "path.phase2_duration=0.2"]
# summary columns that depend on the machine, not on the physics
TIMES = ("wall_time_s", "run_wall_s", "fmu_time_s")
#: the FMU files of a case of the reference runs
CASE_FMUS = 3

SIX_CASES = f"""
[sweep]
name = "six"
scenario = "{PAPER}"
set = {json.dumps(SHORT)}

[axes.forward]
shift = ["target.center[1]", "target.grasp_point_arm1[1]", "target.grasp_point_arm2[1]"]
unit = "m"

[[study]]
name = "gains"
grid."control.kp" = [80.0, 100.0, 120.0]
grid.forward = {{ start = 0.0, stop = 0.05, num = 2 }}
"""


def _write(tmp: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp / name
    path.write_text(text)
    return path


def _wait(predicate: object, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():  # type: ignore[operator]
            return
        time.sleep(0.2)
    raise TimeoutError(f"{what} not within {timeout} s")


def _stop(procs: list[subprocess.Popen]) -> None:
    """End the processes this test started (their own process groups), bounded waits."""
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=15)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, object]]:
    """A real scheduler and two workers on 127.0.0.1. The workers import a copy of the cosim
    package from elsewhere (no build tree, no scenarios beside it), run in another working
    directory, and DUALARM_FMU_DIR points nowhere: every file must come from the client."""
    tmp = tmp_path_factory.mktemp("dask")
    remote = tmp / "remote"
    shutil.copytree(ROOT / "cosim", remote / "pkg" / "cosim",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (remote / "cwd").mkdir()
    env = {**os.environ, "PYTHONPATH": str(remote / "pkg"),
           "DUALARM_FMU_DIR": str(remote / "nowhere"),
           "DUALARM_BUILD_DIR": str(remote / "nowhere")}
    sched_file = tmp / "scheduler.json"
    procs: list[subprocess.Popen] = []
    logs = [open(tmp / f"{n}.log", "w") for n in ("scheduler", "worker1", "worker2")]  # noqa: SIM115
    try:
        procs.append(subprocess.Popen(
            [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--dashboard-address", "127.0.0.1:0",  # its HTTP server too
             "--scheduler-file", str(sched_file)],
            cwd=remote / "cwd", env=env, stdout=logs[0], stderr=subprocess.STDOUT,
            start_new_session=True))
        _wait(lambda: sched_file.exists() and sched_file.stat().st_size > 0, 60,
              "the scheduler")
        address = json.loads(sched_file.read_text())["address"]
        for k in (1, 2):
            procs.append(subprocess.Popen(
                [str(DASK), "worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{k}",
                 "--local-directory", str(remote / f"w{k}")],
                cwd=remote / "cwd", env=env, stdout=logs[k], stderr=subprocess.STDOUT,
                start_new_session=True))
        yield {"address": address, "remote": remote,
               "worker_logs": [tmp / f"worker{k}.log" for k in (1, 2)]}
    finally:
        _stop(procs)
        for f in logs:
            f.close()


@pytest.fixture(scope="module")
def six(cluster: dict[str, object], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("six")
    path = _write(tmp, SIX_CASES)
    table = run_sweep(path, out=tmp / "out", scheduler=str(cluster["address"]), workers=2,
                      keep_series=True, progress=False)
    assert len(table) == 6
    return {"file": path, "out": tmp / "out"}


def test_workers_cannot_see_the_build_tree(cluster: dict[str, object], six: dict[str, Path]
                                           ) -> None:
    from distributed import Client

    remote = Path(str(cluster["remote"]))
    with Client(str(cluster["address"]), timeout="30s") as client:
        where = client.run(lambda: __import__("cosim").__file__)
        fmus = client.run(lambda: str(__import__("cosim.paths").paths.fmu_dir()))
        cwd = client.run(os.getcwd)
        # the sweep's plugin, and with it each worker's FMU cache, is gone after the sweep
        plugins = client.run(lambda dask_worker: [n for n in dask_worker.plugins
                                                  if n.startswith("cosim-files-")])
    assert plugins and all(names == [] for names in plugins.values())
    assert len(where) == 2
    assert all(Path(f).is_relative_to(remote / "pkg") for f in where.values())
    assert all(not Path(d).exists() for d in fmus.values())
    assert all(Path(d) == remote / "cwd" for d in cwd.values())
    # each worker has its own copies of the FMUs and the robot, shipped by the client
    for k in (1, 2):
        shipped = {p.name for p in (remote / f"w{k}").rglob("cosim_files/*/*")}
        assert {"space_robot_plant.fmu", "rac_controller.fmu", "torque_optimal_controller.fmu",
                "dual_arm_space_robot.urdf"} <= shipped


def test_six_cases_on_dask_equal_the_master_case_by_case(six: dict[str, Path]) -> None:
    table = pd.read_parquet(six["out"] / "cases.parquet")
    assert list(table["case_id"]) == [f"gains-{i:04d}" for i in range(1, 7)]
    assert (table["status"] == "ok").all(), table["reason"].tolist()
    assert table["worker"].str.startswith("tcp://127.0.0.1:").all()
    # each worker loaded each FMU file once, in its first case; its later cases were warm
    loads = table.groupby("worker")["fmu_loads"]
    assert (loads.sum() == CASE_FMUS).all() and (loads.max() == CASE_FMUS).all()
    assert (table["fmu_loads"] > 0).sum() == table["worker"].nunique()
    csv = pd.read_csv(six["out"] / "cases.csv")
    assert list(csv.columns) == list(table.columns) and len(csv) == 6
    for _, row in table.iterrows():
        fwd = row["forward"]
        moved = [f"target.{k}=[{v[0] + fwd!r}, {v[1]!r}, {v[2]!r}]"
                 for k, v in (("center", [1.90, 0.0, 0.0]), ("grasp_point_arm1", [1.75, 0.2, 0.0]),
                              ("grasp_point_arm2", [1.75, -0.2, 0.0]))]
        scn = scenario.load(PAPER, [*SHORT, f"control.kp={row['control.kp']!r}", *moved])
        compared = 0
        for run in ("individual", "coordinated"):
            for s in summarize(master.run(scn, run, progress=False)).to_dict("records"):
                for col, value in s.items():
                    name = f"{run}.{s['phase']}.{col}"
                    if col in ("run", "phase") or col in TIMES:
                        continue
                    got = row[name]
                    assert got == value or (isinstance(value, float) and np.isnan(value)
                                            and np.isnan(got)), (row["case_id"], name)
                    compared += 1
        assert compared > 80
        assert row["E_abs_ratio"] == (row["coordinated.all.E_abs_J"]
                                      / row["individual.all.E_abs_J"])
    # the kept series: one Parquet per case and run, every output interval
    for key in table["key"]:
        for run in ("individual", "coordinated"):
            series = pd.read_parquet(six["out"] / "series" / f"{key}.{run}.parquet")
            assert series["time"].iloc[-1] > 0.19 and "tau[15]" in series.columns
    manifest = json.loads((six["out"] / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert manifest["cases"] == {"ok": 6, "pending": 0, "total": 6}
    assert {f.get("guid", "")[:1] for f in manifest["files"]} == {"{", ""}
    assert manifest["sweep"]["sha256"] and manifest["scenario"]["sha256"]


def test_resume_skips_done_cases_and_runs_only_new_ones(cluster: dict[str, object],
                                                        six: dict[str, Path],
                                                        tmp_path: Path) -> None:
    out = tmp_path / "out"
    shutil.copytree(six["out"], out)
    before = pd.read_parquet(out / "cases.parquet")
    again = run_sweep(six["file"], out=out, scheduler=str(cluster["address"]),
                      progress=False)
    pd.testing.assert_frame_equal(again, before)       # same rows, same wall times: not rerun
    grown = _write(tmp_path, SIX_CASES.replace("[80.0, 100.0, 120.0]",
                                               "[80.0, 100.0, 120.0, 140.0]"))
    table = run_sweep(grown, out=out, scheduler=str(cluster["address"]), progress=False)
    assert len(table) == 8
    old = table.set_index("key").loc[before["key"], "wall_time_s"]
    np.testing.assert_array_equal(old.to_numpy(), before["wall_time_s"].to_numpy())
    assert (table["status"] == "ok").all()


def test_a_failing_case_is_a_row_and_the_others_finish(cluster: dict[str, object],
                                                       tmp_path: Path) -> None:
    text = SIX_CASES.replace('grid."control.kp" = [80.0, 100.0, 120.0]',
                             'grid."control.kp" = [100.0, 1.0e8]')
    text += '\n[[study]]\nname = "heavy"\ngrid."target.mass" = [-1.0]\n'
    table = run_sweep(_write(tmp_path, text), out=tmp_path / "out",
                      scheduler=str(cluster["address"]), progress=False)
    by = table.set_index("case_id")
    assert list(by["status"]) == ["ok", "ok", "failed", "failed", "invalid"]
    # kp = 1e8 diverges: CVODE stops the plant; the reason says which run and when
    assert by.loc["gains-0003", "reason"].startswith("individual: run 'individual' failed at t=")
    assert "coordinated:" in by.loc["gains-0003", "reason"]
    assert np.isnan(by.loc["gains-0003", "E_abs_ratio"])
    assert "target.mass must be positive" in by.loc["heavy-0001", "reason"]
    # what the FMUs and the master warned of (these 0.25 s reaches exceed the effort limits)
    # is in the rows, not in the workers' output; a case that never ran has none
    ran = by.iloc[:4]
    assert (ran["warnings"] >= 1).all()
    assert ran["first_warning"].str.contains("exceeds its URDF effort limit").all()
    assert np.isnan(by.loc["heavy-0001", "warnings"])
    # a failed run's reason ends with what the FMU said (ARKODE gave up on the diverging step)
    assert " (plant: " in by.loc["gains-0003", "reason"]
    assert "ARKODE" in by.loc["gains-0003", "reason"]
    # (fmpy printed the FMUs' messages to the workers' stdout)
    logs = "".join(p.read_text() for p in cluster["worker_logs"])  # type: ignore[attr-defined]
    assert "URDF" not in logs and "Traceback" not in logs
    assert json.loads((tmp_path / "out" / "manifest.json").read_text())["cases"] == {
        "ok": 2, "failed": 2, "invalid": 1, "pending": 0, "total": 5}


def _metrics(row: dict[str, object]) -> dict[str, object]:
    """A case row without what depends on the machine or on the worker's state."""
    return {k: v for k, v in row.items()
            if k.rsplit(".", 1)[-1] not in (*TIMES, "fmu_loads", "worker")}


def _same(a: dict[str, object], b: dict[str, object]) -> bool:
    """Equal rows, NaN equal to NaN (bit for bit otherwise)."""
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and np.isnan(a[k]) and np.isnan(b[k]))
        for k in a)


def test_one_worker_loads_each_fmu_once_and_warm_cases_equal_cold_ones(tmp_path: Path) -> None:
    """Four cases on a LocalCluster of one worker: the first case loads the three FMU files,
    the other three none; every case's row equals that of the case run alone with FMUs loaded
    for it (cold), bit for bit."""
    path = _write(tmp_path, SIX_CASES.replace("[80.0, 100.0, 120.0]", "[80.0, 120.0]"))
    table = run_sweep(path, out=tmp_path / "out", workers=1, progress=False, outputs=False)
    assert len(table) == 4 and (table["status"] == "ok").all()
    assert table["worker"].nunique() == 1
    assert sorted(table["fmu_loads"]) == [0, 0, 0, CASE_FMUS]
    p = sweep.plan(sweep_spec.load(path))
    for task in p.tasks:
        assert task is not None
        cold = run_case(task, p.files.paths).row
        assert cold["fmu_loads"] == CASE_FMUS
        warm = table.set_index("key").loc[task.key]
        got = {k: task.key if k == "key" else warm[k] for k in cold}
        assert _same(_metrics(got), _metrics(cold)), task.key


def test_the_file_shipper_owns_the_workers_cache(tmp_path: Path) -> None:
    plant = fmu_dir() / "space_robot_plant.fmu"
    shipper = FileShipper({"p": (plant.name, plant.read_bytes())}, "test")
    worker = SimpleNamespace(local_directory=str(tmp_path / "worker"))
    cosim_log = logging.getLogger("cosim")
    shipper.setup(worker)
    try:
        assert shipper.paths["p"].read_bytes() == plant.read_bytes()
        assert shipper.cache is not None
        loaded = shipper.cache.get(shipper.paths["p"])
        assert shipper.cache.get(shipper.paths["p"]) is loaded and shipper.cache.loads == 1
        assert loaded.unzip_dir.is_dir()
        assert not cosim_log.propagate  # the worker's records go to the cases' rows only
    finally:
        shipper.teardown(worker)
    assert not loaded.unzip_dir.exists() and len(shipper.cache) == 0
    assert cosim_log.propagate


def test_a_rebuilt_fmu_changes_the_key_and_its_case_runs_again(cluster: dict[str, object],
                                                              tmp_path: Path) -> None:
    """The same description (GUID) in a file of other bytes: the case key changes, so a rerun
    runs the case again instead of reusing the old row."""
    plant = tmp_path / "fmus" / "space_robot_plant.fmu"
    plant.parent.mkdir()
    shutil.copy(fmu_dir() / "space_robot_plant.fmu", plant)
    path = _write(tmp_path, SIX_CASES.replace("[80.0, 100.0, 120.0]", "[100.0]")
                  .replace("num = 2", "num = 1"))
    out = tmp_path / "out"

    def sweep_again() -> pd.DataFrame:
        return run_sweep(path, out=out, scheduler=str(cluster["address"]), plant_fmu=plant,
                         progress=False, outputs=False)

    first = sweep_again()
    assert len(first) == 1 and first["status"].iloc[0] == "ok"
    pd.testing.assert_frame_equal(sweep_again(), first)        # the same file: not run again
    guid = read_model_description(str(plant)).guid
    with zipfile.ZipFile(plant, "a") as zf:                    # a harmless change of its bytes
        zf.writestr("documentation/rebuilt.txt", "same model, another file")
    assert read_model_description(str(plant)).guid == guid
    rebuilt = sweep_again()
    assert len(rebuilt) == 1 and rebuilt["key"].iloc[0] != first["key"].iloc[0]
    assert rebuilt["wall_time_s"].iloc[0] != first["wall_time_s"].iloc[0]   # it ran again
    assert _same(_metrics(rebuilt.drop(columns="key").iloc[0].to_dict()),
                 _metrics(first.drop(columns="key").iloc[0].to_dict()))
    files = json.loads((out / "manifest.json").read_text())["files"]
    assert {f["sha256"] for f in files if f["name"] == plant.name} == {
        hashlib.sha256(plant.read_bytes()).hexdigest()}


def test_interrupted_sweep_keeps_finished_cases_and_resumes(tmp_path: Path) -> None:
    """SIGINT to `cosim sweep` (its own LocalCluster): the finished cases are in cases.parquet,
    the manifest says interrupted, and the same command finishes the rest."""
    # cases of about 0.3 s each (the sweep takes seconds: SIGINT after the first finished case
    # comes well before the last)
    longer = ["path.individual_duration=3.0", "path.phase1_duration=3.0",
              "path.phase2_duration=1.5"]
    text = SIX_CASES.replace(json.dumps(SHORT), json.dumps(longer)).replace(
        "[80.0, 100.0, 120.0]", "[70.0, 80.0, 90.0, 100.0, 110.0]")
    path = _write(tmp_path, text)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cosim", "sweep", str(path), "--out", str(out),
           "--workers", "2", "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        _wait(lambda: any((out / "parts").glob("part-*.parquet")) or proc.poll() is not None,
              120, "a first finished case")
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        _stop([proc])
    assert proc.returncode == 130, err
    assert "interrupted" in err and "resume" in err
    kept = pd.read_parquet(out / "cases.parquet")
    assert 1 <= len(kept) < 10 and (kept["status"] == "ok").all()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    assert manifest["cases"]["pending"] == 10 - len(kept)
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    table = pd.read_parquet(out / "cases.parquet")
    assert len(table) == 10 and (table["status"] == "ok").all()
    again = table.set_index("key").loc[kept["key"], "wall_time_s"].to_numpy()
    np.testing.assert_array_equal(again, kept["wall_time_s"].to_numpy())


def test_plot_command_draws_a_map(six: dict[str, Path], tmp_path: Path) -> None:
    png = tmp_path / "map.png"
    assert main(["sweep", "--plot", str(six["out"]), "--x", "forward", "--y", "control.kp",
                 "--z", "E_abs_ratio", "--mark", "0,100", "--out", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    line = tmp_path / "line.png"
    assert main(["sweep", "--plot", str(six["out"]), "--x", "control.kp",
                 "--z", "tau_sq_ratio", "--out", str(line)]) == 0
    assert line.exists()
    assert main(["sweep", "--plot", str(six["out"]), "--x", "forward", "--z", "nope",
                 "--out", str(line)]) == 2


# ---- sweep files ----------------------------------------------------------------------------

def test_designs_grid_zip_random_and_what_a_case_sets(tmp_path: Path) -> None:
    text = f"""
[sweep]
scenario = "{PAPER}"
[axes.up]
shift = ["target.center[3]", "target.grasp_point_arm1[3]", "target.grasp_point_arm2[3]"]
[axes.damping]
param = "kd"
phase = 2
run = "coordinated"
[axes.ctrl2]
controller = 2
[[study]]
name = "a"
grid.up = {{ start = -0.1, stop = 0.1, num = 3 }}
zip."control.kp" = [50.0, 60.0]
zip."target.grasp_point_arm2[2]" = [-0.25, -0.3]
[[study]]
name = "b"
random.n = 4
random.seed = 3
random.axes."control.kd" = {{ normal = [20.0, 5.0], bounds = [18.0, 22.0] }}
random.axes.damping = {{ uniform = [1.0, 2.0] }}
grid.ctrl2 = ["torque_optimal_controller"]
"""
    spec = sweep_spec.load(_write(tmp_path, text))
    cases = spec.cases()
    assert [c.id for c in cases][:2] == ["a-0001", "a-0002"] and len(cases) == 10
    assert [c.values["up"] for c in cases[:6]] == [-0.1, -0.1, 0.0, 0.0, 0.1, 0.1]
    assert [c.values["control.kp"] for c in cases[:4]] == [50.0, 60.0, 50.0, 60.0]
    r = spec.resolve(cases[1])
    t = r.scenario.data["target"]
    assert t["center"] == [1.9, 0.0, -0.1] and t["grasp_point_arm1"] == [1.75, 0.2, -0.1]
    assert t["grasp_point_arm2"] == [1.75, -0.3, -0.1] and r.scenario.kp == 60.0
    kd = [c.values["control.kd"] for c in cases[6:]]
    assert all(18.0 <= v <= 22.0 for v in kd) and len(set(kd)) == 4
    assert kd == [c.values["control.kd"] for c in sweep_spec.load(tmp_path / "sweep.toml")
                  .cases()[6:]]                                   # seeded: the same again
    rb = spec.resolve(cases[6])
    assert rb.phase_parameters["individual"] == {}
    assert 1 <= rb.phase_parameters["coordinated"][2]["kd"] <= 2
    assert rb.controllers == {r: {2: "torque_optimal_controller"}
                              for r in ("individual", "coordinated")}


BASE = f'[sweep]\nscenario = "{PAPER}"\n'


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (BASE + 'colour = "red"\n[[study]]\ngrid."control.kp" = [1.0]',
         "unknown key(s) ['sweep.colour']"),
        (BASE + "[[study]]\ngrid.\"control.kq\" = [1.0]", "control.kq: unknown key"),
        (BASE + "[[study]]\ngrid.\"control.kp\" = ['high']",
         "study[1].grid.control.kp.values[1] must be a finite number"),
        (BASE + "[[study]]\ngrid.\"control.kp\" = { start = 1.0, stop = 2.0 }",
         "missing ['num']"),
        (BASE + "[[study]]\ngrid.\"control.kp\" = { start = 1.0, stop = 2.0, num = 0 }",
         "study[1].grid.control.kp.num must be an integer >= 1"),
        (BASE + "[[study]]\nzip.\"control.kp\" = [1.0, 2.0]\nzip.\"control.kd\" = [1.0]",
         "study[1].zip: the lists have different lengths"),
        (BASE + "[[study]]\nrandom.n = 2\nrandom.axes.\"control.kp\" = { uniform = [2.0] }",
         "study[1].random.axes.control.kp.uniform must be a list of 2 numbers"),
        (BASE + "[axes.x]\nkey = \"control.kp\"\nshift = [\"control.kd\"]\n[[study]]\n"
         "grid.x = [1.0]", "axes.x needs exactly one of"),
        (BASE + "[axes.x]\nshift = [\"target.center[4]\"]\n[[study]]\ngrid.x = [1.0]",
         "has no element 4"),
        (BASE + "[axes.x]\nkey = \"control.kp\"\n[[study]]\ngrid.\"control.kd\" = [1.0]",
         "axes ['x'] are defined but no study varies them"),
        (BASE + "runs = [\"fast\"]\n[[study]]\ngrid.\"control.kp\" = [1.0]",
         "sweep.runs: the scenario has no run(s) ['fast']"),
        (BASE + "set = [\"control.kp=-1.0\"]\n[[study]]\ngrid.\"control.kd\" = [1.0]",
         "control.kp must not be negative"),
        (BASE + "[[study]]\ngrid.\"control.kp\" = [1.0]\n[[map]]\nstudy = \"study1\"\n"
         "x = \"control.kd\"\nz = \"E_abs_ratio\"\nfile = \"m.png\"",
         "map[1].x: study 'study1' varies no axis 'control.kd'"),
        (BASE, "the file needs at least one [[study]]"),
        (BASE + "[axes.g]\nparam = \"kd\"\nrun = \"fast\"\n[[study]]\ngrid.g = [1.0]",
         "axes.g.run: 'fast' is not one of sweep.runs"),
    ],
)
def test_bad_sweep_files_are_refused_with_a_one_line_message(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(SweepError) as err:
        sweep_spec.load(path)
    assert message in str(err.value)
    assert main(["sweep", str(path)]) == 2
    out = capsys.readouterr().err
    assert out.startswith("cosim: error: ") and message in out and out.count("\n") == 1


def test_a_parameter_no_controller_has_is_refused_before_any_case_runs(tmp_path: Path) -> None:
    text = BASE + "[axes.g]\nparam = \"no_such_gain\"\nphase = 1\n[[study]]\ngrid.g = [1.0]"
    with pytest.raises(SweepError, match=r"run individual, phase 1: rac_controller.fmu has no "
                       r"parameter\(s\) \['no_such_gain'\]"):
        run_sweep(_write(tmp_path, text), out=tmp_path / "out", progress=False)
    assert not (tmp_path / "out" / "cases.parquet").exists()


def test_interrupt_is_reported_with_the_finished_table() -> None:
    err = SweepInterrupted(pd.DataFrame({"status": ["ok"]}), {"pending": 3, "total": 4})
    assert isinstance(err, KeyboardInterrupt) and "3 of 4" in str(err)


# ---- the claim map --------------------------------------------------------------------------

def test_claim_map_is_committed_and_its_report_section_is_in_step() -> None:
    spec = sweep_spec.load(ROOT / "scenarios" / "claim_map.toml")
    table = pd.read_csv(RESULTS / "claim_map" / "cases.csv")
    assert list(table["case_id"]) == [c.id for c in spec.cases()]
    ref = table[(table["study"] == "plane") & (table["forward"] == 0) & (table["sideways"] == 0)]
    committed = pd.read_csv(RESULTS / "summary.csv").set_index(["run", "phase"])
    paper_ratio = (committed.loc[("coordinated", "all"), "E_abs_J"]
                   / committed.loc[("individual", "all"), "E_abs_J"])
    assert ref["E_abs_ratio"].iloc[0] == pytest.approx(paper_ratio, rel=1e-5)
    for png in ("energy_ratio.png", "below_fraction.png", "vertical.png"):
        assert (RESULTS / "claim_map" / png).exists()
    report = (RESULTS / "REPORT.md").read_text()
    section = claim_map_section(table)
    assert section.startswith(SECTION_TITLE)
    assert section in report


def test_the_readme_example_is_a_valid_sweep_file(tmp_path: Path) -> None:
    readme = (ROOT / "README.md").read_text()
    part = readme[readme.index("## Parameter sweeps on Dask"):]
    block = part[part.index("```toml\n") + 8:part.index("\n```", part.index("```toml"))]
    text = block.replace('scenario = "paper_scenario.toml"', f'scenario = "{PAPER}"')
    spec = sweep_spec.load(_write(tmp_path, text))
    assert [s.name for s in spec.studies] == ["reach", "damping"]
    assert len(spec.cases()) == 5 * 2 + 2 * 10
    assert spec.maps[0].z == "E_abs_ratio"


def test_a_case_computes_only_what_its_kept_metrics_need(tmp_path: Path) -> None:
    """With metric patterns, the summary's reductions and the derived metrics nobody keeps are
    not computed; what is kept is the same, bit for bit, as with every metric (the warnings
    aside: the summary's limits line comes with its reductions)."""
    path = _write(tmp_path, SIX_CASES.replace("[80.0, 100.0, 120.0]", "[100.0]")
                  .replace("num = 2", "num = 1"))
    task = sweep.plan(sweep_spec.load(path)).tasks[0]
    files = sweep.plan(sweep_spec.load(path)).files.paths
    assert task is not None
    def row_of(t: sweep_case.CaseTask) -> dict[str, object]:
        row = _metrics(run_case(t, files).row)
        return {k: v for k, v in row.items() if k not in ("warnings", "first_warning")}

    full = row_of(task)
    for patterns in [("E_abs_ratio", "*.all.E_abs_J"),
                     ("coordinated.phase1.max_e_err_m", "phase1_below_fraction"),
                     ("*.all.rw_y_tau_sq_int_N2m2s", "arm2_approach_m")]:
        row = row_of(dataclasses.replace(task, metrics=patterns))
        kept = {k: v for k, v in full.items() if k not in row}
        assert row.keys() <= full.keys() and kept, patterns
        assert _same(row, {k: full[k] for k in row}), patterns
    # unkept: no reductions (NaN, not computed), no wheels, no torque comparison
    res = master.run(scenario.load(PAPER, SHORT), "individual", progress=False, validate=False)
    none = sweep_case.run_metrics(res, lambda name: False)
    assert np.isnan(none["individual.all.peak_tau_norm_Nm"])
    assert not any("rw_" in k for k in none) and none["individual.all.E_abs_J"] > 0
    every = sweep_case.run_metrics(res)
    assert every["individual.all.peak_tau_norm_Nm"] > 0
    assert "individual.all.rw_x_tau_sq_int_N2m2s" in every
