"""The results written by worker processes while the next run simulates (cosim.background,
cosim.jobs): the same files, byte for byte, as when everything is written in one process; a
failure in a worker is the one error of the invocation and publishes nothing; the workers
ignore SIGINT (the master decides)."""

from __future__ import annotations

import errno
import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from cosim import jobs
from cosim.background import ENV, Background
from cosim.cli import main

SHORT = ["--set", "path.individual_duration=0.05", "--set", "path.phase1_duration=0.05",
         "--set", "path.phase2_duration=0.05", "--no-progress", "--no-validate"]


#: Columns that time the runs (wall clock), different in every invocation.
TIMES = {"wall_time", "fmu_time", "wall_time_s", "fmu_time_s"}


def _files(d: Path) -> dict[str, bytes]:
    """The bytes of the run tables and figures (the viewers' hold plotly's random ids)."""
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())
            if p.suffix in (".csv", ".png", ".json") and p.name != "manifest.json"
            and not p.name.endswith("phases.csv") and p.name != "summary.csv"}


def _untimed(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path)
    return df.drop(columns=[c for c in df.columns if c in TIMES])


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_workers_write_the_same_files_as_one_process(tmp_path: Path, method: str,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """Forked workers (Linux) and spawned ones (how Windows and macOS start them: the tasks
    reach them pickled, by reference to module functions) write what one process writes."""
    monkeypatch.setenv(ENV, method)
    assert main(["run", "--out", str(tmp_path / "bg"), *SHORT]) == 0
    monkeypatch.setenv(ENV, "0")
    assert main(["run", "--out", str(tmp_path / "one"), *SHORT]) == 0
    bg, one = tmp_path / "bg", tmp_path / "one"
    assert sorted(os.listdir(bg)) == sorted(os.listdir(one))
    files = _files(bg)
    assert {"individual.csv", "coordinated.snapshots.png", "fig4_torque.png",
            "coordinated.columns.json"} <= set(files)
    assert [n for n, b in files.items() if (one / n).read_bytes() != b] == []
    for name in ("summary.csv", "individual.phases.csv", "coordinated.phases.csv"):
        pd.testing.assert_frame_equal(_untimed(bg / name), _untimed(one / name))
    report = [(d / "REPORT.md").read_text().splitlines() for d in (bg, one)]
    assert [ln for ln in report[0] if not ln.startswith("|")] == \
        [ln for ln in report[1] if not ln.startswith("|")]
    assert sorted(p.name for p in bg.glob("*.html")) == ["coordinated.html", "individual.html"]


def test_fig2_is_the_individual_snapshot_figure_under_the_paper_title(tmp_path: Path) -> None:
    """Drawn once, in the worker that draws the individual run's figures: the same pixels
    but for the title band at the top."""
    assert main(["run", "--out", str(tmp_path), *SHORT, "--no-viewer"]) == 0
    run, fig2 = (np.asarray(Image.open(tmp_path / n).convert("RGB")).astype(int)
                 for n in ("individual.snapshots.png", "fig2_individual.png"))
    assert run.shape == fig2.shape
    rows = np.flatnonzero(np.abs(run - fig2).max(axis=(1, 2)))
    assert len(rows) > 5 and rows.max() < 0.08 * run.shape[0]  # the titles differ, only they
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert {"individual.snapshots.png", "fig2_individual.png"} <= set(m["files"])


def _full_disk(*args: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "coordinated.snapshots.png")


def test_a_failure_in_a_worker_is_the_one_error_and_publishes_nothing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "results"
    monkeypatch.setattr(jobs, "_run_figures", _full_disk)  # forked workers inherit it
    assert main(["run", "--out", str(out), *SHORT, "--no-viewer"]) == 1
    err = capsys.readouterr().err
    errors = [ln for ln in err.splitlines() if ln.startswith("cosim: error: ")]
    assert len(errors) == 1, err
    assert "No space left on device" in errors[0] and f"{out} is unchanged" in errors[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if ".staging-" in p.name]


def _raise_value_error() -> None:
    raise ValueError("drawing failed")


def _pid_file(path: Path) -> None:
    path.write_text(str(os.getpid()))


def _pid_sleep_touch(folder: Path) -> None:
    (folder / "pid").write_text(str(os.getpid()))
    time.sleep(1.0)
    (folder / "done").write_text("done")


def test_tasks_run_in_other_processes_and_their_errors_reach_wait(tmp_path: Path) -> None:
    from functools import partial

    with Background() as bg:
        assert not bg.in_place
        bg.submit(partial(_pid_file, tmp_path / "pid"))
        bg.submit(_raise_value_error)
        with pytest.raises(ValueError, match="drawing failed"):
            bg.wait()
    assert int((tmp_path / "pid").read_text()) != os.getpid()


def test_workers_ignore_sigint(tmp_path: Path) -> None:
    """SIGINT (Ctrl-C reaches the whole process group) does not stop a worker's task."""
    from functools import partial

    with Background() as bg:
        bg.submit(partial(_pid_sleep_touch, tmp_path))
        for _ in range(100):  # at most 10 s for the worker to start
            if (tmp_path / "pid").exists() and (tmp_path / "pid").read_text():
                break
            time.sleep(0.1)
        os.kill(int((tmp_path / "pid").read_text()), signal.SIGINT)
        bg.wait()
    assert (tmp_path / "done").read_text() == "done"


def test_a_bad_setting_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ENV, "threads")
    with pytest.raises(ValueError, match="COSIM_BACKGROUND='threads': give 0"):
        Background()


