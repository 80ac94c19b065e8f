"""The FMI 3.0 co-simulation FMU (pythonfmu3) beside the FMI 2.0 one (issue 21, case 7).

One model core (:class:`cbh_exu.fmu.slave.SlaveModel`) behind two front ends: the FMI 3.0 FMU
must offer the same parameters (names, units, bounds, enumerations, starts, descriptions), inputs
and outputs as the FMI 2.0 one, pass fmpy's FMI 3 validation, and simulate in fmpy to the same
trajectory, which is the direct run's (:func:`cbh_exu.simulation.simulate`).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")
pytest.importorskip("pythonfmu3")

from fmpy import simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from cbh_exu.fmu.build import FMU3_NAME, build_fmu  # noqa: E402
from cbh_exu.params import HopperParams  # noqa: E402
from cbh_exu.simulation import simulate  # noqa: E402

pytestmark = pytest.mark.slow  # builds two FMUs (a few seconds)

REPO = Path(__file__).resolve().parents[2]
LINUX = sys.platform.startswith("linux")
P = HopperParams().replace(sim={"t_end": 0.3}, beam={"n_elements": 4})
TOL = 1e-12  # [m]
OUTPUTS = ["foot_x", "foot_z", "foot_pitch", "head_x", "head_z", "rotor_angle", "rotor_speed",
           "forward_speed", "contact0_fn", "contact0_ft", "contact0_state", "contact1_fn",
           "contact1_ft", "contact1_state"]
#: FMI 2.0 type -> FMI 3.0 type of the same variable
TYPES = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> tuple[str, str]:
    d = tmp_path_factory.mktemp("fmi3")
    return str(build_fmu(P, d)), str(build_fmu(P, d, fmi=3))


def test_fmi3_fmu_validates(fmus):
    _, fmu3 = fmus
    assert Path(fmu3).name == FMU3_NAME
    md = fmpy.read_model_description(fmu3)
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == "CurvedBeamHopper"
    assert md.coSimulation.canGetAndSetFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert validate_fmu(fmu3) == []


def _items(v):
    return [(i.name, int(i.value)) for i in v.declaredType.items] if v.declaredType else None


def test_same_interface_as_the_fmi2_fmu(fmus):
    """Every variable of the FMI 2.0 FMU is in the FMI 3.0 FMU with the same causality,
    variability, description, unit, bounds, start and enumeration items; FMI 3.0 adds only its
    independent variable time."""
    md2, md3 = (fmpy.read_model_description(f) for f in fmus)
    v3 = {v.name: v for v in md3.modelVariables}
    assert set(v3) == {v.name for v in md2.modelVariables} | {"time"}
    assert v3["time"].causality == "independent"
    for v in md2.modelVariables:
        w = v3[v.name]
        assert w.type == TYPES[v.type], v.name
        for attr in ("causality", "variability", "description", "unit", "min", "max"):
            a, b = getattr(v, attr), getattr(w, attr)
            if attr in ("min", "max") and a is not None:
                a, b = float(a), float(b)
            assert a == b, (v.name, attr, a, b)
        assert float(v.start) == float(w.start), v.name
        assert _items(v) == _items(w), v.name
    assert {u.name for u in md3.unitDefinitions} == {u.name for u in md2.unitDefinitions}
    de2, de3 = md2.defaultExperiment, md3.defaultExperiment
    assert (float(de2.stopTime), float(de2.stepSize)) == (float(de3.stopTime),
                                                          float(de3.stepSize))


def test_same_trajectory_as_the_fmi2_fmu_and_the_direct_run(fmus):
    fmu2, fmu3 = fmus
    kw = dict(stop_time=0.3, step_size=0.01, output_interval=0.01, output=OUTPUTS)
    r2, r3 = simulate_fmu(fmu2, **kw), simulate_fmu(fmu3, **kw)
    assert np.array_equal(r2["time"], r3["time"])
    for name in OUTPUTS:
        assert np.array_equal(r2[name], r3[name]), name
    res = simulate(P)
    tr = res.trajectory
    idx = [int(np.argmin(np.abs(tr.t - t))) for t in r3["time"][1:]]
    assert np.max(np.abs(r3["foot_x"][1:] - tr.q[idx, 0])) < TOL
    assert np.max(np.abs(r3["foot_z"][1:] - tr.q[idx, 1])) < TOL


def test_parameters_enumerations_and_input_as_in_fmi2(fmus):
    """A Real and an Enumeration start value and an input change give the same run in both."""
    fmu2, fmu3 = fmus
    md = fmpy.read_model_description(fmu3)
    kind = next(int(i.value) for v in md.modelVariables if v.name == "beam.kind"
                for i in v.declaredType.items if i.name == "hencky_chain")
    sig = np.array([(0.0, 19.45), (0.1, 19.45), (0.1, 28.0), (0.2, 28.0)],
                   dtype=[("time", float), ("omega_command", float)])
    kw = dict(stop_time=0.2, step_size=0.01, output_interval=0.01, input=sig,
              start_values={"beam.kind": kind, "design.thickness": 1.2e-3},
              output=["foot_z", "rotor_speed"])
    r2, r3 = simulate_fmu(fmu2, **kw), simulate_fmu(fmu3, **kw)
    assert np.array_equal(r2["foot_z"], r3["foot_z"])
    assert np.array_equal(r2["rotor_speed"], r3["rotor_speed"])
    assert r3["rotor_speed"][-1] > 25.0


class Host3:
    """One FMI 3.0 instance in fmpy with a logger that keeps (status, message) pairs."""

    def __init__(self, path: str):
        self.md = fmpy.read_model_description(path)
        self.unzip = fmpy.extract(path)
        self.refs = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.s = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                           modelIdentifier=self.md.coSimulation.modelIdentifier,
                           instanceName="h3")
        self.s.instantiate(logMessage=lambda _e, status, _c, msg: self.messages.append(
            (status, msg.decode())))

    def status(self, call, *args) -> int:
        try:
            call(*args)
        except FMICallException as exc:
            return exc.status
        return 0

    def free(self) -> None:
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


def test_fmi3_refusals_are_errors_with_their_reason(fmus):
    """pythonfmu3 gives fmi3ExitInitializationMode no status of its own: an invalid parameter is
    logged there (fmi3Error message) and every step is then fmi3Error naming it; an absurd
    step is fmi3Error at once, nothing changed."""
    h = Host3(fmus[1])
    h.s.enterInitializationMode(startTime=0.0)
    h.s.setFloat64([h.refs["design.thickness"]], [-1e-3])
    h.s.exitInitializationMode()
    h.s.enterStepMode()
    assert h.status(h.s.doStep, 0.0, 0.01) == 3
    errors = [m for st, m in h.messages if st >= 3]
    assert any("design.thickness must be" in m for m in errors), h.messages
    assert any("before the model was initialized: invalid parameter" in m for m in errors)
    h.s.reset()
    h.s.enterInitializationMode(startTime=0.0)
    h.s.exitInitializationMode()
    h.s.enterStepMode()
    assert h.status(h.s.doStep, 0.0, 1e9) == 3
    assert any("step refused" in m for st, m in h.messages if st >= 3)
    assert h.status(h.s.doStep, 0.0, 0.01) == 0
    h.free()


def test_fmi3_state_restores_exactly(fmus):
    h = Host3(fmus[1])
    h.s.enterInitializationMode(startTime=0.0)
    h.s.exitInitializationMode()
    h.s.enterStepMode()
    refs = [h.refs[n] for n in ("foot_x", "foot_z", "rotor_angle")]
    t = 0.0
    for _ in range(5):
        h.s.doStep(t, 0.01)
        t += 0.01
    state = h.s.getFMUState()
    first = []
    for k in range(5):
        h.s.doStep(t + 0.01 * k, 0.01)
        first.append(h.s.getFloat64(refs))
    h.s.setFMUState(state)
    for k in range(5):
        h.s.doStep(t + 0.01 * k, 0.01)
        assert h.s.getFloat64(refs) == first[k]
    h.s.freeFMUState(state)
    h.free()


BOTH = r"""
import json, sys
import fmpy
fmu2, fmu3 = sys.argv[1], sys.argv[2]
kw = dict(stop_time=0.05, step_size=0.01, output_interval=0.01)
runs = [fmpy.simulate_fmu(f, **kw)["foot_z"].tolist() for f in (fmu2, fmu3, fmu2, fmu3)]
print(json.dumps(runs))
"""


def test_both_fmus_in_one_process(fmus, tmp_path):
    """The two entry points are modules of different names: a host runs both FMUs, in any
    order, in one process."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", BOTH, *fmus], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    runs = json.loads(out.stdout.strip().splitlines()[-1])
    assert runs[0] == runs[1] == runs[2] == runs[3]


