"""The interactive viewer of a run: one self-contained HTML file (plotly, its JavaScript
embedded), no server and no network at view time.

Left, the 3-D scene: base box in its attitude, the arms from joint to joint, the hands, the
target box and the hand paths so far (drag to orbit, scroll to zoom); right, abs(tau) against
time by phase with a cursor. Play/pause buttons, a time slider, toggles for the paths and the
target.
``window.cosimViewer`` (``frames``, ``times``, ``show(k)``) lets a script drive the page.
"""

from __future__ import annotations

import json

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from plotly.subplots import make_subplots

from cosim import plots
from cosim.scene import Pose, Run

#: Decimals of the coordinates written to the page (0.1 mm).
_DECIMALS = 4
#: Points of the abs(tau) curve at the most.
_TAU_POINTS = 2000
# plotly.js rejects the promise of an animation that another one interrupts (Pause, a slider
# step during play) with no reason, on purpose (plotly.js issue 2438); nobody awaits those
# promises, so the page would log "Uncaught (in promise) undefined". Only those are silenced.
_HOOK = """
window.addEventListener('unhandledrejection', function (e) {
  if (e.reason === undefined) { e.preventDefault(); }
});
var gd = document.getElementById('{plot_id}');
window.cosimViewer = {
  frames: %(frames)d,
  times: %(times)s,
  show: function (k) {
    return Plotly.animate(gd, [String(k)], {mode: 'immediate', transition: {duration: 0},
                                            frame: {duration: 0, redraw: true}});
  }
};
"""


def _segments(edges: list[np.ndarray]) -> dict[str, list]:
    """Line segments as one polyline broken by None (plotly's gaps)."""
    if not edges:
        return {"x": [], "y": [], "z": []}
    e = np.round(np.stack(edges), _DECIMALS).tolist()  # (segment, point, coordinate)
    return {c: [v for seg in e for v in (*(p[i] for p in seg), None)]
            for i, c in enumerate("xyz")}


def _xyz(p: np.ndarray) -> dict[str, list]:
    p = np.round(np.atleast_2d(p), _DECIMALS)
    return {"x": p[:, 0].tolist(), "y": p[:, 1].tolist(), "z": p[:, 2].tolist()}


def _frame_traces(pose: Pose, paths: list[np.ndarray], rows: np.ndarray, k: int,
                  cursor: tuple[float, float]) -> list[dict]:
    """The moving traces of frame k, in the order of :func:`_static_figure`'s first traces."""
    out: list[dict] = [_segments(pose.base_edges)]
    out += [_xyz(a) for a in pose.arms]
    out.append(_xyz(np.array([a[-1] for a in pose.arms])))
    out.append(_segments(pose.target_edges))
    out += [_xyz(p[rows[:k + 1]]) for p in paths]
    out = [{"type": "scatter3d", **d} for d in out]
    out.append({"type": "scatter", "x": [cursor[0], cursor[0]], "y": [0.0, cursor[1]]})
    return out


def _moving_traces(n_arms: int) -> list[go.BaseTraceType]:
    lines = {"mode": "lines", "hoverinfo": "skip"}
    traces: list[go.BaseTraceType] = [
        go.Scatter3d(name="base", line={"color": plots.hex_color(plots.BASE_COLOR), "width": 4},
                     **lines)]
    traces += [go.Scatter3d(name=f"arm {k}", mode="lines+markers",
                            line={"color": plots.hex_color(plots.arm_color(k)), "width": 7},
                            marker={"size": 3, "color": plots.hex_color(plots.arm_color(k))})
               for k in range(1, n_arms + 1)]
    traces.append(go.Scatter3d(name="hands", mode="markers",
                               marker={"size": 5, "symbol": "diamond", "color": "black"}))
    traces.append(go.Scatter3d(name="target", line={"color": plots.hex_color(plots.TARGET_COLOR),
                                                    "width": 4}, **lines))
    traces += [go.Scatter3d(name=f"hand {k} path",
                            line={"color": plots.hex_color(plots.arm_color(k)), "width": 2,
                                  "dash": "dash"}, **lines)
               for k in range(1, n_arms + 1)]
    traces.append(go.Scatter(name="now", mode="lines", line={"color": "black", "width": 1},
                             showlegend=False, xaxis="x", yaxis="y"))
    return traces


def _title(run: Run, t: float, phase: int) -> dict:
    """The title at time ``t`` of phase ``phase``."""
    return {"text": f"run '{run.name}'   t = {t:6.2f} s   "
                    f"<span style='color:{plots.hex_color(plots.phase_color(phase))}'>"
                    f"{run.phase_label(phase)}</span>", "x": 0.02}


def _scene_layout(run: Run) -> dict:
    lo, hi = run.bounds()
    span = hi - lo
    axes = {f"{c}axis": {"range": [float(lo[i]), float(hi[i])], "title": f"{c} [m]"}
            for i, c in enumerate("xyz")}
    return {**axes, "aspectmode": "manual",
            "aspectratio": dict(zip("xyz", (span / span.max()).tolist(), strict=True)),
            "camera": {"eye": {"x": -0.95, "y": -1.2, "z": 0.7}}}