def test_in_place_without_workers(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from functools import partial

    monkeypatch.setenv(ENV, "0")
    with Background() as bg:
        assert bg.in_place
        bg.submit(partial(_pid_file, tmp_path / "pid"))
        assert int((tmp_path / "pid").read_text()) == os.getpid()  # already done
        bg.wait()


def test_a_big_table_is_not_sent_to_the_workers(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each task that draws a run gets a copy of its table: beyond 1/16 of the memory limit, or
    on disk, the run's tasks stay in the master's process (the limit holds)."""
    from cosim.master import RunResult
    from cosim.tables import LIMIT_VARIABLE

    table = pd.DataFrame(np.zeros((1000, 10)))  # 80 kB
    res = RunResult("r", table, [])
    monkeypatch.setenv(LIMIT_VARIABLE, str(16 * 80_000))
    assert not jobs._here([res])
    monkeypatch.setenv(LIMIT_VARIABLE, str(16 * 80_000 - 1))
    assert jobs._here([res])
    monkeypatch.setenv(LIMIT_VARIABLE, "1GB")
    assert jobs._here([RunResult("r", table, [], meta={"table_on_disk": True})])
    assert jobs._here([res, res]) is False


def _interrupt(*args: object) -> None:
    raise KeyboardInterrupt


def test_sigint_while_a_run_is_written_keeps_it_completed(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """SIGINT while a completed run's files are written in the master (here: its figures, with
    the writing in place): exit 130, the run stays completed with its table, later runs do not
    start, and the manifest lists exactly the files there."""
    out = tmp_path / "results"
    monkeypatch.setenv(ENV, "0")
    monkeypatch.setattr(jobs, "_run_figures", _interrupt)
    assert main(["run", "--out", str(out), *SHORT, "--no-viewer"]) == 130
    err = capsys.readouterr().err
    assert "interrupted while run 'individual''s files were written" in err
    assert "Traceback" not in err
    m = json.loads((out / "manifest.json").read_text())
    runs = {r["name"]: r for r in m["runs"]}
    assert runs["individual"]["status"] == "ok" and runs["individual"]["table"] == "individual.csv"
    assert runs["coordinated"]["status"] == "not run"
    assert set(os.listdir(out)) == {*m["files"], "manifest.json"}
    assert "individual.csv" in m["files"]


#: A file whose existence says a worker has died once already (tests' environment).
DIED = "COSIM_TEST_DIED"


def _die_once(*args: object) -> None:
    """In a worker, the first time: killed as the out-of-memory killer would; else the real
    figures."""
    marker = Path(os.environ[DIED])
    if not marker.exists():
        marker.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    REAL_RUN_FIGURES(*args)


REAL_RUN_FIGURES = jobs._run_figures


def test_a_dead_worker_loses_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                     caplog: pytest.LogCaptureFixture) -> None:
    """A worker killed while it draws: its task and those after it are done in the master's
    process, and the folder is published complete."""
    out = tmp_path / "results"
    monkeypatch.setenv(DIED, str(tmp_path / "died"))
    monkeypatch.setattr(jobs, "_run_figures", _die_once)
    assert main(["run", "--out", str(out), *SHORT, "--no-viewer"]) == 0
    assert int((tmp_path / "died").read_text()) != os.getpid()  # it was a worker that died
    assert "a background worker died" in caplog.text
    names = set(os.listdir(out))
    assert {"individual.snapshots.png", "coordinated.snapshots.png", "fig4_torque.png",
            "REPORT.md", "individual.csv", "coordinated.csv"} <= names
    assert not [n for n in names if n.endswith(".tmp")]
    m = json.loads((out / "manifest.json").read_text())
    assert m["status"] == "ok" and set(names) == {*m["files"], "manifest.json"}
