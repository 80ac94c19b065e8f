"""The CurvedBeamHopper FMU as an importer sees it (fmpy, libcosim), against a direct run."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy import simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from cbh_exu.fmu.build import PARAMETER_INFO, build_fmu  # noqa: E402
from cbh_exu.params import HopperParams  # noqa: E402
from cbh_exu.simulation import simulate  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
# a small model and a short run: the FMU must reproduce the direct run to round-off
P = HopperParams().replace(sim={"t_end": 0.5}, beam={"n_elements": 4})
TOL = 1e-12  # [m]; measured 3e-18 for h = 1e-3, 1e-2, 5e-2
TINY = HopperParams().replace(sim={"t_end": 0.02}, beam={"n_elements": 2})


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> str:
    return str(build_fmu(P, tmp_path_factory.mktemp("fmu")))


@pytest.fixture(scope="module")
def tiny_fmu(tmp_path_factory) -> str:
    return str(build_fmu(TINY, tmp_path_factory.mktemp("tiny")))


@pytest.fixture(scope="module")
def direct():
    res = simulate(P)
    assert res.ok
    tr = res.trajectory
    tr.rotor_rel_omega = res.robot.kinematics(tr.q, tr.qt)["rotor_rel_omega"]
    return tr


def at(tr, times):
    """Indices of the samples of a direct trajectory at the given times (t > 0)."""
    idx = [int(np.argmin(np.abs(tr.t[1:] - t))) + 1 for t in times]
    assert np.max(np.abs(tr.t[idx] - times)) < 1e-12
    return idx


def test_validate_and_model_description(fmu):
    assert validate_fmu(fmu) == []
    md = fmpy.read_model_description(fmu)
    names = {v.name: v for v in md.modelVariables}
    for key, (unit, _) in PARAMETER_INFO.items():
        v = names[key]
        assert v.causality == "parameter" and v.description
        if unit:
            assert v.unit == unit, key
    assert names["design.thickness"].start == str(P.design.thickness)
    assert names["beam.n_elements"].start == "4"  # defaults of the config it was built from
    assert names["omega_command"].causality == "input"
    for out in ("foot_x", "foot_z", "foot_pitch", "head_x", "head_z", "rotor_angle",
                "rotor_speed", "forward_speed", "contact0_fn", "contact1_ft", "contact1_state"):
        assert names[out].causality == "output"
    assert {u.name for u in md.unitDefinitions} >= {"m", "rad/s", "N", "Pa"}
    assert md.coSimulation.canGetAndSetFMUstate
    with zipfile.ZipFile(fmu) as z:
        assert "resources/requirements.txt" in z.namelist()
        assert "resources/defaults.json" in z.namelist()


@pytest.mark.parametrize("h", [1e-3, 1e-2, 5e-2])
def test_fmpy_matches_direct_run(fmu, direct, h):
    res = simulate_fmu(fmu, stop_time=0.5, step_size=h, output_interval=h,
                       output=["foot_x", "foot_z", "foot_pitch", "rotor_speed", "forward_speed",
                               "contact0_fn", "contact1_state"])
    idx = at(direct, res["time"][1:])
    q, qt = direct.q[idx], direct.qt[idx]
    assert np.max(np.abs(res["foot_x"][1:] - q[:, 0])) < TOL
    assert np.max(np.abs(res["foot_z"][1:] - q[:, 1])) < TOL
    assert np.max(np.abs(res["foot_pitch"][1:] - q[:, 2])) < TOL
    assert np.max(np.abs(res["forward_speed"][1:] - qt[:, 0])) < 1e3 * TOL
    rotor = direct.rotor_rel_omega[idx]
    assert np.max(np.abs(res["rotor_speed"][1:] + rotor)) < 1e3 * TOL  # direction = -1
    assert np.max(np.abs(res["contact0_fn"][1:] - direct.contact_fz[idx, 0])) < 1e3 * TOL
    assert np.array_equal(res["contact1_state"][1:], direct.contact_state[idx, 1])


def test_parameter_before_initialization_takes_effect(fmu):
    res = simulate_fmu(fmu, stop_time=0.5, step_size=1e-2, output_interval=1e-2,
                       start_values={"design.omega": 25.0}, output=["rotor_speed"])
    assert res["rotor_speed"][-1] == pytest.approx(25.0, abs=1.5)
    base = simulate_fmu(fmu, stop_time=0.5, step_size=1e-2, output_interval=1e-2,
                        output=["rotor_speed"])
    assert base["rotor_speed"][-1] == pytest.approx(19.45, abs=1.5)


def test_input_change_takes_effect_at_next_step(fmu):
    sig = np.array([(0.0, 19.45), (0.3, 19.45), (0.3, 30.0), (0.5, 30.0)],
                   dtype=[("time", float), ("omega_command", float)])
    res = simulate_fmu(fmu, stop_time=0.5, step_size=1e-2, output_interval=1e-2, input=sig,
                       output=["rotor_speed"])
    same = np.array([(0.0, 19.45), (0.3, 19.45), (0.5, 19.45)], dtype=sig.dtype)
    base = simulate_fmu(fmu, stop_time=0.5, step_size=1e-2, output_interval=1e-2, input=same,
                        output=["rotor_speed"])
    k = int(np.argmin(np.abs(res["time"] - 0.3)))
    assert np.array_equal(res["rotor_speed"][: k + 1], base["rotor_speed"][: k + 1])
    assert res["rotor_speed"][k + 1] > base["rotor_speed"][k + 1] + 0.5  # the very next step


def _instance(path: str, name: str) -> FMU2Slave:
    md = fmpy.read_model_description(path)
    unzip = fmpy.extract(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s._unzip = unzip  # noqa: SLF001 -- for clean-up
    s._refs = {v.name: v.valueReference for v in md.modelVariables}  # noqa: SLF001
    return s


def _init(s: FMU2Slave, **reals) -> None:
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    if reals:
        s.setReal([s._refs[k] for k in reals], list(reals.values()))
    s.exitInitializationMode()


def test_two_instances_are_independent(fmu):
    a, b = _instance(fmu, "a"), _instance(fmu, "b")
    _init(a)
    _init(b, **{"design.omega": 25.0})
    ra, rb = a._refs["rotor_speed"], b._refs["rotor_speed"]
    t = 0.0
    for _ in range(30):
        a.doStep(t, 1e-2)
        b.doStep(t, 1e-2)
        t += 1e-2
    wa, wb = a.getReal([ra])[0], b.getReal([rb])[0]
    assert wa == pytest.approx(19.45, abs=1.5) and wb == pytest.approx(25.0, abs=1.5)
    # a alone gives the same as a interleaved with b
    c = _instance(fmu, "c")
    _init(c)
    t = 0.0
    for _ in range(30):
        c.doStep(t, 1e-2)
        t += 1e-2
    assert c.getReal([c._refs["rotor_speed"]])[0] == wa
    for s in (a, b, c):
        s.terminate()
        s.freeInstance()


def test_get_set_fmu_state_rerun_identical(fmu):
    s = _instance(fmu, "state")
    _init(s)
    refs = [s._refs[n] for n in ("foot_x", "foot_z", "rotor_speed", "contact0_fn")]
    t = 0.0
    for _ in range(10):
        s.doStep(t, 1e-2)
        t += 1e-2
    state = s.getFMUstate()
    t0 = t
    first = []
    for _ in range(10):
        s.doStep(t, 1e-2)
        t += 1e-2
        first.append(s.getReal(refs))
    s.setFMUstate(state)
    t = t0
    for k in range(10):
        s.doStep(t, 1e-2)
        t += 1e-2
        assert s.getReal(refs) == first[k]
    s.freeFMUstate(state)
    s.terminate()
    s.freeInstance()


@pytest.mark.parametrize("bad, words", [({"design.thickness": -1e-3}, "design.thickness"),
                                        ({"beam.n_elements": 5}, "even")])
def test_bad_parameter_fails_initialization_with_message(fmu, bad, words):
    messages = []

    def logger(_env, _name, status, _cat, message):
        messages.append((status, message.decode()))

    with pytest.raises(fmpy.fmi1.FMICallException) as err:
        simulate_fmu(fmu, stop_time=0.1, step_size=1e-2, start_values=bad, logger=logger,
                     debug_logging=True)
    assert "fmi2ExitInitializationMode" in str(err.value)
    assert any(words in m and st >= 3 for st, m in messages), messages
    # the host keeps running: a good instance works in the same process
    res = simulate_fmu(fmu, stop_time=0.05, step_size=1e-2, output_interval=1e-2,
                       output=["foot_z"])
    assert np.all(np.isfinite(res["foot_z"]))


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


@pytest.mark.slow
def test_reset_and_reinstantiate_many_times(tiny_fmu):
    s = _instance(tiny_fmu, "reset")
    _init(s)
    rss = []
    for k in range(200):
        t = 0.0
        for _ in range(2):
            s.doStep(t, 1e-2)  # raises on an error status
            t += 1e-2
        if k % 2:
            s.reset()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.exitInitializationMode()
        else:
            s.terminate()
            s.freeInstance()
            s = _instance(tiny_fmu, f"re{k}")
            _init(s)
        if k in (40, 199):
            rss.append(_rss_mb())
    s.terminate()
    s.freeInstance()
    assert rss[1] - rss[0] < 30.0, rss  # MB, over 160 cycles


def _run_libcosim(fmu: str, *args: str, env=None) -> dict:
    out = subprocess.run([sys.executable, str(REPO / "fmu" / "cosim_run.py"), fmu, *args],
                         capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    line = [s for s in out.stdout.splitlines() if s.startswith("{")][-1]
    return {k: np.array(v) for k, v in json.loads(line).items()}


def test_libcosim_matches_direct_run(fmu, direct):
    pytest.importorskip("libcosimpy")
    res = _run_libcosim(fmu, "--stop", "0.5", "--step", "0.01")
    idx = at(direct, res["time"])
    assert np.max(np.abs(res["foot_x"] - direct.q[idx, 0])) < TOL
    assert np.max(np.abs(res["foot_z"] - direct.q[idx, 1])) < TOL
    assert np.max(np.abs(res["forward_speed"] - direct.qt[idx, 0])) < 1e3 * TOL


def test_libcosim_parameter_and_input(fmu):
    pytest.importorskip("libcosimpy")
    res = _run_libcosim(fmu, "--stop", "0.5", "--step", "0.01", "--set", "design.omega=25",
                        "--omega", "0.3:30")
    k = int(np.argmin(np.abs(res["time"] - 0.3)))
    assert res["rotor_speed"][k - 1] == pytest.approx(25.0, abs=1.5)
    assert res["rotor_speed"][-1] > 27.0


@pytest.mark.slow
def test_build_cli(tmp_path):
    """`python -m cbh_exu task=fmu` builds and validates the FMU into task.dest."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-m", "cbh_exu", "task=fmu", f"task.dest={tmp_path}",
                          "beam.n_elements=4", f"hydra.run.dir={tmp_path / 'run'}"],
                         capture_output=True, text=True, timeout=120, env=env, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "no problems" in out.stdout
    md = fmpy.read_model_description(str(tmp_path / "CurvedBeamHopper.fmu"))
    assert {v.name: v.start for v in md.modelVariables}["beam.n_elements"] == "4"


