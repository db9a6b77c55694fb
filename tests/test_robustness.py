"""``cosim run`` as a hostile user drives it (issue 9, items 1, 3, 5 and 6): every bad input is
refused before anything runs, with one line ``cosim: error: ...`` and no traceback; a run that
fails or is interrupted keeps the runs that completed and leaves what it computed; a results
folder always holds the files of one invocation, listed in its manifest. Each case runs the
command in a subprocess, on runs of 50 ms."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from conftest import PAPER, ScenarioWriter, counting

from cosim import checks, jobs, tables
from cosim.cli import main
from cosim.jobs import write_run
from cosim.master import RunResult
from cosim.paths import ROOT, SCENARIOS, fmu_dir

SHORT = ["--set", "path.individual_duration=0.05", "--set", "path.phase1_duration=0.05",
         "--set", "path.phase2_duration=0.05", "--no-progress", "--no-viewer"]
FAST = [*SHORT, "--no-validate"]  # the built FMUs validate (tests/test_fmu_packaging.py)


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}


def cosim(*args: str | Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cosim", "run", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=_env())


def one_error(p: subprocess.CompletedProcess[str], code: int, *phrases: str) -> str:
    """The one ``cosim: error:`` line of a command that exited with ``code``; it holds every
    phrase, and nothing is a traceback."""
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("cosim: error: ")]
    assert p.returncode == code, p.stderr
    assert len(errors) == 1, p.stderr
    assert "Traceback" not in p.stderr + p.stdout
    assert "fmi2Terminate" not in p.stderr + p.stdout  # no terminate in the Error state
    for phrase in phrases:
        assert phrase in errors[0]
    return errors[0]


def snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def manifest(d: Path) -> dict[str, Any]:
    return json.loads((d / "manifest.json").read_text())


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def assert_one_invocation(d: Path, foreign: set[str] = frozenset()) -> dict[str, Any]:
    """The folder holds exactly the files its manifest lists (and ``foreign`` ones that no
    invocation wrote), each with the listed hash; no staging folder is left beside it."""
    m = manifest(d)
    assert set(os.listdir(d)) == {*m["files"], "manifest.json", *foreign}
    for name, digest in m["files"].items():
        assert sha256(d / name) == digest, name
    assert not [p for p in d.parent.iterdir() if ".staging-" in p.name]
    return m


@pytest.fixture(scope="module")
def earlier(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with a complete invocation of both reference runs."""
    out = tmp_path_factory.mktemp("earlier") / "results"
    p = cosim("--out", out, *FAST)
    assert p.returncode == 0, p.stderr
    return out


# ---- item 1: a failure at the start of a phase, or later, loses nothing ------------------------

@pytest.mark.parametrize(("param", "phrase"), [
    ("1:kp=-1", "phase 1 (individual): rac_controller.fmu rejects its parameters: kp (-1)"),
    ("kd=abc", "'kd' is Real, so its value must be a Real number, not 'abc'"),
    ("hand1.link=nosuchlink", "no link named 'nosuchlink'"),
    ("2:phase=5", "phase 2 (phase2): torque_optimal_controller.fmu rejects its parameters: "
                  "phase must be 1 or 2, got 5"),
])
def test_a_bad_controller_parameter_is_refused_before_any_run(earlier: Path, param: str,
                                                              phrase: str) -> None:
    """Found by the dry pass before the first step, even for the second run's phase 2: one
    line (the FMU's own message in it), and the earlier folder untouched."""
    before = snapshot(earlier)
    p = cosim("--out", earlier, *FAST, "--param", param)
    one_error(p, 2, phrase)
    assert "[ERROR]" not in p.stdout and "steps" not in p.stdout  # nothing ran
    assert snapshot(earlier) == before


