"""Which beam model is "converged" (issue 17): median speed over 4 rotor phases per design × model.

For each design (:data:`DESIGNS`, 10 s runs, everything else Table 4.1), each model (:data:`MODELS`:
beam kind, N and numerics) and each start (:data:`STARTS`: the physical one, static equilibrium +
spin-up, and the report's stress-free one), the design runs from 4 initial rotor phases
(``head.initial_angle`` + 2πj/4, :func:`cbh_exu.evaluate.starts`, as
``task=robustness task.n_phases=4``). Per run it keeps the speed, the gait, the stress peaks (window
and whole run, with their times) and the CPU time. The rule of the issue: a candidate's median
speed stays within 3 % of ANCF-32's median (same start, default numerics) or within 2 mm/s.

``--spin-up-scan`` runs the physical start with several spin-up times (the choice of
``conf/start/physical.yaml``); ``--timing`` measures the cost of one run of every model side by
side against the report model (rigid chain N = 16, default sim, stress-free start): serial, in
rounds (every model once per round), medians over the rounds of the CPU and wall time.

Results are cached in ``bench/converged_model_study.json`` (written after every finished run,
atomically: a crash or Ctrl-C loses only the runs under way), so a rerun computes only what is
missing; ``--report`` prints the tables for bench/RESULTS.md from the cache.

    nice python bench/converged_model_study.py                  # the study (2 processes)
    nice python bench/converged_model_study.py --spin-up-scan
    nice python bench/converged_model_study.py --timing --rounds 5
    python bench/converged_model_study.py --static              # the static start vs independent
    python bench/converged_model_study.py --first-steps         # the first steps of each start
    python bench/converged_model_study.py --report [--columns rigid16 hencky24 ancf32 ...]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import yaml

HERE = Path(__file__).resolve().parent
CACHE = HERE / "converged_model_study.json"
N_PHASES = 4
T_END = 10.0
REL_RULE = 0.03  # [-] within 3 % of ANCF-32's median speed ...
ABS_RULE = 2e-3  # [m/s] ... or within 2 mm/s
REFERENCE = "ancf32"
REPORT_MODEL = "rigid16"

#: design name -> design overrides (Table 4.1 otherwise)
DESIGNS: dict[str, dict[str, float]] = {
    "table4_1": {},
    "omega20": {"omega": 20.0},
    "omega21": {"omega": 21.0},
    "compare_best": {"depth": 0.1164, "height": 0.2426, "thickness": 0.862e-3, "width": 48e-3,
                     "omega": 24.92},
    "cmaes_best": {"depth": 0.1178, "height": 0.1522, "thickness": 1.157e-3, "width": 22.4e-3,
                   "omega": 34.54, "offset_angle": -0.0585},
    "four_stage": {"depth": 0.09896, "height": 0.20618, "thickness": 0.733e-3, "width": 47.7e-3,
                   "omega": 24.84},
}


def _preset(name: str) -> dict[str, Any]:
    """The keys a ``conf/sim`` preset sets on top of ``default`` (read, not repeated here)."""
    from cbh_exu.app.config import CONF_DIR

    data = yaml.safe_load((CONF_DIR / "sim" / f"{name}.yaml").read_text())
    return {k: v for k, v in data.items() if k != "defaults"}


def models() -> dict[str, dict[str, dict[str, Any]]]:
    """model name -> group overrides (beam, sim)."""
    fast, fast_ancf = _preset("fast"), _preset("fast_ancf")
    out: dict[str, dict[str, dict[str, Any]]] = {
        "rigid16": {"beam": {"kind": "rigid_chain", "n_elements": 16}},
    }
    for n in (16, 24, 32):
        out[f"hencky{n}"] = {"beam": {"kind": "hencky_chain", "n_elements": n}}
    out["ancf16"] = {"beam": {"kind": "ancf", "n_elements": 16}}
    out["ancf32"] = {"beam": {"kind": "ancf", "n_elements": 32}}
    out["ancf64"] = {"beam": {"kind": "ancf", "n_elements": 64}}  # is ANCF-32 converged?
    for n in (16, 24, 32):
        out[f"hencky{n}_fast"] = {"beam": {"kind": "hencky_chain", "n_elements": n}, "sim": fast}
    out["ancf16_fast"] = {"beam": {"kind": "ancf", "n_elements": 16}, "sim": fast_ancf}
    # cheaper numerics of Hencky-24 at 1 ms: Newton tolerance of sim=fast_ancf, C++ contact
    h24 = {"kind": "hencky_chain", "n_elements": 24}
    out["hencky24_tol"] = {"beam": h24, "sim": {"newton_rel_tol": fast_ancf["newton_rel_tol"]}}
    out["hencky24_sym"] = {"beam": h24, "contact": {"backend": "symbolic"}}
    out["hencky24_tol_sym"] = {"beam": h24, "contact": {"backend": "symbolic"},
                               "sim": {"newton_rel_tol": fast_ancf["newton_rel_tol"]}}
    return out


MODELS = models()
#: start name -> start group (the physical one as conf/start/physical.yaml says)
STARTS: dict[str, dict[str, Any]] = {
    "physical": {},  # filled from conf/start/physical.yaml by starts()
    "report": {"kind": "stress_free", "spin_up_time": 0.0},
}
#: spin-up times [s] of --spin-up-scan (static start), designs and models it runs
SCAN_TIMES = (0.0, 0.25, 0.5, 1.0, 2.0)
SCAN_DESIGNS = ("omega21", "cmaes_best", "compare_best")
SCAN_MODELS = ("hencky16", "ancf32")
#: models and designs of --timing (the report model first)
TIMING_DESIGNS = ("table4_1", "compare_best", "cmaes_best")


def starts() -> dict[str, dict[str, Any]]:
    from cbh_exu.app.config import CONF_DIR

    out = dict(STARTS)
    out["physical"] = yaml.safe_load((CONF_DIR / "start" / "physical.yaml").read_text())
    return out


def params_dict(design: str, model: str, start: dict[str, Any], phase: int) -> dict[str, Any]:
    """The nested parameter dict of one run (JSON-able: it travels to the worker)."""
    from cbh_exu.evaluate import starts as phase_starts
    from cbh_exu.params import HopperParams

    groups = {k: dict(v) for k, v in MODELS[model].items()}
    groups.setdefault("sim", {})["t_end"] = T_END
    p = HopperParams().replace(design=DESIGNS[design], start=start, **groups)
    return phase_starts(p, N_PHASES)[phase].to_dict()


def run_one(pd: dict[str, Any]) -> dict[str, Any]:
    """Simulate one parameter dict; the figures the study keeps (plain values)."""
    from cbh_exu.analysis.metrics import compute_metrics
    from cbh_exu.params import HopperParams
    from cbh_exu.simulation import simulate

    p = HopperParams.from_dict(pd)
    c0, t0 = time.process_time(), time.perf_counter()
    res = simulate(p)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    m = compute_metrics(res)
    keep = ("ok", "reason", "success", "speed", "gait", "hop_1to1", "lifts_per_turn",
            "lift_height_median", "max_bending_stress", "t_max_stress", "max_bending_stress_run",
            "t_max_stress_run", "stress_ratio", "fallen", "steps", "newton_iterations")
    out = {k: _plain(m.get(k, math.nan)) for k in keep}
    out.update(cpu=cpu, wall=wall)
    return out


def _plain(v: Any) -> Any:
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None  # JSON has no NaN: null
    return v


def load() -> dict[str, Any]:
    return json.loads(CACHE.read_text()) if CACHE.exists() else {}


def save(cache: dict[str, Any]) -> None:
    """Write the cache atomically (a crash leaves the previous file)."""
    tmp = CACHE.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(cache, indent=1, sort_keys=True))
    os.replace(tmp, CACHE)


def label(start: dict[str, Any]) -> str:
    """The cache label of a start group: ``static_T1`` (kind, spin-up time [s])."""
    return f"{start['kind']}_T{float(start['spin_up_time']):g}"


def study_jobs(start_names: Iterable[str], designs: Iterable[str], model_names: Iterable[str]
               ) -> list[tuple[str, dict[str, Any]]]:
    st = starts()
    return [(f"{label(st[s])}|{d}|{m}|{j}", params_dict(d, m, st[s], j))
            for s in start_names for d in designs for m in model_names for j in range(N_PHASES)]


def scan_jobs() -> list[tuple[str, dict[str, Any]]]:
    out = []
    for t in SCAN_TIMES:
        st = {"kind": "static", "spin_up_time": t}
        out += [(f"{label(st)}|{d}|{m}|{j}", params_dict(d, m, st, j))
                for d in SCAN_DESIGNS for m in SCAN_MODELS for j in range(N_PHASES)]
    return out


def run_jobs(jobs: list[tuple[str, dict[str, Any]]], workers: int) -> None:
    """Run the jobs not in the cache on ``workers`` processes; save after each one."""
    cache = load()
    todo = [(k, pd) for k, pd in jobs if k not in cache]
    print(f"{len(jobs) - len(todo)} of {len(jobs)} runs cached, {len(todo)} to run", flush=True)
    if not todo:
        return
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as ex:
        pending = {ex.submit(run_one, pd): k for k, pd in todo}
        done_n = 0
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                key = pending.pop(fut)
                try:
                    cache[key] = fut.result()
                except Exception as exc:  # noqa: BLE001 -- a broken run is a result too
                    cache[key] = {"ok": False, "reason": f"study error: {exc}"}
                done_n += 1
                save(cache)
                r = cache[key]
                print(f"[{done_n}/{len(todo)} {time.perf_counter() - t0:.0f} s] {key}: speed"
                      f" {r.get('speed')} {r.get('gait')} cpu {r.get('cpu', 0):.2f} s", flush=True)


# ------------------------------------------------------------------------------------------------
# timing

def timing(rounds: int, candidates: list[str], designs: Iterable[str] = TIMING_DESIGNS) -> None:
    """Side-by-side cost of one run: every (design, model) once per round, serial; the report
    model with the report's start, the candidates with the physical start."""
    cache = load()
    st = starts()
    entries = [(d, REPORT_MODEL, "report") for d in designs]
    entries += [(d, m, "physical") for d in designs for m in candidates]
    from cbh_exu.params import HopperParams

    run_one(params_dict("table4_1", REPORT_MODEL, st["report"], 0))  # warm-up (imports)
    session = int(time.time())  # the rounds of one call pair with each other
    for r in range(rounds):
        for d, m, s in entries:
            key = f"timing|{label(st[s])}|{d}|{m}"
            pd = params_dict(d, m, st[s], 0)
            HopperParams.from_dict(pd)
            res = run_one(pd)
            cache = load()
            entry = cache.setdefault(key, {"cpu": [], "wall": [], "session": []})
            entry["cpu"].append(res["cpu"])
            entry["wall"].append(res["wall"])
            entry["session"].append(session)
            save(cache)
            print(f"round {r + 1}/{rounds} {key}: cpu {res['cpu']:.2f} s wall {res['wall']:.2f} s",
                  flush=True)


