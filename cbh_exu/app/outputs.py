"""Files of a run: config, metrics, trajectory (npz, csv), summary plot, animation and view.

:func:`write_run` writes everything a ``task=simulate`` run leaves in its Hydra run directory;
the pieces (:func:`write_metrics`, :func:`series`, :func:`plot_summary`, :func:`animate`,
:func:`format_metrics`) are usable alone, e.g. by sweeps for their best point. Plots use
matplotlib's object interface with the Agg canvas (no pyplot, no global backend change).

=====================  =========  ===========================================================
series                 unit       meaning
=====================  =========  ===========================================================
t                      s          time
foot_x, foot_z         m          foot middle (where the beam is clamped), forward / height
foot_pitch             rad        foot plate angle, counter-clockwise
head_x, head_z         m          head centre (middle of the top beam element)
rotor_speed            rad/s      rotor speed relative to the head (what the motor measures)
rotor_speed_cmd        rad/s      commanded speed head.direction * design.omega
contact_fx/fz_<i>      N          tangential / normal force of contact point i (back first)
contact_state_<i>      --         0 airborne, 1 stick, 2 slide
foot_y                 m          spatial robot: lateral position of the foot middle (+ left)
foot_yaw, foot_roll    rad        spatial robot: heading (+ CCW from above), roll (+ left up)
=====================  =========  ===========================================================

The lateral series exist for the spatial robot only (``robot.kind=spatial``: its contact
points are the four foot corners, back left, back right, front left, front right); a planar
run's files are as before.
"""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..analysis.metrics import METRICS
from ..files import atomic_write
from ..simulation.recording import SIGNALS
from ..studies.plots import design_label, figure  # noqa: F401 -- the figure helpers

if TYPE_CHECKING:
    from ..evaluate import Evaluation
    from ..simulation.recording import Result

#: the spatial robot's series beyond the planar ones (its kinematics' keys)
LATERAL_SERIES = ("foot_y", "foot_yaw", "foot_roll")

UNITS: dict[str, str] = {
    **{k: SIGNALS[k][0] or SIGNALS[k][1].split(": ")[-1]  # a code's unit is its meaning
       for k in ("t", "foot_x", "foot_z", "foot_pitch", "head_x", "head_z", "rotor_speed",
                 "rotor_speed_cmd", "contact_fx", "contact_fz", "contact_state")
       + LATERAL_SERIES},
    "q": "generalized coordinates (SI: m, rad)", "qt": "their rates (m/s, rad/s)",
    "nodes": "m, beam joint positions (T, N+1, [x, z])",
}

#: metric key → unit, for the metrics that have one (the table:
#: :data:`cbh_exu.analysis.metrics.METRICS`)
METRIC_UNITS: dict[str, str] = {k: unit for k, (unit, _) in METRICS.items() if unit}


# ------------------------------------------------------------------------------------------------
# data