def test_a_failing_run_keeps_the_completed_one_and_names_the_torque(tmp_path: Path) -> None:
    """Phase 2 of the coordinated run diverges (kp = 1e9 at 1 ms): the individual run is
    written as usual, the coordinated one as .failed.csv with its rows and the reason, and the
    message gives the torque norm over the failed step."""
    out = tmp_path / "results"
    p = cosim("--out", out, *FAST, "--param", "2:kp=1e9", "--param", "2:kd=1e5")
    line = one_error(p, 1, "run 'coordinated' failed at t=0.05", "fmi2DoStep",
                     "|tau| over the failed step:", "coordinated.failed.csv")
    assert float(line.split("failed step: ")[1].split(" N m")[0]) > 1e6
    m = assert_one_invocation(out)
    files = set(m["files"])
    assert {"individual.csv", "individual.phases.csv", "individual.columns.json",
            "coordinated.failed.csv", "coordinated.failed.phases.csv", "summary.csv",
            "summary.md"} <= files
    assert "coordinated.csv" not in files and "REPORT.md" not in files
    # the paper's Fig. 2, drawn with the individual run's figures, goes with the other ones
    assert "individual.snapshots.png" in files and not list(out.glob("fig*.png"))
    assert pd.read_csv(out / "individual.csv")["time"].iloc[-1] == pytest.approx(0.05)
    assert set(pd.read_csv(out / "summary.csv")["run"]) == {"individual"}
    failed = pd.read_csv(out / "coordinated.failed.csv")
    assert set(failed["phase"]) == {1, 2} and failed["time"].iloc[-1] >= 0.05
    phases = pd.read_csv(out / "coordinated.failed.phases.csv")
    assert list(phases["end_reason"]) == ["duration", "failed"]
    assert phases["status"][0].startswith("failed: space_robot_plant.fmu: fmi2DoStep")
    assert m["status"] == "failed" and m["error"] in line
    assert [r["status"][:6] for r in m["runs"]] == ["ok", "failed"]


def test_a_failed_run_without_rows_leaves_a_header_and_its_reason(tmp_path: Path) -> None:
    """A run that failed before its first row: the .failed.csv is the table's header."""
    res = RunResult("x", pd.DataFrame(columns=["time", "phase", "tau[1]"]), [],
                    status="failed: the plant rejected its first step")
    write_run(res, tmp_path, 10, failed=True)
    assert (tmp_path / "x.failed.csv").read_text() == "time,phase,tau[1]\n"
    phases = pd.read_csv(tmp_path / "x.failed.phases.csv")
    assert list(phases["status"]) == ["failed: the plant rejected its first step"]


# ---- item 3: one invocation, one consistent folder ---------------------------------------------

def test_an_invocation_replaces_every_file_of_the_one_before(tmp_path: Path) -> None:
    """`cosim run --run individual` after a run of both: the coordinated run's files, REPORT.md
    and the paper's figures are gone, a file no invocation wrote stays, and the manifest
    records the overrides, the scenario and the FMUs."""
    out = tmp_path / "results"
    assert cosim("--out", out, *FAST).returncode == 0
    assert {"REPORT.md", "coordinated.csv", "fig4_torque.png"} <= set(os.listdir(out))
    (out / "notes.txt").write_text("mine\n")
    p = cosim("--out", out, *FAST, "--run", "individual", "--set", "control.kp=50",
              "--param", "1:kd=15")
    assert p.returncode == 0, p.stderr
    m = assert_one_invocation(out, {"notes.txt"})
    assert not [f for f in m["files"] if f.startswith(("coordinated", "REPORT", "fig"))]
    assert (out / "notes.txt").read_text() == "mine\n"
    assert m["status"] == "ok" and [(r["name"], r["status"]) for r in m["runs"]] == [
        ("individual", "ok")]
    assert m["command"]["set"][-1] == "control.kp=50" and m["command"]["param"] == ["1:kd=15"]
    assert m["scenario"]["sha256"] == sha256(PAPER)
    assert m["scenario"]["values"]["control"]["kp"] == 50
    assert m["plan"]["individual"][0]["parameters"] == {"kd": 15}
    plant = m["fmus"][0]
    assert plant["sha256"] == sha256(fmu_dir() / "space_robot_plant.fmu")
    assert plant["guid"].startswith("{") and m["software"]["version"]
    assert set(pd.read_csv(out / "summary.csv")["run"]) == {"individual"}