# ------------------------------------------------------------------------------------------------
# the static start and the first steps (small, printed only)

def static_table() -> None:
    """The static start of Table 4.1 per model against the independent solution of
    ``tests/sim/test_start.py`` (elastica on the contact springs): head displacement in the foot's
    frame, head error, foot sinkage and pitch."""
    import numpy as np

    sys.path.insert(0, str(HERE.parent / "tests"))
    from test_start import _table41, independent_static

    from cbh_exu.params import HopperParams
    from cbh_exu.robots.registry import build_robot
    from cbh_exu.simulation.start import static_equilibrium

    ind = independent_static(_table41())
    print("| model | N | head forward [mm] | head drop [mm] | head error x, z [mm] | foot z [mm] |"
          " foot pitch [mrad] |")
    print("|---|---|---|---|---|---|---|")
    print(f"| independent | ∞ | {ind['head_rel'][0] * 1e3:.3f} | {-ind['head_rel'][1] * 1e3:.3f} |"
          f" — | {ind['foot'][1] * 1e3:.4f} | {ind['foot'][2] * 1e3:.4f} |")
    for kind, n in (("rigid_chain", 16), ("rigid_chain", 32), ("hencky_chain", 16),
                    ("hencky_chain", 32), ("ancf", 16), ("ancf", 32), ("ancf", 64)):
        p = HopperParams().replace(beam={"kind": kind, "n_elements": n}, start={"kind": "static"})
        st, robot = static_equilibrium(p), build_robot(p)
        z = np.zeros((1, robot.n))
        kin, kin0 = robot.kinematics(st.q[None], z), robot.kinematics(z, z)
        f = kin["foot"][0]
        c, s_ = math.cos(f[2]), math.sin(f[2])
        rel = np.array([[c, s_], [-s_, c]]) @ (kin["head"][0] - f[:2]) - kin0["head"][0]
        err = (kin["head"][0] - ind["head"]) * 1e3
        print(f"| {kind} | {n} | {rel[0] * 1e3:.3f} | {-rel[1] * 1e3:.3f} | {err[0]:+.3f},"
              f" {err[1]:+.3f} | {f[1] * 1e3:.4f} | {f[2] * 1e3:.4f} |")


