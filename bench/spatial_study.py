"""The spatial robot (issue 20): planar equivalence, mirror symmetry, heading sensitivity, turning.

Every run is a 10 s hop of the Table 4.1 design (Python contact, the default event update, 1 ms)
with ``robot.kind = spatial``; the lateral signals come from its kinematics (``foot_y`` [m],
``foot_yaw`` [rad], ``foot_roll`` [rad]). Sections (``--parts``):

- ``equivalence``: symmetric design, planar vs spatial for rigid_chain and hencky_chain at the
  given ω (default 20 rad/s rigid, 21 rad/s Hencky: both hop there): speed difference [%], the
  largest |y| [m], |yaw| and |roll| [rad] over the run;
- ``heading``: ``head.rotor_offset_y`` = d for each ``--offsets`` [m] (and −d for the mirror):
  heading change and lateral drift of the foot's middle over 10 s, speed, whether it stays
  upright (largest |roll|, the head never down), the gait;
- ``clamp``: ``design.clamp_yaw`` for each ``--clamp-yaws`` [rad] instead of an offset rotor;
- ``tip``: the symmetric design released from rest rolled by each ``--rolls`` [rad] (1.5 s):
  the static tip-over angle atan(W/2/h) of its centre of mass h above the foot, and per roll the
  largest |roll|, the roll at the end and ``fell_sideways`` (the criterion |roll| >= π/2 of
  :data:`cbh_exu.analysis.metrics.FELL_ROLL`);
- ``turn``: one perturbed design run longer (``--turn-t`` s): the foot's path from above, a
  least-squares circle through its second half (radius [m], the rms distance of the path from
  it), the rate at which the foot goes round the centre against its heading rate, and the speed
  along the circle; ``--plot`` writes the path as a PNG.

    PYTHONPATH=. nice python bench/spatial_study.py [--parts equivalence heading clamp turn]
        [--offsets 0.001 0.002 0.005 0.01] [--clamp-yaws 0.02 0.05] [--turn-offset 0.01]
        [--turn-t 30] [--json out.json] [--model report|converged] [--omega W]
        [--plot bench/spatial_turn.png]

``--model converged`` computes every run in that model (Hencky chain of 24, the static start and
the 0.5 s spin-up; :mod:`cbh_exu.params.models`) at ``--omega`` (default 21 rad/s, where its
robot hops; the report's start and chain otherwise, at 20 rad/s); the heading rows then also
give the metrics ``heading_per_metre`` [rad/m] and ``path_speed`` [m/s] of the 8 s window.

Figures: bench/RESULTS.md, section "The spatial robot (issue 20)".
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.params import HopperParams
from cbh_exu.params.models import apply_model
from cbh_exu.simulation import simulate

OMEGA = {"rigid_chain": 20.0, "hencky_chain": 21.0}
#: the model of every run (None: the report's start with the beam kind asked for)
MODEL: list[str | None] = [None]
#: the lateral metrics printed and stored per run
LATERAL = ("heading_per_metre", "path_speed", "lateral_drift", "heading_change", "max_roll",
           "fell_sideways")


def run(kind: str, robot_kind: str, omega: float, t_end: float = 10.0, **groups) -> dict:
    """One run: metrics and lateral figures."""
    p = HopperParams().replace(beam={"kind": kind})
    if MODEL[0] is not None:
        p = apply_model(p, MODEL[0])
        kind = p.beam.kind
    p = p.replace(
        robot={"kind": robot_kind, **groups.pop("robot", {})},
        design={"omega": omega, **groups.pop("design", {})},
        sim={"t_end": t_end, "record_every": 10 if t_end > 10 else 1},
        **groups)
    c0, t0 = time.process_time(), time.perf_counter()
    res = simulate(p)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    m = compute_metrics(res)
    out = {"kind": kind, "robot": robot_kind, "omega": omega, "ok": res.ok, "reason": res.reason,
           "cpu": cpu, "wall": wall,
           **{k: m.get(k) for k in ("speed", "gait", "fallen", "success", *LATERAL)}}
    tr = res.trajectory
    kin = res.robot.kinematics(tr.q, tr.qt)
    out["x_end"] = float(kin["foot"][-1, 0])
    if "foot_y" in kin:
        y, yaw, roll = kin["foot_y"], kin["foot_yaw"], kin["foot_roll"]
        out.update(y_end=float(y[-1]), yaw_end=float(yaw[-1]), max_abs_y=float(np.max(np.abs(y))),
                   max_abs_yaw=float(np.max(np.abs(yaw))),
                   max_abs_roll=float(np.max(np.abs(roll))), roll_end=float(roll[-1]),
                   path=np.stack([kin["foot"][:, 0], y, yaw], axis=1), t=tr.t)
    return out


def circle_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle (Kåsa): centre (a, b) and radius [m] through the points."""
    A = np.column_stack([x, y, np.ones_like(x)])
    rhs = x**2 + y**2
    c, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    a, b = 0.5 * c[0], 0.5 * c[1]
    return a, b, math.sqrt(c[2] + a * a + b * b)