def test_two_invocations_into_one_folder_never_mix(tmp_path: Path) -> None:
    """Two concurrent invocations with different gains: afterwards every file in the folder
    is one invocation's (REPORT.md and summary.csv among them), as its manifest lists."""
    out = tmp_path / "results"
    procs = [subprocess.Popen([sys.executable, "-m", "cosim", "run", "--out", str(out), *FAST,
                               "--set", f"control.kp={kp}"], env=_env(),
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
             for kp in (50, 60)]
    for proc in procs:
        assert proc.wait(timeout=300) == 0, proc.stderr.read() if proc.stderr else ""
    m = assert_one_invocation(out)
    assert {"REPORT.md", "summary.csv", "individual.csv", "coordinated.csv"} <= set(m["files"])
    assert m["scenario"]["values"]["control"]["kp"] in (50, 60)


def test_sigint_ends_the_run_keeps_the_completed_one_and_exits_130(tmp_path: Path) -> None:
    """SIGINT during the second run: the current step ends, the first run is written, the
    second leaves what it computed, exit status 130."""
    out = tmp_path / "results"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim", "run", "--out", str(out), "--no-viewer", "--no-validate",
         "--set", "path.individual_duration=0.05", "--set", "path.phase1_duration=60"],
        env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stderr is not None
    seen = b""
    while b"coordinated:" not in seen:  # its progress bar: the second run has started
        chunk = os.read(proc.stderr.fileno(), 4096)
        assert chunk, seen.decode()
        seen += chunk
    time.sleep(1.0)  # some steps into it
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    p = subprocess.CompletedProcess(proc.args, proc.returncode, stdout.decode(),
                                    (seen + stderr).decode())
    one_error(p, 130, "run 'coordinated' interrupted at t=", "SIGINT", "coordinated.failed.csv")
    m = assert_one_invocation(out)
    assert m["status"] == "interrupted"
    assert [r["status"] for r in m["runs"]] == ["ok", "interrupted: SIGINT"]
    assert "individual.csv" in m["files"] and "coordinated.csv" not in m["files"]
    phases = pd.read_csv(out / "coordinated.failed.phases.csv")
    assert list(phases["end_reason"]) == ["interrupted"]
    assert len(pd.read_csv(out / "coordinated.failed.csv")) > 1


@pytest.mark.parametrize("where", ["a file", "under a file", "/proc"])
def test_a_results_folder_that_cannot_be_written_is_refused_first(tmp_path: Path,
                                                                  where: str) -> None:
    """Checked before anything else: the folder's message comes even with another bad
    input, and nothing runs."""
    f = tmp_path / "f"
    f.write_text("x\n")
    out = {"a file": f, "under a file": f / "sub", "/proc": Path("/proc/cosim-results")}[where]
    p = cosim("--out", out, *FAST, "--param", "2:phase=5")
    one_error(p, 2, f"results folder {out}")
    assert f.read_text() == "x\n" and "steps" not in p.stdout