def _controls(times: list[float], fps: float, toggles: dict[str, list[int]]) -> dict:
    play = {"frame": {"duration": 1000.0 / fps, "redraw": True}, "fromcurrent": True,
            "transition": {"duration": 0}}
    jump = {"mode": "immediate", "frame": {"duration": 0, "redraw": True},
            "transition": {"duration": 0}}
    buttons = [{"label": "Play", "method": "animate", "args": [None, play]},
               {"label": "Pause", "method": "animate", "args": [[None], {**jump, "frame": {
                   "duration": 0, "redraw": False}}]}]
    toggle_buttons = [{"label": label, "method": "restyle",
                       "args": [{"visible": False}, idx], "args2": [{"visible": True}, idx]}
                      for label, idx in toggles.items()]
    steps = [{"label": f"{t:.1f}", "method": "animate", "args": [[str(k)], jump]}
             for k, t in enumerate(times)]
    return {
        "updatemenus": [
            {"type": "buttons", "direction": "left", "buttons": buttons, "x": 0.0, "y": 0.0,
             "xanchor": "left", "yanchor": "top", "pad": {"t": 40}, "showactive": False},
            {"type": "buttons", "direction": "left", "buttons": toggle_buttons, "x": 0.55,
             "y": 1.08, "xanchor": "left", "yanchor": "bottom", "showactive": True},
        ],
        "sliders": [{"steps": steps, "x": 0.12, "len": 0.86, "y": 0.0, "yanchor": "top",
                     "pad": {"t": 30}, "currentvalue": {"prefix": "t = ", "suffix": " s"},
                     "transition": {"duration": 0}}],
    }


def viewer_figure(run: Run, fps: float = 10.0, speed: float = 1.0) -> dict:
    """The viewer as a plotly figure dict (``data``, ``layout``, ``frames``: one frame per
    animation frame). The few traces of the first frame and the layout go through plotly's
    validation; the frames, hundreds of traces of plain numbers in the same schema, are added
    as plain dicts (validating them would cost seconds)."""
    rows = run.frame_rows(fps, speed)
    n_arms = len(run.drawing.arms)
    fig = make_subplots(rows=1, cols=2, column_widths=[0.68, 0.32],
                        specs=[[{"type": "scene"}, {"type": "xy"}]], horizontal_spacing=0.06)
    moving = _moving_traces(n_arms)
    tn, paths = run.tau_norm(), run.hand_paths()
    poses = run.drawing.poses(run.table, rows)
    first = _frame_traces(poses[0], paths, rows, 0, (run.time[0], tn.max()))
    for tr, data in zip(moving, first, strict=True):
        tr.update(**{k: v for k, v in data.items() if k != "type"})
        fig.add_trace(tr, row=1, col=1 if isinstance(tr, go.Scatter3d) else 2)
    every = max(1, len(tn) // _TAU_POINTS)
    for p in np.unique(run.phase):
        sel = np.flatnonzero(run.phase == p)
        sel = np.unique(np.append(sel[::every], sel[-1]))
        fig.add_trace(go.Scatter(x=np.round(run.time[sel], 3), y=np.round(tn[sel], 5),
                                 mode="lines", name=run.phase_label(int(p)),
                                 line={"color": plots.hex_color(plots.phase_color(int(p)))}),
                      row=1, col=2)
    moving_idx = list(range(len(moving)))
    times, phases = run.time[rows].tolist(), run.phase[rows].tolist()
    top = tn.max()
    frames = [{"name": str(k), "traces": moving_idx, "layout": {"title": _title(run, t, p)},
               "data": _frame_traces(pose, paths, rows, k, (t, top))}
              for k, (pose, t, p) in enumerate(zip(poses, times, phases, strict=True))]
    index = {tr.name: i for i, tr in enumerate(moving)}
    toggles = {"paths": [index[f"hand {k} path"] for k in range(1, n_arms + 1)],
               "target": [index["target"]]}
    fig.update_layout(title=_title(run, times[0], phases[0]), scene=_scene_layout(run),
                      height=640, margin={"l": 10, "r": 10, "t": 60, "b": 90},
                      legend={"x": 0.68, "y": 0.02, "xanchor": "right", "yanchor": "bottom"})
    fig.update_xaxes(title_text="time [s]", row=1, col=2)
    fig.update_yaxes(title_text="|tau| [N m]", row=1, col=2)
    out = fig.to_dict()
    # the buttons and the slider (a step per frame) in the schema, not validated either
    out["layout"].update(_controls(times, fps, toggles))
    return {**out, "frames": frames}


def viewer_html(run: Run, fps: float = 10.0, speed: float = 1.0) -> str:
    """The viewer as one self-contained HTML document."""
    rows = run.frame_rows(fps, speed)
    hook = _HOOK % {"frames": len(rows),
                    "times": json.dumps([round(float(t), 4) for t in run.time[rows]])}
    return str(pio.to_html(viewer_figure(run, fps, speed), validate=False,
                           include_plotlyjs=True, full_html=True, auto_play=False,
                           post_script=hook, config={"displaylogo": False, "responsive": True}))
