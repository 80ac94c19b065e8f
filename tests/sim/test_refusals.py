"""Physically impossible input is refused before the run; failed runs have NaN speed; long work
shows progress (issue 12, "Physics that cannot be").

References are computed here from the report's numbers and plane geometry (tests/support/helpers.py,
the semicircle's joints at equal angles), not taken from the code under test.
"""

from __future__ import annotations

import math

import pytest
from support import helpers as h

from cbh_exu.checks import MAX_SINKAGE_FRACTION, problems, validate
from cbh_exu.evaluate import evaluate
from cbh_exu.params import HopperParams, ParameterError
from cbh_exu.simulation import (
    MAX_RECORD_BYTES,
    Simulation,
    check_run_size,
    record_bytes_per_sample,
    run_size_problems,
    simulate,
)
from cbh_exu.simulation import run as sim_module

BASE = HopperParams()  # Table 4.1: semicircle R = 0.15 m, 16 rigid elements
N = h.N_ELEM


def joint_z(k: int, offset: float = 0.0) -> float:
    """Height of joint k of the semicircle (equal chords = equal angles π/N), rotated CCW."""
    phi = k * math.pi / N
    x, z = -h.RADIUS * math.sin(phi), h.RADIUS * (1 - math.cos(phi))
    return x * math.sin(offset) + z * math.cos(offset)


def only(found: list[str], *words: str) -> str:
    assert len(found) == 1, found
    for w in words:
        assert w in found[0], (w, found[0])
    assert "\n" not in found[0]
    return found[0]


# ------------------------------------------------------------------------------------------------
# a design that starts inside the ground


def test_table_4_1_is_fine() -> None:
    assert problems(BASE) == []


def test_offset_limit_is_where_the_first_joint_reaches_the_ground() -> None:
    # CCW rotation lowers joint 1 (at polar angle π − π/(2N)) to the ground at offset π/(2N): the
    # end of the report's OffsAngle.m sweep (linspace(0, pi/32))
    limit = math.pi / (2 * N)
    assert joint_z(1, limit) == pytest.approx(0.0, abs=1e-15)
    assert problems(BASE.replace(design={"offset_angle": limit})) == []
    assert joint_z(1, limit + 1e-4) < 0
    msg = only(problems(BASE.replace(design={"offset_angle": limit + 1e-4})),
               "inside the ground", "design.offset_angle", "joint 1 of 16")
    assert f"{limit:.4g}" in msg and f"{-math.pi / 2:.4g}" in msg  # the allowed range


@pytest.mark.parametrize("offset", [3.14, -1.6, 2.0])
def test_head_in_the_ground_is_refused(offset: float) -> None:
    z_head = min(joint_z(N - 1, offset), joint_z(N, offset))
    assert z_head <= 0
    only(problems(BASE.replace(design={"offset_angle": offset})), "inside the ground", "head",
         "design.offset_angle", f"{z_head:.3g}")


def test_polyline_below_the_ground_is_refused() -> None:
    down = ((0.0, 0.0), (-0.1, -0.05), (-0.1, 0.25), (0.0, 0.3))
    up = ((0.0, 0.0), (-0.1, 0.05), (-0.1, 0.25), (0.0, 0.3))
    p = BASE.replace(design={"shape": "polyline", "points": down}, beam={"n_elements": 8})
    only(problems(p), "inside the ground", "design.points")
    assert problems(p.replace(design={"points": up})) == []


def test_curve_that_cannot_be_cut_is_refused_before_the_build() -> None:
    fold = ((0.0, 0.0), (0.1, -0.05), (-0.05, 0.3))
    p = BASE.replace(design={"shape": "polyline", "points": fold}, beam={"n_elements": 8})
    only(problems(p), "beam.n_elements=8", "equal-chord")


# ------------------------------------------------------------------------------------------------
# a ground that cannot carry the robot


def k_z_limit() -> float:
    """k_z at which the static sinkage m·g/(4·k_z) is the stated fraction of the head height."""
    head_height = 0.5 * (joint_z(N - 1) + joint_z(N))
    weight = h.total_mass_ref() * h.G
    return weight / (4 * MAX_SINKAGE_FRACTION * head_height)


def test_report_contact_sinks_a_few_mm() -> None:
    sink = h.total_mass_ref() * h.G / (4 * h.K_Z)
    assert 4e-3 < sink < 5e-3  # 4.3 mm: well inside the bound
    assert h.K_Z > 3 * k_z_limit()


@pytest.mark.parametrize("k_z", [0.0, 1.0, 10.0])
def test_soft_ground_is_refused(k_z: float) -> None:
    msg = only(problems(BASE.replace(contact={"k_z": k_z})), "contact.k_z", "cannot carry")
    assert f"{k_z_limit():.3g}" in msg  # the way out: the smallest k_z that carries it


def test_sinkage_bound_is_sharp() -> None:
    lim = k_z_limit()
    assert problems(BASE.replace(contact={"k_z": 1.001 * lim})) == []
    only(problems(BASE.replace(contact={"k_z": 0.999 * lim})), "contact.k_z")


def test_zero_gravity_is_refused_not_a_metrics_error() -> None:
    p = BASE.replace(sim={"gravity_g": 0.0, "t_end": 0.2})
    only(problems(p), "sim.gravity_g", "> 0")
    res = simulate(p)
    assert not res.ok and "sim.gravity_g" in res.reason
    assert "division" not in res.reason


def test_physical_checks_can_be_skipped_on_purpose() -> None:
    p = BASE.replace(contact={"k_z": 0.0}, sim={"gravity_g": 0.0})
    assert problems(p, physical=False) == []
    assert validate(p, physical=False) is p
    with pytest.raises(ParameterError, match="sim.gravity_g"):
        validate(p)