def test_a_full_disk_while_writing_leaves_the_folder_as_it_was(
        earlier: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """ENOSPC while the results are written (in process: the writing fails after the first
    file): the staging folder is removed and the folder keeps the invocation before."""
    before = snapshot(earlier)

    def full(outcome: Any, folder: Path, *args: Any) -> None:
        (folder / "individual.csv").write_text("half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(folder / "summary.csv"))

    monkeypatch.setattr(jobs, "_write_all", full)
    assert main(["run", "--out", str(earlier), *FAST, "--run", "individual"]) == 1
    err = capsys.readouterr().err
    assert err.count("cosim: error: ") == 1 and "No space left on device" in err
    assert f"{earlier} is unchanged" in err
    assert snapshot(earlier) == before
    assert not [p for p in earlier.parent.iterdir() if ".staging-" in p.name]


# ---- item 5: silent acceptance and rounding ----------------------------------------------------

@pytest.mark.parametrize(("args", "phrase"), [
    (["--param", "kp=true"], "'kp' is Real, so its value must be a Real number, not True"),
    (["--param", "2:phase=1.5"], "'phase' is Integer, so its value must be an Integer"),
    (["--param", "3:kp=1"], "--param for phase 3, which no run has (individual 1 phase, "
                            "coordinated 2 phases)"),
    (["--controller", "3=rac_controller"], "--controller for phase 3, which no run has"),
    (["--output-interval", "0"], "--output-interval 0 s must be a positive multiple of the "
                                 "period 0.001 s"),
    (["--output-interval", "-1"], "--output-interval -1 s must be a positive multiple"),
    (["--output-interval", "inf"], "--output-interval inf s must be a positive multiple"),
    (["--output-interval", "0.0005"], "--output-interval 0.0005 s must be a positive multiple"),
    (["--set", "control.period=0.02"], "phase 1 (individual): the period 0.02 s does not divide "
                                       "the duration 0.05 s (2.5 periods)"),
])
def test_silent_acceptance_and_rounding_are_errors(earlier: Path, args: list[str],
                                                   phrase: str) -> None:
    before = snapshot(earlier)
    one_error(cosim("--out", earlier, *FAST, *args), 2, phrase)
    assert snapshot(earlier) == before


def test_a_text_file_renamed_fmu_is_one_line(earlier: Path, tmp_path: Path) -> None:
    text = tmp_path / "controller.fmu"
    text.write_text("not an FMU\n")
    for option in ("--controller", "--plant"):
        one_error(cosim("--out", earlier, *SHORT, option, text), 2, f"{text} is not an FMU")


def test_a_period_of_1e_7_s_is_refused_before_allocating(
        earlier: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """9 s and 21 s at 1e-7 s: 3e8 rows of 218 numbers, 524 GB, more than the memory limit, so
    the tables would go to disk: refused with the numbers where the disk has 60 GB free (in
    process, the free space stubbed: the test does not depend on this machine's disk)."""
    before = snapshot(earlier)
    monkeypatch.setattr(checks, "free_bytes", lambda folder: 60 * 10**9)
    monkeypatch.setenv(tables.LIMIT_VARIABLE, "1GB")
    assert main(["run", "--out", str(earlier), "--no-progress", "--no-validate", "--no-viewer",
                 "--set", "control.period=1e-7"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("cosim: error:")]
    assert len(err) == 1
    assert f"results folder {earlier}: the invocation needs about 524 GB" in err[0]
    assert "result tables beyond the memory limit (COSIM_TABLE_MEMORY_LIMIT) 524 GB" in err[0]
    assert "which has 60 GB (60000000000 bytes) free" in err[0]
    assert snapshot(earlier) == before


# ---- item 6: a target out of reach, a plant of another robot ----------------------------------

def test_a_grasp_point_out_of_reach_is_refused_with_the_distance_and_the_reach(
        earlier: Path) -> None:
    p = cosim("--out", earlier, *FAST, "--set", "target.center=[3.05, 0.0, 0.0]",
              "--set", "target.grasp_point_arm1=[2.85, 0.2, 0.0]",
              "--set", "target.grasp_point_arm2=[2.85, -0.2, 0.0]")
    one_error(p, 2, "grasp point 1 at (2.85, 0.2, 0) m is 2.351 m from arm1_joint1, beyond the "
                    "reach of hand 1 (arm1_hand): 1.75 m")


def test_a_plant_of_another_robot_with_the_default_controllers_is_refused(
        earlier: Path, tmp_path: Path, write_scenario: ScenarioWriter) -> None:
    """The plant carries a robot whose upper arms are 0.1 m longer; the default controllers
    carry the paper's: refused, naming model.urdf (the deliberate way to give a controller
    another model)."""
    urdf = (SCENARIOS / "dual_arm_space_robot.urdf").read_text()
    other = urdf.replace('<origin xyz="0.7 0 0" rpy="0 0 0"/>',
                         '<origin xyz="0.8 0 0" rpy="0 0 0"/>')
    assert other != urdf
    scn = write_scenario(PAPER.read_text().replace("dual_arm_space_robot.urdf", "other.urdf"),
                         "other.toml")
    (scn.parent / "other.urdf").write_text(other)
    plant = tmp_path / "other_robot.fmu"
    with zipfile.ZipFile(fmu_dir() / "space_robot_plant.fmu") as zin, \
            zipfile.ZipFile(plant, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, other if item.filename == "resources/robot.urdf" else data)
    p = cosim("--out", earlier, *FAST, "--scenario", scn, "--plant", plant)
    one_error(p, 2, "phase 1 (individual): rac_controller.fmu carries another robot model",
              "other_robot.fmu", "--param model.urdf=FILE")


# ---- item 3 for an SSP: cosim run FILE.ssp is checked as cosim run SCENARIO is ---------------

def _edited(ssp: Path, out: Path, member: str, old: str, new: str) -> Path:
    """A copy of an SSP archive with one text replaced in one of its files."""
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == member:
                text = data.decode()
                assert old in text, (member, old)
                data = text.replace(old, new, 1).encode()
            zout.writestr(item, data)
    return out


def _ssv_value(name: str, value: str) -> str:
    return f'<ssv:Parameter name="{name}">\n      <ssv:Real value="{value}"'


@pytest.fixture(scope="module")
def short_ssp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The individual run (50 ms) as an SSP archive."""
    ssp = tmp_path_factory.mktemp("ssp") / "individual.ssp"
    p = subprocess.run([sys.executable, "-m", "cosim", "export-ssp", "individual", "--out",
                        str(ssp), "--set", "path.individual_duration=0.05"],
                       capture_output=True, text=True, timeout=300, env=_env())
    assert p.returncode == 0, p.stderr
    return ssp


@pytest.fixture(scope="module")
def ssp_earlier(short_ssp: Path) -> Path:
    """A folder with a complete run of the SSP."""
    out = short_ssp.parent / "results"
    p = cosim(short_ssp, "--out", out, "--no-progress", "--no-validate")
    assert p.returncode == 0, p.stderr
    return out


@pytest.mark.parametrize(("member", "name", "value", "phrase"), [
    ("resources/controller.ssv", "kp", "-1",
     "phase 1 (individual): rac_controller.fmu rejects its parameters: kp (-1)"),
    ("resources/controller.ssv", "goal1.r[1]", "2.85",
     "the goal of hand 1 (goal1.r) at (2.85, 0.2, 0) m is 2.351 m from arm1_joint1, beyond the "
     "reach of hand 1 (arm1_hand): 1.75 m"),
    ("resources/plant.ssv", "grasp2.r_start[1]", "2.85",
     "grasp point 2 at (2.85, -0.2, 0) m is 2.351 m from arm2_joint1, beyond the reach of "
     "hand 2 (arm2_hand): 1.75 m"),
])
def test_an_ssp_with_a_bad_value_is_refused_before_it_runs(
        short_ssp: Path, ssp_earlier: Path, tmp_path: Path, member: str, name: str, value: str,
        phrase: str) -> None:
    """The dry pass initialises the archive's plant and controller with its values, the reach
    check takes its grasp points and goals: one line, nothing run, the folder as it was."""
    old = _ssv_value(name, "100.0" if name == "kp" else "1.75")
    bad = _edited(short_ssp, tmp_path / "bad.ssp", member, old, _ssv_value(name, value))
    before = snapshot(ssp_earlier)
    p = cosim(bad, "--out", ssp_earlier, "--no-progress", "--no-validate")
    one_error(p, 2, phrase)
    assert "steps" not in p.stdout and snapshot(ssp_earlier) == before


@pytest.mark.parametrize(("args", "phrase"), [
    (["--step", "0.0007"], "phase 1 (individual): the period 0.0007 s does not divide the "
                           "duration 0.05 s (71.4286 periods)"),
    (["--output-interval", "0.0015"], "--output-interval 0.0015 s must be a positive multiple "
                                      "of the period 0.001 s"),
])
def test_an_ssp_run_checks_its_timing(short_ssp: Path, ssp_earlier: Path, args: list[str],
                                      phrase: str) -> None:
    before = snapshot(ssp_earlier)
    one_error(cosim(short_ssp, "--out", ssp_earlier, "--no-progress", *args), 2, phrase)
    assert snapshot(ssp_earlier) == before


def test_an_ssp_run_checks_its_results_folder_and_its_space(
        short_ssp: Path, ssp_earlier: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """A folder under a file is refused first; a file system without room for the results (a
    step of 1e-8 s keeps 5e6 rows of 218 numbers, 8.7 GB, on disk; stubbed: 1 GB free) next."""
    f = tmp_path / "f"
    f.write_text("x\n")
    one_error(cosim(short_ssp, "--out", f / "sub", "--no-progress"), 2,
              f"results folder {f / 'sub'} is under {f}, which is a file")
    before = snapshot(ssp_earlier)
    monkeypatch.setattr(checks, "free_bytes", lambda folder: 10**9)
    monkeypatch.setenv(tables.LIMIT_VARIABLE, "100MB")
    assert main(["run", str(short_ssp), "--out", str(ssp_earlier), "--step", "1e-8",
                 "--no-progress", "--no-validate"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("cosim: error:")]
    assert len(err) == 1 and f"results folder {ssp_earlier}: the invocation needs about" in err[0]
    assert "result tables beyond the memory limit" in err[0] and "1 GB (1000000000 bytes) free" \
        in err[0]
    assert snapshot(ssp_earlier) == before


def test_an_ssp_runs_table_beyond_the_memory_limit_goes_to_disk(
        short_ssp: Path, ssp_earlier: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The same CSV, byte for byte, from a table on disk."""
    monkeypatch.setenv(tables.LIMIT_VARIABLE, "1kB")
    made: list[tuple[int, int]] = []
    monkeypatch.setattr(tables, "file_array", counting(made))
    out = tmp_path / "results"
    assert main(["run", str(short_ssp), "--out", str(out), "--no-progress", "--no-validate"]) == 0
    assert len(made) == 2
    assert (out / "individual.csv").read_bytes() == (ssp_earlier / "individual.csv").read_bytes()