def json_safe(value: Any) -> Any:
    """A JSON-serializable copy: numpy scalars/arrays → Python, NaN → None, ±inf → "inf"."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        if math.isnan(value):
            return None
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
    return value


def write_metrics(metrics: Mapping[str, Any], path: str | Path) -> Path:
    """``metrics.json``: the metrics (NaN as null, infinities as "inf"/"-inf"), strict JSON."""
    return atomic_write(path, json.dumps(json_safe(dict(metrics)), indent=2, allow_nan=False)
                        + "\n")


def series(result: Result) -> dict[str, np.ndarray]:
    """Time series of a run (see the module table); {} when the run has no trajectory."""
    tr, robot = result.trajectory, result.robot
    if tr is None or robot is None or len(tr.t) == 0:
        return {}
    kin = robot.kinematics(tr.q, tr.qt)
    p = result.params
    out = {
        "t": tr.t, "foot_x": kin["foot"][:, 0], "foot_z": kin["foot"][:, 1],
        "foot_pitch": kin["foot"][:, 2], "head_x": kin["head"][:, 0], "head_z": kin["head"][:, 1],
        "rotor_speed": np.asarray(kin["rotor_rel_omega"], dtype=float),
        "rotor_speed_cmd": np.full(len(tr.t), p.head.direction * p.design.omega),
        "contact_fx": tr.contact_fx, "contact_fz": tr.contact_fz,
        "contact_state": tr.contact_state,
    }
    out.update({k: np.asarray(kin[k], dtype=float) for k in LATERAL_SERIES if k in kin})
    return out


def write_trajectory(result: Result, npz_path: str | Path, csv_path: str | Path | None = None
                     ) -> dict[str, Path]:
    """``trajectory.npz`` (t, q, qt, contact data, derived series, nodes, ``units`` as JSON) and
    ``trajectory.csv`` (the derived series, units in the header). Nothing when no trajectory."""
    s = series(result)
    if not s:
        return {}
    tr = result.trajectory
    kin_nodes = result.robot.kinematics(tr.q, tr.qt)["nodes"]
    npz_path = Path(npz_path)
    np.savez_compressed(npz_path, q=tr.q, qt=tr.qt, nodes=kin_nodes, **s,
                        units=np.array(json.dumps(UNITS)))
    written = {"npz": npz_path}
    if csv_path is not None:
        cols, header = [], []
        for key in ("t", "foot_x", "foot_z", "foot_pitch", "head_x", "head_z", "rotor_speed",
                    "rotor_speed_cmd", *(k for k in LATERAL_SERIES if k in s)):
            cols.append(s[key])
            header.append(f"{key} [{UNITS[key]}]")
        for key in ("contact_fx", "contact_fz", "contact_state"):
            unit = "0 air/1 stick/2 slide" if key == "contact_state" else UNITS[key]
            for j in range(s[key].shape[1]):
                cols.append(s[key][:, j])
                header.append(f"{key}_{j} [{unit}]")
        data = np.column_stack(cols)
        csv_path = Path(csv_path)
        with csv_path.open("w") as fh:  # contact points are numbered from back to front
            fh.write(",".join(header) + "\n")
            np.savetxt(fh, data, delimiter=",", fmt="%.9g")
        written["csv"] = csv_path
    return written


def format_metrics(metrics: Mapping[str, Any]) -> str:
    """A short table of the main metrics for stdout."""
    keys = ("ok", "success", "speed", "gait", "lift_height_median", "distance", "fallen",
            "t_fall", "hop_frequency", "duty_factor", "max_bending_stress", "omega_error_rms",
            "motor_power_mean", "cost_of_transport", "wall_time")
    rows = []
    for key in keys:
        if key not in metrics:
            continue
        v = metrics[key]
        text = f"{v:.4g}" if isinstance(v, float) else str(v)
        unit = METRIC_UNITS.get(key, "")
        rows.append(f"  {key:<18} {text:>12} {unit}".rstrip())
    if metrics.get("reason"):
        rows.append(f"  {'reason':<18} {metrics['reason']}")
    return "metrics:\n" + "\n".join(rows)


# ------------------------------------------------------------------------------------------------
# plots


def contact_point_names(result: Result) -> list[str]:
    """Names of the recorded contact points: back edge (x < 0 on the foot) first, front edge."""
    points = getattr(result.robot, "points", None) or []
    names = []
    for pt in points:
        edge = "back edge" if pt.local_x < 0 else "front edge"
        names.append(edge if getattr(pt, "corners", 2) == 2 else f"{edge} corner")
    if len(set(names)) < len(names):  # 4 points: two corners per edge
        seen: dict[str, int] = {}
        for i, n in enumerate(names):
            seen[n] = seen.get(n, 0) + 1
            names[i] = f"{n} {seen[n]}"
    return names


def plot_summary(result: Result, path: str | Path, metrics: Mapping[str, Any] | None = None
                 ) -> Path | None:
    """``summary.png``: forward position, head height, contact state per point and rotor speed
    against its command, over time (the title: ``metrics``' speed and success). None (nothing
    written) when the run has no trajectory."""
    fig = summary_figure(result, metrics)
    if fig is None:
        return None
    path = Path(path)
    fig.savefig(path, dpi=100)
    return path


def summary_figure(result: Result, metrics: Mapping[str, Any] | None = None) -> Any:
    """The figure of :func:`plot_summary` (None without trajectory). The title names the design
    and the speed's window; the contact rows name the foot edge (back = -x, front = +x)."""
    s = series(result)
    if not s:
        return None
    t = s["t"]
    fig = figure(figsize=(9, 9), layout="constrained")
    ax = fig.subplots(4, 1, sharex=True)
    ax[0].plot(t, s["foot_x"], label="foot middle")
    ax[0].plot(t, s["head_x"], label="head", lw=0.8)
    ax[0].set_ylabel("forward position x [m]")
    ax[0].legend(loc="best", fontsize="small")
    ax[1].plot(t, s["head_z"])
    ax[1].set_ylabel("head height z [m]")
    states = s["contact_state"]
    npts = states.shape[1]
    names = contact_point_names(result)
    names += [f"point {j}" for j in range(len(names), npts)]
    for j in range(npts):
        ax[2].step(t, states[:, j] + 3 * j, where="post")
    ax[2].set_yticks([3 * j + k for j in range(npts) for k in range(3)],
                     [f"{names[j]}: {name}" for j in range(npts)
                      for name in ("air", "stick", "slide")], fontsize="x-small")
    ax[2].set_ylim(-0.5, 3 * npts - 0.5)
    half = 0.5 * result.params.foot.length_L
    ax[2].set_ylabel(f"contact state\n(back edge x = {-half:.3g} m,\nfront edge x = {half:.3g} m)",
                     fontsize="small")
    ax[3].plot(t, s["rotor_speed"], label="rotor speed (relative to head)")
    ax[3].plot(t, s["rotor_speed_cmd"], "--", label="command")
    ax[3].set_ylabel("rotor speed [rad/s]")
    ax[3].set_xlabel("time t [s]")
    ax[3].legend(loc="best", fontsize="small")
    m = metrics or {}
    speed = m.get("speed", float("nan"))
    from ..analysis.metrics import window_start

    sim = result.params.sim
    t0 = window_start(sim.t_end, sim.speed_window)
    fig.suptitle(f"{design_label(result.params)}\nspeed {speed:.4g} m/s (foot middle, t = {t0:.3g}"
                 f" to {sim.t_end:.3g} s), success {m.get('success')}"
                 + ("" if result.ok else f" (failed: {result.reason})"), fontsize="medium")
    return fig