PYSTATE3 = r"""
import atexit, ctypes, json, os, sys
import fmpy
fmpy.simulate_fmu(sys.argv[1], stop_time=0.02)
offset = int(sys.argv[2])
atexit._run_exitfuncs()  # what the interpreter runs first at exit
states = []
for line in open("/proc/self/maps"):
    parts = line.split()
    if len(parts) >= 6 and int(parts[2], 16) == 0 and parts[5].endswith(
            "/x86_64-linux/CurvedBeamHopper.so"):
        base = int(parts[0].split("-")[0], 16)
        states.append([ctypes.c_void_p.from_address(base + offset + 8 * i).value or 0
                       for i in range(2)])
print(json.dumps(states))
"""


@pytest.mark.skipif(not LINUX, reason="the exit-order bug and its fix are linux only")
def test_pythonfmu3_state_is_reset_before_exit(fmus, tmp_path):
    """pythonfmu3 keeps pythonfmu's exit-order bug (its static interpreter state is reset from
    its ELF destructor, after that state's own destructor): its library stays loaded after
    the FMU is freed, and the FMU's exit handler resets the state while the process is whole."""
    import pythonfmu3

    lib = (Path(pythonfmu3.__file__).parent
           / "resources/binaries/x86_64-linux/libpythonfmu-export.so")
    nm = shutil.which("nm")
    if nm is None or not lib.is_file():
        pytest.skip("nm or pythonfmu3's linux wrapper not available")
    lines = subprocess.run([nm, "-C", str(lib)], capture_output=True, text=True).stdout
    offset = next(int(ln.split()[0], 16) for ln in lines.splitlines()
                  if ln.endswith("(anonymous namespace)::pyState"))
    out = subprocess.run([sys.executable, "-c", PYSTATE3, fmus[1], str(offset)],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    states = json.loads(out.stdout.strip().splitlines()[-1])
    assert states, "pythonfmu3's wrapper stays loaded after its first use (pinned)"
    assert all(ptr == [0, 0] for ptr in states), states


def test_build_cli_fmi3(tmp_path):
    """`python -m cbh_exu task=fmu task.fmi=3` builds and validates the FMI 3.0 FMU."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-m", "cbh_exu", "task=fmu", "task.fmi=3",
                          f"task.dest={tmp_path}", "beam.n_elements=4",
                          f"hydra.run.dir={tmp_path / 'run'}"],
                         capture_output=True, text=True, timeout=300, env=env, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "(FMI 3.0)" in out.stdout and "no problems" in out.stdout
    md = fmpy.read_model_description(str(tmp_path / FMU3_NAME))
    assert md.fmiVersion == "3.0"
    assert {v.name: v.start for v in md.modelVariables}["beam.n_elements"] == "4"