def first_steps() -> None:
    """σ_max at t = 0 and 1 ms, the rotor speed after the first step and its largest excess over
    the command in the first 0.6 s (phase 0), per design, model and start."""
    import numpy as np

    from cbh_exu.analysis.stress import beam_stress
    from cbh_exu.params import HopperParams
    from cbh_exu.simulation import simulate
    from cbh_exu.simulation.start import spin_up_factor

    print("| design | model | start | σ(0) [MPa] | σ(1 ms) [MPa] | rotor after step 1 [rad/s] |"
          " max excess [rad/s] |")
    print("|---|---|---|---|---|---|---|")
    for design in ("table4_1", "cmaes_best"):
        for model in ("rigid16", "hencky32", "ancf16", "ancf32"):
            for st in ({"kind": "stress_free", "spin_up_time": 0.0},
                       {"kind": "static", "spin_up_time": 0.0},
                       {"kind": "static", "spin_up_time": 0.5}):
                p = HopperParams.from_dict(params_dict(design, model, st, 0))
                res = simulate(p.replace(sim={"t_end": 0.6}))
                tr = res.trajectory
                sig = beam_stress(res.robot, tr.q).sigma.max(axis=1) / 1e6
                w = p.head.direction * res.robot.kinematics(tr.q, tr.qt)["rotor_rel_omega"]
                cmd = np.array([p.design.omega * spin_up_factor(t, st["spin_up_time"])
                                for t in tr.t])
                print(f"| {design} | {model} | {label(st)} | {sig[0]:.1f} | {sig[1]:.1f} |"
                      f" {w[1]:.2f} | {np.max(w - cmd):.2f} |", flush=True)