def _row(r: dict, extra: str = "") -> str:
    lat = ""
    if "y_end" in r:
        lat = (f" y_end {1e3 * r['y_end']:+9.3f} mm  yaw_end {r['yaw_end']:+.5f} rad"
               f"  max|y| {r['max_abs_y']:.2e}  max|yaw| {r['max_abs_yaw']:.2e}"
               f"  max|roll| {r['max_abs_roll']:.2e}")
    if r["robot"] == "spatial" and r.get("heading_per_metre") is not None:
        lat += (f"  heading {r['heading_per_metre']:+.5f} rad/m  path_speed"
                f" {r['path_speed']:.5f} m/s")
    return (f"{r['kind']:<13} {r['robot']:<8} {extra}omega {r['omega']:5.2f}"
            f" speed {r['speed']:.6f} m/s  {r['gait']}{lat}  cpu {r['cpu']:.1f} s"
            f"{'' if r['ok'] else '  FAILED: ' + r['reason']}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", nargs="*", default=["equivalence", "heading", "turn"])
    ap.add_argument("--kinds", nargs="*", default=list(OMEGA))
    ap.add_argument("--offsets", nargs="*", type=float, default=[0.001, 0.002, 0.005, 0.01])
    ap.add_argument("--clamp-yaws", nargs="*", type=float, default=[0.02, 0.05])
    ap.add_argument("--turn-offset", type=float, default=0.01)
    ap.add_argument("--turn-t", type=float, default=30.0)
    ap.add_argument("--json", default="")
    ap.add_argument("--plot", default="")
    ap.add_argument("--rolls", nargs="*", type=float, default=[0.3, 0.55, 0.6, 0.75, 0.85])
    ap.add_argument("--model", choices=["report", "converged"], default=None)
    ap.add_argument("--omega", type=float, default=None)
    a = ap.parse_args(argv)
    MODEL[0] = a.model
    if a.model == "converged":
        a.kinds = ["hencky_chain"]  # the model's chain (Hencky, N = 24)
    omega = dict(OMEGA)
    if a.omega is not None:
        omega = dict.fromkeys(OMEGA, a.omega)
    elif a.model == "converged":
        omega["hencky_chain"] = 21.0
    kind0 = a.kinds[0]
    store: dict = {"model": a.model, "omega": omega}
    if "equivalence" in a.parts:
        print("== planar equivalence (symmetric design, 10 s)", flush=True)
        for kind in a.kinds:
            pl = run(kind, "planar", omega[kind])
            sp = run(kind, "spatial", omega[kind])
            print(_row(pl), flush=True)
            print(_row(sp), flush=True)
            dv = 100.0 * (sp["speed"] - pl["speed"]) / pl["speed"]
            print(f"  -> speed difference {dv:+.4f} %, x_end difference"
                  f" {1e3 * (sp['x_end'] - pl['x_end']):+.4f} mm", flush=True)
            store[f"equivalence/{kind}"] = {"planar_speed": pl["speed"],
                                            "spatial_speed": sp["speed"], "dv_percent": dv,
                                            "max_abs_y": sp["max_abs_y"],
                                            "max_abs_yaw": sp["max_abs_yaw"],
                                            "max_abs_roll": sp["max_abs_roll"]}
    if "heading" in a.parts:
        print(f"== heading sensitivity to head.rotor_offset_y ({kind0}, 10 s)", flush=True)
        for d in [0.0, *a.offsets]:
            for sign in ((1.0,) if d == 0 else (1.0, -1.0)):
                r = run(kind0, "spatial", omega[kind0], head={"rotor_offset_y": sign * d})
                print(_row(r, f"d {1e3 * sign * d:+6.1f} mm "), flush=True)
                store[f"heading/{sign * d:+.4f}"] = {
                    k: r.get(k) for k in ("speed", "gait", "y_end", "yaw_end", "max_abs_roll",
                                          "fallen", "success", "ok", *LATERAL)}
    if "clamp" in a.parts:
        print(f"== heading sensitivity to design.clamp_yaw ({kind0}, 10 s)", flush=True)
        for c in a.clamp_yaws:
            r = run(kind0, "spatial", omega[kind0], design={"clamp_yaw": c})
            print(_row(r, f"clamp_yaw {c:+.3f} rad "), flush=True)
            store[f"clamp/{c:+.4f}"] = {k: r.get(k) for k in (
                "speed", "gait", "y_end", "yaw_end", "max_abs_roll", "fallen", "success", "ok",
                *LATERAL)}
    if "tip" in a.parts:
        from cbh_exu.robots.registry import build_robot

        q = HopperParams().replace(robot={"kind": "spatial"}, beam={"kind": kind0})
        q = apply_model(q, MODEL[0]) if MODEL[0] else q
        robot = build_robot(q)
        robot.mbs.Assemble()
        z = np.zeros((1, robot.n))
        kin0 = robot.kinematics(z, z)
        h = float(kin0["com_3d"][0, 2] - kin0["foot_3d"][0, 2])
        tip = math.atan(0.5 * q.foot.width_W / h)
        print(f"== released rolled ({kind0}, 1.5 s): centre of mass {1e3 * h:.1f} mm above the"
              f" foot, static tip-over angle {tip:.4f} rad", flush=True)
        store["tip"] = {"h_com": h, "tip_angle": tip}
        for roll in a.rolls:
            r = run(kind0, "spatial", omega[kind0], t_end=1.5, robot={"initial_roll": roll})
            print(f"  roll {roll:.3f} rad: max_roll {r.get('max_roll'):.4f} rad, roll at the end"
                  f" {r['roll_end']:+.4f} rad, fell_sideways {r.get('fell_sideways')}, success"
                  f" {r.get('success')}, fallen (head down) {r.get('fallen')}", flush=True)
            store[f"tip/{roll:.3f}"] = {k: r.get(k) for k in ("max_roll", "roll_end",
                                                                "fell_sideways", "success",
                                                                "fallen", "ok")}
    if "turn" in a.parts:
        d = a.turn_offset
        print(f"== turning: rotor_offset_y = {1e3 * d:.1f} mm, {a.turn_t:g} s", flush=True)
        r = run(kind0, "spatial", omega[kind0], t_end=a.turn_t, head={"rotor_offset_y": d})
        print(_row(r), flush=True)
        path, t = r["path"], r["t"]
        half = t >= 0.5 * t[-1]
        cx, cy, radius = circle_fit(path[half, 0], path[half, 1])
        orbit = np.unwrap(np.arctan2(path[half, 1] - cy, path[half, 0] - cx))
        dt_half = t[half][-1] - t[half][0]
        orbit_rate = float((orbit[-1] - orbit[0]) / dt_half)
        yaw_rate = float((path[half, 2][-1] - path[half, 2][0]) / dt_half)
        resid = np.hypot(path[half, 0] - cx, path[half, 1] - cy) - radius
        print(f"  circle fit (second half): centre ({cx:.3f}, {cy:.3f}) m, radius {radius:.3f} m"
              f" (rms off the circle {1e3 * np.sqrt(np.mean(resid**2)):.1f} mm); orbit rate"
              f" {orbit_rate:+.5f} rad/s, heading rate {yaw_rate:+.5f} rad/s, speed along the"
              f" circle {radius * abs(orbit_rate):.4f} m/s", flush=True)
        store["turn"] = {"offset": d, "t_end": a.turn_t, "radius_fit": radius,
                         "rms_off_circle": float(np.sqrt(np.mean(resid**2))),
                         "orbit_rate": orbit_rate, "yaw_rate": yaw_rate,
                         "speed_along_circle": radius * abs(orbit_rate), "ok": r["ok"],
                         "max_abs_roll": r["max_abs_roll"]}
        if a.plot:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            fig, ax = plt.subplots(figsize=(5, 5))
            ax.plot(path[:, 0], path[:, 1], lw=1, label="foot middle")
            th = np.linspace(0, 2 * np.pi, 200)
            ax.plot(cx + radius * np.cos(th), cy + radius * np.sin(th), "--", lw=0.8,
                    label=f"circle fit, R = {radius:.2f} m")
            ax.set_aspect("equal")
            ax.set_xlabel("x [m] (forward at t = 0)")
            ax.set_ylabel("y [m] (left)")
            ax.set_title(f"spatial robot from above: rotor_offset_y = {1e3 * d:g} mm,"
                         f" {a.turn_t:g} s")
            ax.legend(fontsize=8)
            fig.tight_layout()
            fig.savefig(a.plot, dpi=110)
            print(f"  path plot: {a.plot}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(store, fh, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