def animate(result: Result, path: str | Path, fps: float = 25.0, dpi: int = 80,
            progress: bool = False) -> Path | None:
    """``animation.gif`` of the run: beam nodes, foot plate, head, rotor mass, ground, time.

    Frames are subsampled to about ``fps`` frames per simulated second (played in real time).
    The title names the design, a legend every mark. ``progress`` shows a bar of the rendered
    frames on stderr. A 10 s run (250 frames) renders in 3.8 s, matplotlib's PillowWriter took
    36 s (2 cores shared with other work, load ~9; bench/bench_outputs.py). None (nothing
    written) when the run has no trajectory.
    """
    from PIL import Image

    made = animation_figure(result, fps)
    if made is None:
        return None
    fig, draw, frames = made
    path = Path(path)
    bar = None
    if progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc=f"rendering {path.name}", unit="frame",
                   file=sys.stderr, mininterval=0.5, dynamic_ncols=True)
    # blitting: the axes, legend and title are drawn once, each frame redraws only the moving
    # artists (what matplotlib's PillowWriter redraws in full every frame: slower; timings:
    # bench/bench_outputs.py, bench/RESULTS.md section "Smaller costs")
    fig.set_dpi(dpi)
    canvas = fig.canvas
    for artist in draw(frames[0]):
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    size = canvas.get_width_height()
    images = []
    try:
        for k in frames:
            canvas.restore_region(background)
            for artist in draw(k):
                fig.draw_artist(artist)
            images.append(Image.frombuffer("RGBA", size, bytes(canvas.buffer_rgba()), "raw",
                                           "RGBA", 0, 1))
            if bar is not None:
                bar.update(1)
        images[0].save(path, save_all=True, append_images=images[1:],
                       duration=int(1000 / fps), loop=0)
    finally:
        if bar is not None:
            bar.close()
    return path