# ------------------------------------------------------------------------------------------------
# report

def _med(values: list[float]) -> float:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(vals) if vals else math.nan


def summary(cache: dict[str, Any], start: str, design: str, model: str) -> dict[str, Any] | None:
    runs = [cache.get(f"{start}|{design}|{model}|{j}") for j in range(N_PHASES)]
    if any(r is None for r in runs):
        return None
    speeds = [r.get("speed") if r.get("ok") else None for r in runs]
    good = [v for v in speeds if v is not None]
    gaits = "".join({"hop_1to1": "H", "hop_other": "o", "shuffle": "s"}.get(r.get("gait"), "x")
                    for r in runs)
    return {"median": _med(speeds), "min": min(good) if good else math.nan,
            "max": max(good) if good else math.nan, "gaits": gaits,
            "cpu": _med([r.get("cpu") for r in runs]),
            "stress": max((r.get("max_bending_stress") or math.nan) for r in runs),
            "stress_run": max((r.get("max_bending_stress_run") or math.nan) for r in runs),
            "t_stress_run": [r.get("t_max_stress_run") for r in runs],
            "t_stress": [r.get("t_max_stress") for r in runs],
            "n_failed": sum(not r.get("ok") for r in runs)}


def passes(s: dict[str, Any], ref: dict[str, Any]) -> bool:
    return abs(s["median"] - ref["median"]) <= max(REL_RULE * abs(ref["median"]), ABS_RULE)


