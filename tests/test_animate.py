"""Figures, sidecar, animation and viewer of a custom-named run; the drawing geometry read from
the URDF; ``cosim plot``'s joint names, units and options."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image
from short_runs import RUN, capture_run, capture_scenario  # noqa: F401

from cosim import animate as animate_mod
from cosim import columns, plots
from cosim.animate import Options, figure
from cosim.cli import main
from cosim.paths import SCENARIOS
from cosim.robot import read_urdf
from cosim.scene import load_run

URDF = SCENARIOS / "dual_arm_space_robot.urdf"


def test_a_custom_named_run_gets_figures_sidecar_and_viewer(capture_run: Path) -> None:  # noqa: F811
    for suffix in (".csv", ".phases.csv", ".columns.json", ".snapshots.png", ".tau.png",
                   ".html"):
        assert (capture_run / f"{RUN}{suffix}").stat().st_size > 0, suffix
    for png in (".snapshots.png", ".tau.png"):
        with Image.open(capture_run / f"{RUN}{png}") as im:
            assert im.width > 500 and im.height > 300
            assert len(im.convert("RGB").getcolors(1 << 16) or []) > 20  # not blank
    # the paper's figures belong to the two reference runs only
    assert not list(capture_run.glob("fig*.png")) and not (capture_run / "REPORT.md").exists()


def test_sidecar_names_the_joints_and_units(capture_run: Path) -> None:  # noqa: F811
    info = columns.load(capture_run / f"{RUN}.csv")
    raw = json.loads((capture_run / f"{RUN}.columns.json").read_text())
    assert raw["format"] == columns.FORMAT
    df = pd.read_csv(capture_run / f"{RUN}.csv")
    assert set(info.columns) == set(df.columns)  # every column is described
    robot = read_urdf(URDF)
    movable = [j for j, _ in robot.parents.values() if not j.endswith("_fixed")]
    names = [info.columns[f"q[{i}]"].joint for i in range(1, 16)]
    assert names == movable  # eq. (24) order: arm 1, arm 2, reaction wheels, as in the file
    for i in range(1, 16):
        assert info.columns[f"qd[{i}]"].joint == info.columns[f"tau[{i}]"].joint == names[i - 1]
    assert (info.unit("q[1]"), info.unit("qd[13]"), info.unit("tau[15]")) == \
        ("rad", "rad/s", "N.m")
    assert info.unit("time") == "s" and info.unit("E_abs") == "J"
    assert info.unit("rac_controller.ctrl.err.hand1_pos") == "m"  # a diagnostic, its FMU's
    assert info.label("q[2]", deg=True) == "q[2] arm1_joint2 [deg]"
    assert info.label("qd[2]", deg=True) == "qd[2] arm1_joint2 [deg/s]"
    assert info.hand_links == ["arm1_hand", "arm2_hand"]
    assert info.target_size == [0.3, 0.6, 0.4]
    assert Path(info.robot or "").read_bytes() == URDF.read_bytes()


def test_robot_geometry_comes_from_the_urdf(tmp_path: Path) -> None:
    robot = read_urdf(URDF)
    assert robot.base_link == "base"
    np.testing.assert_array_equal(robot.base_size, [1.0, 1.0, 1.0])  # I = m a^2 / 6
    assert robot.chain("arm2_hand") == [f"arm2_joint{j}" for j in range(1, 7)] + \
        ["arm2_hand_fixed"]
    assert robot.arms() == ["arm1_hand", "arm2_hand"]
    with pytest.raises(KeyError):
        robot.chain("no_such_link")
    text = URDF.read_text()
    # another base: a 1.2 x 0.8 x 0.6 m box of 300 kg (inertia), then a visual box as well
    m, (a, b, c) = 300.0, (1.2, 0.8, 0.6)
    inertia = (f'ixx="{m * (b * b + c * c) / 12}" ixy="0" ixz="0" iyy="{m * (a * a + c * c) / 12}"'
               f' iyz="0" izz="{m * (a * a + b * b) / 12}"')
    text = text.replace('<mass value="500"/>', f'<mass value="{m}"/>', 1).replace(
        'ixx="83.3333" ixy="0" ixz="0" iyy="83.3333" iyz="0" izz="83.3333"', inertia, 1)
    (tmp_path / "box.urdf").write_text(text)
    np.testing.assert_allclose(read_urdf(tmp_path / "box.urdf").base_size, [a, b, c], rtol=1e-6)
    visual = '<visual><geometry><box size="0.9 0.7 0.5"/></geometry></visual>\n  </link>'
    (tmp_path / "visual.urdf").write_text(text.replace("</link>", visual, 1))
    np.testing.assert_array_equal(read_urdf(tmp_path / "visual.urdf").base_size, [0.9, 0.7, 0.5])


def test_poses_join_base_joints_and_hands(capture_run: Path) -> None:  # noqa: F811
    run = load_run(capture_run / f"{RUN}.csv")
    row = run.table.iloc[len(run.table) // 2]
    pose = run.drawing.pose(row)
    assert len(pose.base_edges) == 12 and len(pose.target_edges) == 12
    np.testing.assert_allclose(sorted({round(float(np.linalg.norm(e[1] - e[0])), 9)
                                       for e in pose.target_edges}), [0.3, 0.4, 0.6])
    for k, arm in enumerate(pose.arms, start=1):
        assert arm.shape == (8, 3)  # base centre, six joints, the hand
        np.testing.assert_array_equal(arm[0], [row[f"base.r[{c}]"] for c in (1, 2, 3)])
        np.testing.assert_array_equal(arm[-1], [row[f"hand{k}.r[{c}]"] for c in (1, 2, 3)])
    assert run.phase_names == {1: "reach", 2: "phase2"}
    # many rows at once (the table's columns read once): the same poses
    some = [0, len(run.table) // 2, len(run.table) - 1]
    for many, one in zip(run.drawing.poses(run.table, some),
                         [run.drawing.pose(run.table.iloc[r]) for r in some], strict=True):
        for a, b in zip([*many.base_edges, *many.arms, *many.target_edges],
                        [*one.base_edges, *one.arms, *one.target_edges], strict=True):
            np.testing.assert_array_equal(a, b)
    rows = run.frame_rows(fps=10, speed=1)
    t = run.time[rows]
    assert rows[0] == 0 and rows[-1] == len(run.table) - 1
    np.testing.assert_allclose(np.diff(t)[:-1], 0.1, atol=0.011)  # rows every 10 ms
    lo, hi = run.bounds()
    pts = np.concatenate([*pose.base_edges, *pose.arms, *pose.target_edges])
    assert (pts >= lo).all() and (pts <= hi).all()


def test_frames_show_time_phase_and_cursor(capture_run: Path) -> None:  # noqa: F811
    run = load_run(capture_run / f"{RUN}.csv")
    fig, update, n = figure(run, Options(fps=5, progress=False))
    texts = {}
    for k in (0, n - 1):
        artists = update(k)
        label, cursor = artists[-2], artists[-1]
        texts[k] = label.get_text()
        assert cursor.get_xdata()[0] == pytest.approx(run.time[run.frame_rows(5, 1)[k]])
        assert label.get_color() == plots.phase_color(1 if k == 0 else 2)
    assert "t =  0.00 s" in texts[0] and "reach" in texts[0]
    assert "1.80 s" in texts[n - 1] and "phase2" in texts[n - 1]


@pytest.mark.parametrize(("view", "fps", "frames"), [("3d", 5, 10), ("top", 2, 5)])
def test_animate_writes_a_gif(capture_run: Path, tmp_path: Path, view: str,  # noqa: F811
                              fps: int, frames: int, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / f"{view}.gif"
    assert main(["animate", str(capture_run / f"{RUN}.csv"), "--out", str(out), "--fps",
                 str(fps), "--view", view, "--no-progress"]) == 0
    assert str(out) in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.n_frames == frames  # 1.8 s at fps frames/s, and the last row
        assert im.size == (576, 336)
        frames = []
        for k in (0, im.n_frames - 1):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=int))
    moved = np.any(frames[0] != frames[1], axis=2).mean()
    assert moved > 0.01  # the arms, the paths, the label and the cursor moved
    assert out.stat().st_size < 1_000_000


def test_animate_writes_a_self_contained_html(capture_run: Path, tmp_path: Path) -> None:  # noqa: F811
    out = tmp_path / "v.html"
    assert main(["animate", str(capture_run / f"{RUN}.csv"), "--out", str(out), "--fps", "5",
                 "--no-progress"]) == 0
    html = out.read_text()
    assert "<script src=" not in html and "<link " not in html  # nothing fetched at view time
    assert "window.cosimViewer" in html and "frames: 10," in html
    assert html.count("Plotly.newPlot") >= 1


def test_mp4_needs_ffmpeg(capture_run: Path, tmp_path: Path,  # noqa: F811
                          monkeypatch: pytest.MonkeyPatch,
                          capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(animate_mod.shutil, "which", lambda name: None)
    assert main(["animate", str(capture_run / f"{RUN}.csv"), "--out",
                 str(tmp_path / "a.mp4"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "ffmpeg" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "a.mp4").exists()
    assert main(["animate", str(capture_run / f"{RUN}.csv"), "--out",
                 str(tmp_path / "a.avi")]) == 2
    assert ".gif" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("ffmpeg") is None,
                    reason="ffmpeg is not on the PATH (MP4 output is optional)")
def test_animate_writes_an_mp4_with_ffmpeg(capture_run: Path, tmp_path: Path) -> None:  # noqa: F811
    out = tmp_path / "a.mp4"
    assert main(["animate", str(capture_run / f"{RUN}.csv"), "--out", str(out), "--fps", "5",
                 "--no-progress"]) == 0
    data = out.read_bytes()
    assert data[4:8] == b"ftyp" and len(data) > 5_000  # an MP4 container with some video


def test_plot_names_joints_converts_degrees_and_logs(capture_run: Path) -> None:  # noqa: F811
    csv = str(capture_run / f"{RUN}.csv")
    df = pd.read_csv(csv)
    info = [columns.load(csv)]
    fig = plots.column_figure([csv], ["q[2]"], deg=True, infos=info)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "q[2] arm1_joint2 [deg]" and ax.get_xlabel() == "time [s]"
    np.testing.assert_allclose(ax.lines[0].get_ydata(), np.degrees(df["q[2]"]))
    assert "arm1_joint2" in ax.get_legend().get_texts()[0].get_text()
    fig = plots.column_figure([csv], ["tau[1]", "tau[7]"], x="q[1]", log=True, infos=info)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and ax.get_xlabel() == "q[1] arm1_joint1 [rad]"
    assert ax.get_ylabel() == "abs [N.m]"
    np.testing.assert_allclose(ax.lines[1].get_ydata(), np.abs(df["tau[7]"]))
    np.testing.assert_allclose(ax.lines[1].get_xdata(), df["q[1]"])


def test_plot_says_where_it_wrote(capture_run: Path, tmp_path: Path,  # noqa: F811
                                  capsys: pytest.CaptureFixture[str]) -> None:
    csv = capture_run / f"{RUN}.csv"
    assert main(["plot", str(csv), "--y", "qd[13]", "--deg"]) == 0
    default = capture_run / f"{RUN}.plot.png"
    assert capsys.readouterr().out.strip() == f"wrote {default.resolve()}"
    assert default.stat().st_size > 0
    assert main(["plot", str(csv), "--y", "no_such_column", "--out", str(tmp_path / "x.png")]) == 2
    assert "no_such_column" in capsys.readouterr().err