def test_model_description_units_and_bounds_are_the_parameter_facts(fmu):
    """Every parameter's unit, min and max in the built FMU are its facts (cbh_exu.params)."""
    from cbh_exu.params import fmi_unit, parameter_facts

    md = fmpy.read_model_description(fmu)
    names = {v.name: v for v in md.modelVariables}
    checked = 0
    for key, (_, fact) in parameter_facts().items():
        if key == "design.points":  # not scalar: stays as built
            assert key not in names
            continue
        v = names[key]
        assert (v.unit or "") == fmi_unit(fact.unit), key
        for got, want in ((v.min, fact.lower), (v.max, fact.upper)):
            assert (got is None) == (want is None), key
            if want is not None:
                assert float(got) == want, key
        assert fact.doc.split(",")[0] in v.description, key
        checked += 1
    assert checked == len(parameter_facts()) - 1


# ------------------------------------------------------------------------------------------------
# the spatial robot's FMU (robot.kind=spatial: four corners, lateral outputs)

#: a small spatial robot that turns and drifts (rotor 10 mm off the mid-plane), from the static
#: start of the converged model (its static twin solved inside the FMU)
SPATIAL = HopperParams().replace(
    robot={"kind": "spatial"}, beam={"kind": "hencky_chain", "n_elements": 8},
    head={"rotor_offset_y": 0.01}, start={"kind": "static", "spin_up_time": 0.1},
    design={"omega": 20.0}, sim={"t_end": 0.4})