def report(cache: dict[str, Any], only: list[str] | None = None) -> None:
    """Print the tables (markdown); ``only``: these models' columns (default: every model run)."""
    st = starts()
    for name in ("physical", "report"):
        start = label(st[name])
        print(f"\n### start = {name} ({start}): median speed [mm/s] over {N_PHASES} phases"
              " (min…max), gaits (H 1:1 hop, o other hop, s shuffle, x fell or failed: no"
              " speed), ✓ = within 3 % / 2 mm/s of"
              f" {REFERENCE}, CPU per run [s]\n")
        names = [m for m in (only or MODELS) if summary(cache, start, next(iter(DESIGNS)), m)]
        print("| design | " + " | ".join(names) + " |")
        print("|---|" + "---|" * len(names))
        fails = dict.fromkeys(names, 0)
        for d in DESIGNS:
            ref = summary(cache, start, d, REFERENCE)
            cells = []
            for m in names:
                s = summary(cache, start, d, m)
                if s is None:
                    cells.append("—")
                    continue
                ok = ref is not None and passes(s, ref)
                fails[m] += 0 if ok else 1
                cells.append(f"{1e3 * s['median']:.1f} ({1e3 * s['min']:.1f}…{1e3 * s['max']:.1f})"
                             f" {s['gaits']} {'✓' if ok else '✗'} {s['cpu']:.2f}")
            print(f"| {d} | " + " | ".join(cells) + " |")
        print("| designs failing the rule | " + " | ".join(str(fails[m]) for m in names) + " |")
        print("\nstress [MPa]: window peak (max over phases) / whole-run peak, t of the run's peak")
        print("| design | " + " | ".join(names) + " |")
        print("|---|" + "---|" * len(names))
        for d in DESIGNS:
            cells = []
            for m in names:
                s = summary(cache, start, d, m)
                if s is None:
                    cells.append("—")
                    continue
                ts = [t for t in s["t_stress_run"] if t is not None]
                cells.append(f"{s['stress'] / 1e6:.0f} / {s['stress_run'] / 1e6:.0f}"
                             f" @{min(ts):.2f}…{max(ts):.2f} s" if ts else "—")
            print(f"| {d} | " + " | ".join(cells) + " |")
    scan = [k for k in cache if k.startswith("static_T") and not k.startswith("timing")]
    if scan:
        print("\n### spin-up scan (static start): median speed [mm/s], gaits, window stress /"
              " run stress [MPa] with the run peak's time [s]\n")
        print("| T [s] | " + " | ".join(f"{d} {m}" for d in SCAN_DESIGNS for m in SCAN_MODELS)
              + " |")
        print("|---|" + "---|" * (len(SCAN_DESIGNS) * len(SCAN_MODELS)))
        for t in SCAN_TIMES:
            cells = []
            for d in SCAN_DESIGNS:
                for m in SCAN_MODELS:
                    s = summary(cache, f"static_T{t:g}", d, m)
                    if s is None:
                        cells.append("—")
                        continue
                    ts = [x for x in s["t_stress_run"] if x is not None]
                    cells.append(f"{1e3 * s['median']:.1f} {s['gaits']}"
                                 f" {s['stress'] / 1e6:.0f}/{s['stress_run'] / 1e6:.0f}"
                                 f" @{max(ts) if ts else math.nan:.2f}")
            print(f"| {t:g} | " + " | ".join(cells) + " |")
    tim = {k: v for k, v in cache.items() if k.startswith("timing|")}
    if tim:
        print("\n### cost of one 10 s run (serial, in rounds: the report model and every candidate"
              " once per round) [s]: medians; ratio = median over the rounds of candidate /"
              " report model of the same round (min…max)\n")
        print("| design | model | start | rounds | CPU | wall | CPU ratio | wall ratio |")
        print("|---|---|---|---|---|---|---|---|")
        for d in TIMING_DESIGNS:
            base = tim.get(f"timing|{label(st['report'])}|{d}|{REPORT_MODEL}")
            if base is None:
                continue
            for k, v in tim.items():
                _, s, dd, m = k.split("|")
                if dd != d:
                    continue
                rc, rw = _paired(v, base, "cpu"), _paired(v, base, "wall")
                print(f"| {d} | {m} | {s} | {len(v['cpu'])} | {statistics.median(v['cpu']):.2f} |"
                      f" {statistics.median(v['wall']):.2f} | {_ratio_text(rc)} |"
                      f" {_ratio_text(rw)} |")


def _paired(entry: dict[str, list], base: dict[str, list], what: str) -> list[float]:
    """``entry``'s values over the report model's of the same session and round."""
    def rounds(e: dict[str, list]) -> dict[tuple[int, int], float]:
        out, seen = {}, {}
        for sess, v in zip(e["session"], e[what], strict=True):
            i = seen[sess] = seen.get(sess, -1) + 1
            out[(sess, i)] = v
        return out

    a, b = rounds(entry), rounds(base)
    return [a[k] / b[k] for k in a if k in b]


def _ratio_text(r: list[float]) -> str:
    return f"{statistics.median(r):.2f} ({min(r):.2f}…{max(r):.2f})" if r else "—"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2, help="processes (at most 2 on this machine)")
    ap.add_argument("--starts", nargs="*", default=["physical", "report"])
    ap.add_argument("--designs", nargs="*", default=list(DESIGNS))
    ap.add_argument("--models", nargs="*", default=[m for m in MODELS if m != "ancf64"
                                                    and not m.startswith("hencky24_")])
    ap.add_argument("--spin-up-scan", action="store_true")
    ap.add_argument("--timing", action="store_true")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--timing-designs", nargs="*", default=list(TIMING_DESIGNS))
    ap.add_argument("--candidates", nargs="*",
                    default=["hencky16", "hencky24", "hencky32", "ancf16", "hencky16_fast",
                             "hencky24_fast", "hencky32_fast"])
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--static", action="store_true", help="the static start's table")
    ap.add_argument("--first-steps", action="store_true", help="the first steps' table")
    ap.add_argument("--columns", nargs="*", default=None, help="--report: these models only")
    a = ap.parse_args(argv)
    if a.report:
        report(load(), a.columns)
        return 0
    if a.static:
        static_table()
        return 0
    if a.first_steps:
        first_steps()
        return 0
    workers = max(1, min(2, a.workers))
    if a.timing:
        timing(a.rounds, a.candidates, a.timing_designs)
    elif a.spin_up_scan:
        run_jobs(scan_jobs(), workers)
    else:
        run_jobs(study_jobs(a.starts, a.designs, a.models), workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