# ------------------------------------------------------------------------------------------------
# the speed window


def test_speed_window_longer_than_the_run_is_refused() -> None:
    only(problems(BASE.replace(sim={"speed_window": 20.0, "t_end": 3.0})), "sim.speed_window",
         "sim.t_end")
    only(problems(BASE.replace(sim={"speed_window": 3.0, "t_end": 3.0})), "sim.speed_window")
    assert problems(BASE.replace(sim={"speed_window": 2.0, "t_end": 3.0})) == []
    # the default window on a short run: its last 80 % (documented), not an error
    assert problems(BASE.replace(sim={"t_end": 3.0})) == []


def test_speed_window_shorter_than_a_sample_is_refused() -> None:
    only(problems(BASE.replace(sim={"speed_window": 0.05, "record_every": 100})),
         "sim.speed_window", "record_every")


# ------------------------------------------------------------------------------------------------
# the size of a run


def test_recorded_bytes_estimate_is_what_a_run_records() -> None:
    sim = Simulation(BASE.replace(sim={"t_end": 0.05, "record_every": 3}))
    res = sim.run()
    tr = res.trajectory
    n, npts = sim.robot.n, len(sim.robot.points)
    measured = sum(a.nbytes for a in (tr.t, tr.q, tr.qt, tr.contact_fx, tr.contact_fz,
                                      tr.contact_state))
    assert len(tr.t) == 50 // 3 + 1
    assert measured == len(tr.t) * record_bytes_per_sample(n, npts)


def test_absurd_run_size_is_refused_with_the_way_out() -> None:
    n, npts = 54, 2
    per = 8 * (1 + 2 * n + 2 * npts) + npts
    p = BASE.replace(sim={"t_end": 300.0})
    assert 300_001 * per > MAX_RECORD_BYTES
    msg = only(run_size_problems(p, n, npts), "sim.record_every=2", "MB")
    assert msg.startswith("the run would record")
    assert run_size_problems(p.replace(sim={"record_every": 2}), n, npts) == []
    tiny = BASE.replace(sim={"dt": 1e-7})
    msg = only(run_size_problems(tiny, n, npts), "GB")
    every = int(msg.split("sim.record_every=")[1].split()[0])
    assert run_size_problems(tiny.replace(sim={"record_every": every}), n, npts) == []
    assert run_size_problems(tiny.replace(sim={"record_every": every - 1}), n, npts) != []


def test_run_size_is_checked_before_the_run() -> None:
    p = BASE.replace(sim={"dt": 1e-7, "t_end": 0.5})  # 5e6 steps: within MAX_STEPS
    with pytest.raises(ParameterError, match="record_every"):
        check_run_size(p)
    with pytest.raises(ParameterError, match="record_every"):
        Simulation(p)
    Simulation(p, record=False)  # nothing recorded (the FMU): not refused
    res = simulate(p)
    assert not res.ok and "record_every" in res.reason and res.steps == 0


# ------------------------------------------------------------------------------------------------
# failed runs have NaN speed


def failing_after(monkeypatch, t_fail: float) -> None:
    """Make every Simulation fail at t_fail (as a non-finite state would)."""
    orig = Simulation.post_step

    def post_step(self, mbs, t):
        if t > t_fail:
            self.failure = f"test failure at t = {t:.3g} s"
            return False
        return orig(self, mbs, t)

    monkeypatch.setattr(Simulation, "post_step", post_step)


def test_failed_run_has_nan_speed(monkeypatch) -> None:
    failing_after(monkeypatch, 1.5)  # inside the window [0.6, 3] s of a 3 s run
    res = evaluate(BASE.replace(design={"omega": 20.0}, sim={"t_end": 3.0}), keep=True)
    m = res.metrics
    assert not res.ok and m["ok"] is False and m["success"] is False
    assert math.isnan(m["speed"]) and math.isnan(m["distance"])
    assert res.result.trajectory.t[-1] > 1.0  # it did move for a while: the speed is not measured


@pytest.mark.slow
def test_fall_before_the_window_has_nan_speed() -> None:
    # a 0.3 mm beam collapses under the head within 0.3 s, before the window opens at 2 s
    res = evaluate(BASE.replace(design={"thickness": 3e-4}))
    m = res.metrics
    assert m["fallen"] and m["t_fall"] < 2.0 and not m["success"]
    assert math.isnan(m["speed"])


def test_sweep_rows_of_failed_points_have_nan_speed(tmp_path, monkeypatch) -> None:
    from cbh_exu.app.task_files import load_task
    from cbh_exu.studies.plots import best_row
    from cbh_exu.studies.sweep import run_sweep

    failing_after(monkeypatch, 0.5)
    res = run_sweep(load_task("frequency"), BASE.replace(sim={"t_end": 1.0}), [19.0, 20.0],
                    tmp_path, workers=1, progress=False, plot=False)
    assert [r["success"] for r in res.rows] == [-1, -1]
    assert all(math.isnan(float(r["speed"])) for r in res.rows)
    assert best_row(res.rows) is None


# ------------------------------------------------------------------------------------------------
# progress of a long single run


def test_long_run_shows_progress(monkeypatch, capsys) -> None:
    monkeypatch.setattr(sim_module, "PROGRESS_AFTER", 0.0)
    simulate(BASE.replace(sim={"t_end": 0.3}), progress=True)
    err = capsys.readouterr().err
    assert "simulate" in err and "100%" in err and "of 0.3 s simulated" in err


def test_progress_is_off_by_default(monkeypatch, capsys) -> None:
    monkeypatch.setattr(sim_module, "PROGRESS_AFTER", 0.0)
    simulate(BASE.replace(sim={"t_end": 0.3}))
    assert capsys.readouterr().err == ""
