"""Performance figures of one run, computed from its trajectory.

:data:`METRICS` is the table of every metric: its unit and meaning, the one place of these facts
(every results table's columns, ``metrics.json``, the metrics table on stdout, plot labels and
the FMU read it). :func:`compute_metrics` gives a run's; a design's over one or K starts adds
the start summary (:mod:`cbh_exu.evaluate`).

Runs shorter than the default 8 s window use their last 80 % (:func:`window_start`); a window
set longer than the run is refused by :func:`cbh_exu.checks.physical_problems`. The metrics of
the steady motion come from that window: speed, gait, rotor tracking, power and the bending
stress (``max_bending_stress``, ``stress_ratio``, ``yielded``, ``t_max_stress``,
``max_stress_position``): a start is not the design's steady load (the stress-free start's fall
peaks far above or below the hop's, depending on the beam model: bench/RESULTS.md, section
"The converged model (issue 17)"). ``success`` uses the window's yield. The whole run's peak,
the start included, is ``max_bending_stress_run`` (and ``t_max_stress_run``).

The lateral metrics (``lateral_drift``, ``heading_change``, ``path_speed``, ``heading_per_metre``,
``max_roll``, ``fell_sideways``: :func:`lateral_metrics`) come from the kinematics' ``foot_y``,
``foot_yaw`` and ``foot_roll`` (the spatial robot, ``robot.kind=spatial``); a planar
robot has none of them and its lateral metrics are exactly 0 and False.

Gait detection uses the contact states the simulation recorded (the report's contact law decides
stance per point): the CBH hops on one foot edge (Table 4.1: the back edge lifts 2-3 cm once per
rotor turn while the front edge slides), so a hop is counted per edge, not as a flight of the
whole foot. Near resonance several gaits coexist and the initial state decides which one a run
ends in (``task=robustness``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..params import window_start  # noqa: F401 -- the window rule (with the parameters: one place)
from .stress import stress_metrics

if TYPE_CHECKING:
    from ..simulation.recording import Result


#: |lift-offs per rotor turn − 1| up to which a gait counts as a 1:1 hop
HOP_1TO1_TOLERANCE = 0.1
#: [m] median apex height of the lifting edge's airborne phases below which lifts are chatter
HOP_MIN_HEIGHT = 5e-3


#: [rad] |roll| of the foot from which a run fell sideways (the foot on its long edge)
FELL_ROLL = 0.5 * math.pi


#: metric key → (unit, meaning): every key of :func:`compute_metrics` ("" unit: dimensionless,
#: a flag or a word). The speed is the report's criterion; "the window" is the last
#: ``sim.speed_window`` seconds of the run (:func:`window_start`).
METRICS: dict[str, tuple[str, str]] = {
    "ok": ("", "solver status: false when the run failed (see reason)"),
    "reason": ("", "why the run failed ('' when ok)"),
    "success": ("", "ran to the end, did not fall (fallen, fell_sideways) and the beam did not"
                    " yield in the window (false for every failed run); in every CSV table"
                    " (success_code): 1 succeeded, 0 ran but fell or yielded, -1 failed"),
    "speed": ("m/s", "forward (+x) distance of the foot's middle over the window divided by the"
                     " window; for a fallen run up to the fall (the report's MATLAB); NaN when the"
                     " run failed (the report's -1 with NaN performance) or fell before the window"
                     " opened (nothing measured: 0 would be a real speed)"),
    "distance": ("m", "forward distance in the window (NaN where speed is NaN)"),
    "fallen": ("", "the head touched the ground: either end of the top element (the head's"
                   " extent) reached z <= 0"),
    "t_fall": ("s", "first time the head touched the ground (NaN if never)"),
    "hop_height_mean": ("m", "mean apex height of a contact point (foot edge) over its airborne"
                             " phases that lift off in the window (the CBH often rocks: one edge"
                             " lifts)"),
    "hop_height_max": ("m", "max apex height of a contact point over its airborne phases that"
                            " lift off in the window"),
    "hop_frequency": ("Hz", "lift-offs per second of the edge that lifts most often"),
    "duty_factor": ("", "stance fraction, averaged over the contact points"),
    "omega_error_rms": ("rad/s", "RMS of rotor speed minus command, in the window"),
    "omega_error_max": ("rad/s", "max |rotor speed - command| in the window"),
    "motor_power_mean": ("W", "mean mechanical motor power T*omega_rel, in the window"),
    "cost_of_transport": ("", "motor energy / (m*g*distance) in the window (|distance|)"),
    "total_mass": ("kg", "the robot's mass"),
    "lifts_per_turn": ("", "lift-offs of the lifting edge (the contact point that lifts most"
                           " often) per rotor turn relative to the head"),
    "lift_height_median": ("m", "median apex height of the lifting edge's airborne phases"),
    "lifting_point": ("", "index of the lifting edge (0 = back edge, last = front edge)"),
    "flight_share": ("", "share of the window with every contact point airborne"),
    "slide_share": ("", "share of the contact points' stance time spent sliding"),
    "hop_1to1": ("", "1:1 hop: the lifting edge lifts once per rotor turn (+-10 %) by a median"
                     " apex >= 5 mm (gait_metrics)"),
    "gait": ("", "hop_1to1; hop_other (lifts >= 5 mm, not one per turn, e.g. every other turn);"
                 " shuffle (no lift of 5 mm)"),
    "max_bending_stress": ("Pa", "largest bending stress E*(t/2)*|dkappa| in the beam in the"
                                 " window (up to a fall; cbh_exu.analysis.stress); NaN when the"
                                 " run ended before the window"),
    "stress_ratio": ("", "max_bending_stress / design.yield_strength (>= 1: yields)"),
    "yielded": ("", "stress_ratio >= 1: the beam yields in the window (the run is then not a"
                    " success)"),
    "t_max_stress": ("s", "when the window's peak stress occurred"),
    "max_stress_position": ("", "where: arc length from the foot / elastic beam length"),
    "max_bending_stress_run": ("Pa", "largest bending stress over the whole run from t = 0 (up to"
                                     " a fall), the start included"),
    "t_max_stress_run": ("s", "when the whole run's peak stress occurred"),
    # lateral motion (the spatial robot, robot.kind=spatial; the planar robot has no lateral
    # coordinate: exactly 0 / False, path_speed its forward path)
    "lateral_drift": ("m", "lateral (+y, to the left) displacement of the foot's middle over the"
                           " window, end minus start (NaN where speed is NaN; planar: 0)"),
    "heading_change": ("rad", "change of the foot's heading (yaw, + counter-clockwise seen from"
                              " above) over the window, end minus start (NaN where speed is NaN;"
                              " planar: 0)"),
    "path_speed": ("m/s", "length of the foot middle's path in the ground plane over the window"
                          " divided by the window (the path through its positions once per"
                          " rotor turn, which leaves out the hop's back-and-forth; a turning"
                          " robot's speed along its circle where speed is the x chord's); NaN"
                          " where speed is NaN"),
    "heading_per_metre": ("rad/m", "heading_change per metre of that path: the path's curvature"
                                   " 1/R (+ turning left; 0 straight; NaN without a path)"),
    "max_roll": ("rad", "largest |roll| of the foot (+ left side up) over the whole run from"
                        " t = 0 (planar: 0)"),
    "fell_sideways": ("", "the robot went over a long edge of its foot: |roll| reached pi/2 (the"
                          " foot stood on its edge) at some time of the run. Statically it tips"
                          " once its centre of mass h above the foot passes the lower edge,"
                          " |roll| > atan(W/2/h) (0.59 rad for Table 4.1), but a run released"
                          " just beyond that came back (bench/RESULTS.md); from pi/2 on the"
                          " model (contact only at the foot's corners) cannot right it. A robot"
                          " on its side is not hopping: no success (planar: False)"),
    "wall_time": ("s", "wall-clock time of the run (of an evaluation's runs: their sum)"),
    "steps": ("", "time steps taken"),
    "newton_iterations": ("", "Newton iterations over the run"),
    # a design's evaluation over its starts (cbh_exu.evaluate: one start or robust = K)
    "speed_median": ("m/s", "median speed over the starts that ran (one start: its speed)"),
    "speed_min": ("m/s", "lowest speed over the starts that ran"),
    "speed_max": ("m/s", "highest speed over the starts that ran"),
    "hop_fraction": ("", "share of the starts whose gait is a 1:1 hop"),
    "success_fraction": ("", "share of the starts that succeeded"),
    "n_starts": ("", "number of starts (initial rotor phases) of the evaluation"),
}


def metric_label(key: str, text: str | None = None) -> str:
    """An axis label of metric ``key`` with its unit from :data:`METRICS`: ``speed [m/s]``
    (``text`` instead of the key's name; dimensionless: ``[-]``)."""
    unit = METRICS[key][0] or "-"
    return f"{text or key.replace('_', ' ')} [{unit}]"


def lateral_metrics(kin: dict[str, np.ndarray], i0: int, i1: int, duration: float,
                    measured: bool) -> dict[str, Any]:
    """The lateral metrics of :data:`METRICS` from a robot's kinematics ``kin`` (the planar
    robot's have no ``foot_y``: its lateral motion is 0): the window is the samples
    ``i0``..``i1`` (``duration`` [s] the speed's window length), ``measured`` false where the
    speed is NaN (a failed run, a fall before the window). ``fell_sideways``: |roll| reached
    :data:`FELL_ROLL`."""
    foot = kin["foot"]
    n = len(foot)
    zeros = np.zeros(n)
    y = kin.get("foot_y", zeros)
    yaw = kin.get("foot_yaw", zeros)
    roll = kin.get("foot_roll", zeros)
    max_roll = float(np.max(np.abs(roll))) if n else math.nan
    out: dict[str, Any] = {"max_roll": max_roll, "fell_sideways": bool(max_roll >= FELL_ROLL)}
    nan = math.nan
    if not measured or i1 <= i0:
        out.update(lateral_drift=nan, heading_change=nan, path_speed=nan, heading_per_metre=nan)
        return out
    sl = slice(i0, i1 + 1)
    # the path through the positions once per rotor turn (and the window's ends)
    turns = np.floor(np.abs(kin["rotor_rel_angle"][sl] - kin["rotor_rel_angle"][i0])
                     / (2.0 * math.pi))
    at = np.concatenate([[0], np.flatnonzero(np.diff(turns) > 0) + 1, [i1 - i0]])
    xy = np.stack([foot[sl, 0], y[sl]], axis=1)[np.unique(at)]
    path = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    heading = float(yaw[i1] - yaw[i0])
    out.update(lateral_drift=float(y[i1] - y[i0]), heading_change=heading,
               path_speed=path / duration,
               heading_per_metre=heading / path if path > 0 else nan)
    return out


def success_code(m: Mapping[str, Any]) -> int:
    """The ``success`` column of every table: 1 succeeded, 0 ran through but fell or yielded,
    -1 failed (did not run through: ``ok`` false). One encoding for results.csv, trials.csv,
    robustness.csv, continuation.csv, fidelity.csv, gait_map.csv, lateral.csv (the report's
    MATLAB returns -1 for a failed run)."""
    if not m.get("ok", False):
        return -1
    return 1 if m.get("success", False) else 0


def gait_metrics(contact_state: np.ndarray, z_points: np.ndarray,
                 rotor_rel_angle: np.ndarray) -> dict[str, Any]:
    """Lifts per rotor turn, flight and slide shares, ``hop_1to1`` and ``gait`` of a window.

    ``contact_state`` (T, points): 0 air, 1 stick, 2 slide; ``z_points`` (T, points) [m] the
    contact points' heights; ``rotor_rel_angle`` (T,) [rad] the rotor angle relative to the head.
    The *lifting edge* is the contact point with the most lift-offs (the CBH often hops on one
    edge, the other one sliding); a 1:1 hop lifts it once per rotor turn
    (|lifts_per_turn − 1| <= :data:`HOP_1TO1_TOLERANCE`) by a median apex of at least
    :data:`HOP_MIN_HEIGHT`.
    """
    st = np.asarray(contact_state)
    nan = math.nan
    if st.ndim != 2 or st.shape[0] < 2:
        return {"lifts_per_turn": nan, "lift_height_median": nan, "flight_share": nan,
                "slide_share": nan, "hop_1to1": False, "gait": "undefined"}
    air = st == 0
    turns = abs(float(rotor_rel_angle[-1] - rotor_rel_angle[0])) / (2.0 * math.pi)
    best_j, best_apexes = 0, []
    for j in range(st.shape[1]):
        a = air[:, j].astype(np.int8)
        starts = np.flatnonzero(np.diff(a) == 1) + 1
        ends = np.flatnonzero(np.diff(a) == -1) + 1
        apexes = [float(np.max(z_points[k0:next((e for e in ends if e > k0), len(a)), j]))
                  for k0 in starts]
        if len(apexes) > len(best_apexes):
            best_j, best_apexes = j, apexes
    lifts = len(best_apexes)
    per_turn = lifts / turns if turns > 0 else nan
    height = float(np.median(best_apexes)) if best_apexes else 0.0
    stance = ~air
    slide = float(np.sum(st == 2) / np.sum(stance)) if np.any(stance) else nan
    lifting = lifts > 0 and height >= HOP_MIN_HEIGHT
    hop = bool(lifting and abs(per_turn - 1.0) <= HOP_1TO1_TOLERANCE)
    gait = "hop_1to1" if hop else ("hop_other" if lifting else "shuffle")
    return {"lifts_per_turn": float(per_turn), "lift_height_median": height,
            "lifting_point": int(best_j), "flight_share": float(np.mean(np.all(air, axis=1))),
            "slide_share": slide, "hop_1to1": hop, "gait": gait}


def compute_metrics(res: Result, window: tuple[float, float] | None = None) -> dict[str, Any]:
    """All metrics of one run (the keys of the table above but the start summary; NaN where
    undefined).

    ``window`` = (t0, t1) [s] measures over that window of the trajectory instead of the run's
    last ``sim.speed_window`` seconds, as if the run had ended at t1 (a segment of a longer
    run: the continuation of a frequency sweep).
    """
    p = res.params
    out: dict[str, Any] = {"ok": bool(res.ok), "reason": res.reason, "success": False,
                           "speed": math.nan, "fallen": False, "t_fall": math.nan,
                           "wall_time": float(res.wall_time), "steps": int(res.steps),
                           "newton_iterations": int(res.newton_iterations)}
    tr, robot = res.trajectory, res.robot
    if tr is None or robot is None or len(tr.t) < 2:
        return out
    t, q, qt = tr.t, tr.q, tr.qt
    t_end = p.sim.t_end
    if window is not None:  # the run as if it had ended at t1
        t_end = float(window[1])
        k = int(np.searchsorted(t, t_end + 1e-9 * max(1.0, abs(t_end)), side="right"))
        t, q, qt = t[:k], q[:k], qt[:k]
        tr = type(tr)(t, q, qt, tr.contact_fx[:k], tr.contact_fz[:k], tr.contact_state[:k])
        if len(t) < 2:
            return out
    kin = robot.kinematics(q, qt)
    top_z = np.minimum(kin["nodes"][:, -1, 1], kin["nodes"][:, -2, 1])
    fallen_idx = np.flatnonzero(top_z <= 0.0)
    fallen = fallen_idx.size > 0
    t_end_reached = t[-1]
    t0 = window_start(t_end, p.sim.speed_window) if window is None else float(window[0])
    i0 = min(int(np.searchsorted(t, t0 - (0.0 if window is None else 1e-9))), len(t) - 1)
    i1 = int(fallen_idx[0]) if fallen else len(t) - 1
    x = kin["foot"][:, 0]
    duration = t_end - t0
    # a failed run (the report's -1) or a fall before the window: no speed was measured
    distance = float(x[i1] - x[i0]) if i1 > i0 and res.ok else math.nan
    # stress: the window's (steady metrics, the yield check) and the whole run's (the start)
    out.update(stress_metrics(p, robot, t[:i1 + 1], q[:i1 + 1],
                              {"foot": kin["foot"][:i1 + 1], "angles": kin["angles"][:i1 + 1]},
                              window_from=i0 if i1 > i0 else i1 + 1))
    yielded = bool(out["stress_ratio"] >= 1.0)
    out.update(lateral_metrics(kin, i0, i1, duration, math.isfinite(distance)))
    out.update(fallen=bool(fallen), t_fall=float(t[fallen_idx[0]]) if fallen else math.nan,
               speed=distance / duration, distance=distance, yielded=yielded,
               success=bool(res.ok and not fallen and not yielded and not out["fell_sideways"]
                            and t_end_reached >= t_end - 0.5 * p.sim.dt))

    if i1 <= i0:  # ended (fell or failed) before the window: no window metrics
        return out
    sl = slice(i0, i1 + 1)
    dur = t[i1] - t[i0]
    stance = tr.contact_state[sl] > 0  # (T, points)
    out["duty_factor"] = float(np.mean(stance)) if stance.size else math.nan
    # lift-offs and apexes per contact point: height of the point over its airborne phases that
    # lift off in the window (a flight under way at the window start may be past its apex)
    foot = kin["foot"][sl]
    apexes: list[float] = []
    lift_counts = []
    for j, pt in enumerate(robot.points):
        z_pt = foot[:, 1] + pt.local_x * np.sin(foot[:, 2])
        air = ~stance[:, j]
        edges = np.diff(air.astype(np.int8))
        starts = list(np.flatnonzero(edges == 1) + 1)
        ends = list(np.flatnonzero(edges == -1) + 1)
        lift_counts.append(int(np.sum(edges == 1)))
        for k0 in starts:
            k1 = next((e for e in ends if e > k0), len(air))
            apexes.append(float(np.max(z_pt[k0:k1])))
    out["hop_frequency"] = float(max(lift_counts) / dur) if dur > 0 and lift_counts else math.nan
    z_pts = np.stack([foot[:, 1] + pt.local_x * np.sin(foot[:, 2]) for pt in robot.points], axis=1)
    out.update(gait_metrics(tr.contact_state[sl], z_pts, kin["rotor_rel_angle"][sl]))
    out["hop_height_mean"] = float(np.mean(apexes)) if apexes else 0.0
    out["hop_height_max"] = float(np.max(apexes)) if apexes else 0.0

    w_rel = kin["rotor_rel_omega"][sl]
    cmd = p.head.direction * p.design.omega
    err = w_rel - cmd
    out["omega_error_rms"] = float(np.sqrt(np.mean(err**2)))
    out["omega_error_max"] = float(np.max(np.abs(err)))
    torque = p.head.gain_k_ctrl * (cmd - w_rel)
    power = torque * w_rel
    out["motor_power_mean"] = float(np.mean(power))
    energy = float(np.trapezoid(power, t[sl])) if dur > 0 else math.nan
    weight = robot.total_mass() * p.sim.gravity_g
    out["cost_of_transport"] = (energy / (weight * abs(distance))
                                if abs(distance) > 1e-12 else math.inf
                                ) if math.isfinite(distance) and weight > 0 else math.nan
    out["total_mass"] = robot.total_mass()
    return out