@pytest.mark.slow
def test_spatial_fmu_gives_the_lateral_outputs_of_simulate(tmp_path):
    """The spatial FMU's outputs are those of ``simulate`` at every communication point: the
    lateral ones (foot_y, foot_yaw, foot_roll), the pitch from the robot's kinematics (not q[2],
    the lateral coordinate) and the four corners' forces; the interface names them, and
    robot.kind is structural."""
    path = str(build_fmu(SPATIAL, tmp_path))
    assert validate_fmu(path) == []
    md = fmpy.read_model_description(path)
    names = {v.name: v for v in md.modelVariables}
    for out, unit in (("foot_y", "m"), ("foot_yaw", "rad"), ("foot_roll", "rad")):
        assert names[out].causality == "output" and names[out].unit == unit
    assert "contact3_fn" in names and "contact4_fn" not in names
    ref = simulate(SPATIAL)
    assert ref.ok, ref.reason
    tr = ref.trajectory
    kin = ref.robot.kinematics(tr.q, tr.qt)
    assert np.max(np.abs(kin["foot_y"])) > 1e-5 and np.max(np.abs(kin["foot_roll"])) > 1e-4
    res = simulate_fmu(path, stop_time=0.4, step_size=1e-2, output_interval=1e-2,
                       output=["foot_x", "foot_pitch", "foot_y", "foot_yaw", "foot_roll",
                               "contact3_fn", "forward_speed"])
    idx = at(tr, res["time"][1:])
    for out, want in (("foot_x", kin["foot"][:, 0]), ("foot_pitch", kin["foot"][:, 2]),
                      ("foot_y", kin["foot_y"]), ("foot_yaw", kin["foot_yaw"]),
                      ("foot_roll", kin["foot_roll"]), ("forward_speed", tr.qt[:, 0]),
                      ("contact3_fn", tr.contact_fz[:, 3])):
        np.testing.assert_allclose(res[out][1:], want[idx], rtol=0, atol=1e-9, err_msg=out)
    from cbh_exu.fmu.slave import SlaveModel

    msgs: list[str] = []
    model = SlaveModel(Path(fmpy.extract(path)) / "resources", log_error=msgs.append)
    kind = next(v for v in model.take_variables() if v.name == "robot.kind")
    kind.setter(1)  # the first item: planar
    assert model.exit_initialization_mode() is False
    assert any(m.startswith("invalid parameter: robot.kind is structural") for m in msgs), msgs