def animation_figure(result: Result, fps: float = 25.0) -> tuple[Any, Any, list[int]] | None:
    """(figure, draw(k), frame indices) of :func:`animate`; None without trajectory."""
    tr, robot = result.trajectory, result.robot
    if tr is None or robot is None or len(tr.t) == 0:
        return None
    kin = robot.kinematics(tr.q, tr.qt)
    t = tr.t
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    step = max(1, int(round(1.0 / (fps * dt))))
    frames = list(range(0, len(t), step))
    nodes, foot, head, rotor = kin["nodes"], kin["foot"], kin["head"], kin["rotor"]
    half = 0.5 * result.params.foot.length_L
    xs = np.concatenate([nodes[..., 0].ravel(), foot[:, 0] - half, foot[:, 0] + half])
    zs = np.concatenate([nodes[..., 1].ravel(), rotor[:, 1]])
    pad = 0.05
    fig = figure(figsize=(6, 5))
    ax = fig.add_subplot()
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(min(-0.02, zs.min() - pad), zs.max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.axhline(0.0, color="saddlebrown", lw=1.5, label="ground z = 0")
    (beam_line,) = ax.plot([], [], "-o", color="tab:blue", ms=2, lw=1.5,
                           label="beam (joints)")
    (foot_line,) = ax.plot([], [], "-", color="k", lw=3, label="foot plate")
    (link_line,) = ax.plot([], [], "-", color="tab:gray", lw=1, label="rotor link")
    (head_dot,) = ax.plot([], [], "s", color="tab:red", ms=6, label="head (top element middle)")
    (rotor_dot,) = ax.plot([], [], "o", color="tab:orange", ms=5, label="rotor mass")
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top")
    fig.legend(loc="lower center", ncol=3, fontsize=7, frameon=False)
    ax.set_title(textwrap.fill(design_label(result.params), 80), fontsize=7.5)
    fig.subplots_adjust(bottom=0.24, top=0.88)

    def draw(k: int) -> tuple[Any, ...]:
        beam_line.set_data(nodes[k, :, 0], nodes[k, :, 1])
        c, s_ = math.cos(foot[k, 2]), math.sin(foot[k, 2])
        foot_line.set_data([foot[k, 0] - half * c, foot[k, 0] + half * c],
                           [foot[k, 1] - half * s_, foot[k, 1] + half * s_])
        link_line.set_data([head[k, 0], rotor[k, 0]], [head[k, 1], rotor[k, 1]])
        head_dot.set_data([head[k, 0]], [head[k, 1]])
        rotor_dot.set_data([rotor[k, 0]], [rotor[k, 1]])
        label.set_text(f"t = {t[k]:.2f} s")
        return beam_line, foot_line, link_line, head_dot, rotor_dot, label

    return fig, draw, frames


def write_view(result: Result, path: str | Path, fps: float = 25.0) -> Path | None:
    """``view.html``: the run as an interactive plotly animation (play/pause, a time slider,
    zoom and hover on every mark: beam joints, foot plate, head, rotor mass, ground), the
    headless look at a run for users of MuJoCo's or PyElastica's viewers. One file; plotly.js is
    loaded from its CDN when the file is opened (the page needs the internet once; the file
    itself is ~50 kB per simulated second at ``fps`` frames per second). None (nothing written)
    without a trajectory or without plotly (the ``search`` extra)."""
    try:
        import plotly.graph_objects as go
    except ImportError:
        import logging

        logging.getLogger(__name__).warning(
            "view.html needs plotly (pip install -e '.[search]'); not written")
        return None
    tr, robot = result.trajectory, result.robot
    if tr is None or robot is None or len(tr.t) == 0:
        return None
    kin = robot.kinematics(tr.q, tr.qt)
    t = tr.t
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    step = max(1, int(round(1.0 / (fps * dt))))
    frames = list(range(0, len(t), step))
    nodes, foot, head, rotor = kin["nodes"], kin["foot"], kin["head"], kin["rotor"]
    half = 0.5 * result.params.foot.length_L

    def r(a: np.ndarray) -> list[float]:
        return [round(float(v), 5) for v in np.ravel(a)]

    def traces(k: int) -> list[Any]:
        c, s_ = math.cos(foot[k, 2]), math.sin(foot[k, 2])
        hover = "%{fullData.name}<br>x = %{x:.4f} m<br>z = %{y:.4f} m<extra></extra>"
        return [
            go.Scatter(x=r(nodes[k, :, 0]), y=r(nodes[k, :, 1]), mode="lines+markers",
                       name="beam (joints)", line={"color": "#1f77b4", "width": 2},
                       marker={"size": 4}, hovertemplate=hover),
            go.Scatter(x=r([foot[k, 0] - half * c, foot[k, 0] + half * c]),
                       y=r([foot[k, 1] - half * s_, foot[k, 1] + half * s_]), mode="lines",
                       name="foot plate", line={"color": "black", "width": 5},
                       hovertemplate=hover),
            go.Scatter(x=r([head[k, 0], rotor[k, 0]]), y=r([head[k, 1], rotor[k, 1]]),
                       mode="lines", name="rotor link", line={"color": "gray", "width": 1},
                       hovertemplate=hover),
            go.Scatter(x=r([head[k, 0]]), y=r([head[k, 1]]), mode="markers",
                       name="head (top element middle)",
                       marker={"symbol": "square", "size": 9, "color": "#d62728"},
                       hovertemplate=hover),
            go.Scatter(x=r([rotor[k, 0]]), y=r([rotor[k, 1]]), mode="markers",
                       name="rotor mass", marker={"size": 8, "color": "#ff7f0e"},
                       hovertemplate=hover),
        ]

    xs = np.concatenate([nodes[..., 0].ravel(), foot[:, 0] - half, foot[:, 0] + half])
    zs = np.concatenate([nodes[..., 1].ravel(), rotor[:, 1]])
    pad = 0.05
    x_range = [float(xs.min() - pad), float(xs.max() + pad)]
    ground = go.Scatter(x=x_range, y=[0.0, 0.0], mode="lines", name="ground z = 0",
                        line={"color": "saddlebrown", "width": 2}, hoverinfo="skip")
    names = [f"{t[k]:.2f}" for k in frames]
    fig = go.Figure(
        data=[ground, *traces(frames[0])],
        frames=[go.Frame(data=traces(k), traces=[1, 2, 3, 4, 5], name=n)
                for k, n in zip(frames, names, strict=True)])
    ms = int(round(1000 * step * dt))  # real time: one frame per recorded interval
    fig.update_layout(
        title={"text": design_label(result.params), "font": {"size": 11}},
        xaxis={"title": "x [m] (forward)", "range": x_range},
        yaxis={"title": "z [m] (up)", "range": [float(min(-0.02, zs.min() - pad)),
                                                float(zs.max() + pad)],
               "scaleanchor": "x", "scaleratio": 1},
        legend={"orientation": "h", "y": -0.25}, template="plotly_white",
        updatemenus=[{"type": "buttons", "direction": "left", "x": 0.0, "y": 1.08,
                      "buttons": [
                          {"label": "play", "method": "animate",
                           "args": [None, {"frame": {"duration": ms, "redraw": False},
                                           "transition": {"duration": 0},
                                           "fromcurrent": True}]},
                          {"label": "pause", "method": "animate",
                           "args": [[None], {"frame": {"duration": 0, "redraw": False},
                                             "mode": "immediate"}]}]}],
        sliders=[{"currentvalue": {"prefix": "t = ", "suffix": " s"}, "pad": {"t": 40},
                  "steps": [{"label": n, "method": "animate",
                             "args": [[n], {"frame": {"duration": 0, "redraw": False},
                                            "mode": "immediate"}]} for n in names]}])
    path = Path(path)
    atomic_write(path, fig.to_html(include_plotlyjs="cdn", full_html=True))
    return path


# ------------------------------------------------------------------------------------------------


def write_run(ev: Evaluation, cfg: Any, outdir: str | Path, *, animation: bool | None = None,
              progress: bool = False) -> dict[str, Path]:
    """Write a run's files into ``outdir`` (``ev``: a single run's evaluation, its ``result``
    kept); returns {name: path} of what was written.

    ``config.yaml`` (``cfg`` resolved; skipped when ``cfg`` is None), ``metrics.json`` (every
    metric of :data:`cbh_exu.analysis.metrics.METRICS`),
    ``trajectory.npz``, ``trajectory.csv``, ``summary.png`` and, when ``animation`` is true (by
    default ``cfg.animate``), ``animation.gif`` (``progress``: a bar of its frames on stderr) and
``view.html`` (:func:`write_view`: the same run, interactive). A
    run without trajectory (build failure) writes only the config and metrics.
    """
    from omegaconf import OmegaConf

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    if cfg is not None:
        text = (OmegaConf.to_yaml(cfg, resolve=True) if OmegaConf.is_config(cfg)
                else OmegaConf.to_yaml(OmegaConf.create(cfg)))
        written["config"] = atomic_write(outdir / "config.yaml", text)
    written["metrics"] = write_metrics(ev.metrics, outdir / "metrics.json")
    result = ev.result
    if result is None:
        return written
    for key, path in write_trajectory(result, outdir / "trajectory.npz",
                                      outdir / "trajectory.csv").items():
        written[key] = path
    summary = plot_summary(result, outdir / "summary.png", ev.metrics)
    if summary is not None:
        written["summary"] = summary
    if animation is None:
        animation = bool(cfg.get("animate", False)) if cfg is not None else False
    if animation:
        gif = animate(result, outdir / "animation.gif", progress=progress)
        if gif is not None:
            written["animation"] = gif
        html = write_view(result, outdir / "view.html")
        if html is not None:
            written["view"] = html
    return written
