"""The CurvedBeamHopper FMU in any host: statuses a host acts on, several instances, bad input.

Issue 12, "The FMU in any host". Every reference number comes from a direct
:func:`cbh_exu.simulation.run.simulate` run or another host, never from the FMU under test.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
import threading
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # builds FMUs and runs them in host processes

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy import simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from support.fmu_host import ERROR, Host, direct_q  # noqa: E402

from cbh_exu.checks import problems  # noqa: E402
from cbh_exu.fmu.build import (  # noqa: E402
    LINUX_INNER,
    OPTIONAL_FLOATS,
    PARAMETER_BOUNDS,
    STRICT_MIN,
    build_fmu,
    default_step_size,
)
from cbh_exu.params import HopperParams  # noqa: E402
from cbh_exu.params.validation import LATERAL_KEYS  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
P = HopperParams().replace(sim={"t_end": 0.06}, beam={"n_elements": 4})
TOL = 1e-12  # [m]: the FMU reproduces the direct run to round-off (test_fmu.py)
# a solver that cannot converge: one Newton iteration for an unreachable tolerance
NO_CONVERGENCE = {"sim.newton_max_iter": 1, "sim.newton_rel_tol": 1e-300,
                  "sim.newton_abs_tol": 1e-300}
LINUX = sys.platform.startswith("linux")


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> str:
    return str(build_fmu(P, tmp_path_factory.mktemp("hosts"), status_shim=True if LINUX else None))






# --------------------------------------------------------------------- several instances
SECOND_INSTANCE = r"""
import json, shutil, sys
import fmpy
from fmpy.fmi2 import FMU2Slave
fmu, other = sys.argv[1], sys.argv[2]
rows = {}
# beam.kind is an Enumeration: its items' values (an integer to the FMU)
KINDS = {i.name: int(i.value) for v in fmpy.read_model_description(fmu).modelVariables
         if v.name == "beam.kind" for i in v.declaredType.items}
# instance after instance, each from its own temporary extraction (deleted when freed)
for kind in ("rigid_chain", "hencky_chain", "ancf"):
    res = fmpy.simulate_fmu(fmu, stop_time=0.02, start_values={"beam.kind": KINDS[kind]})
    rows[kind] = [len(res), bool(all(map(lambda v: v == v, res["foot_z"])))]
# two instances alive at once, one of them from an FMU built from other code
def inst(path, name, kind):
    md = fmpy.read_model_description(path)
    unzip = fmpy.extract(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode()
    s.setInteger([refs["beam.kind"]], [KINDS[kind]]); s.exitInitializationMode()
    return s, refs, unzip
a, ra, ua = inst(fmu, "a", "ancf")
b, rb, ub = inst(other, "b", "hencky_chain")
t = 0.0
for _ in range(3):
    a.doStep(t, 0.01); b.doStep(t, 0.01); t += 0.01
za, zb = a.getReal([ra["foot_z"]])[0], b.getReal([rb["foot_z"]])[0]
for s, u in ((a, ua), (b, ub)):
    s.terminate(); s.freeInstance(); shutil.rmtree(u, ignore_errors=True)
packages = sorted(m for m in sys.modules if m.startswith("_cbh_fmu_") and "." not in m)
print(json.dumps({"rows": rows, "z": [za, zb], "packages": len(packages),
                  "host_cbh_exu": "cbh_exu" in sys.modules,
                  "resources_on_path": [p for p in sys.path if p.endswith("resources")]}))
"""


def _other_build(path: str, dest: Path) -> str:
    """A copy of the FMU whose cbh_exu differs (one comment line): other code, same model."""
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/cbh_exu/__init__.py":
                data += b"\n# another build\n"
            zout.writestr(item, data)
    return str(dest)


def test_later_and_simultaneous_instances_in_one_process(fmu, tmp_path):
    """Once an instance's temporary folder is gone, later instances still build every beam
    kind; two instances of different builds run side by side, each with its own code."""
    other = _other_build(fmu, tmp_path / "other.fmu")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", SECOND_INSTANCE, fmu, other], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    rows = 1 + round(0.02 / default_step_size(P.sim.dt))  # t = 0 and every DefaultExperiment step
    assert got["rows"] == {k: [rows, True] for k in ("rigid_chain", "hencky_chain", "ancf")}
    assert all(math.isfinite(z) for z in got["z"])
    assert got["packages"] == 2  # one private copy per distinct package content
    assert not got["host_cbh_exu"]  # the host's module namespace is left alone
    assert got["resources_on_path"] == []  # pythonfmu's sys.path entries are removed


def test_instances_freed_by_reset_leave_no_solver_thread(fmu):
    """fmi2Reset and fmi2FreeInstance end the model's solver thread at once (no thread parked
    until interpreter exit)."""
    def stepper_threads() -> int:
        return sum(t.name == "cbh_exu-stepper" for t in threading.enumerate())

    before = stepper_threads()
    h = Host(fmu, "reset")
    h.init()
    for _ in range(5):
        h.s.doStep(0.0, 0.01)
        h.s.reset()
        h.init()
    h.s.doStep(0.0, 0.01)
    assert stepper_threads() - before == 1  # only the live instance's
    h.free()
    assert stepper_threads() == before


PYSTATE_SCRIPT = r"""
import ctypes, json, os, sys
import fmpy
fmpy.simulate_fmu(sys.argv[1], stop_time=0.02)  # FMPy frees the instance and unloads the FMU
offset = int(sys.argv[2])
mapped = {}
for line in open("/proc/self/maps"):
    parts = line.split()
    if len(parts) >= 6 and int(parts[2], 16) == 0:
        mapped.setdefault(parts[5], int(parts[0].split("-")[0], 16))
dirs_with_inner = {os.path.dirname(p) for p in mapped if p.endswith("/libpythonfmu-export.so")}
states = []
for path, base in mapped.items():
    name, folder = os.path.basename(path), os.path.dirname(path)
    # pythonfmu's wrapper: behind the shim, or (an FMU without the shim) under the model's name
    if name == "libpythonfmu-export.so" or (name == "CurvedBeamHopper.so"
                                            and folder not in dirs_with_inner):
        states.append([ctypes.c_void_p.from_address(base + offset + 8 * i).value or 0
                       for i in range(2)])
print(json.dumps(states))
"""


def _pystate_offset() -> int | None:
    """Where pythonfmu 0.7's wrapper keeps ``(anonymous namespace)::pyState`` (its symbol table)."""
    import pythonfmu

    lib = Path(pythonfmu.__file__).parent / "resources/binaries/linux64/libpythonfmu-export.so"
    nm = shutil.which("nm")
    if nm is None or not lib.is_file():
        return None
    out = subprocess.run([nm, "-C", str(lib)], capture_output=True, text=True, timeout=60)
    for line in out.stdout.splitlines():
        if line.endswith("(anonymous namespace)::pyState"):
            return int(line.split()[0], 16)
    return None


@pytest.mark.skipif(not LINUX, reason="the exit-order bug and its fix are linux64 only")
def test_pythonfmu_state_is_reset_when_the_fmu_is_unloaded(fmu, tmp_path):
    """pythonfmu resets its static interpreter state (a std::shared_ptr) from its ELF destructor,
    which at process exit runs after that shared_ptr's own destructor: a write into freed memory,
    the "corrupted double-linked list" abort at exit (exit 134) that was hidden with os._exit.
    Its first loaded copy is never unloaded (pinned by C++ unique symbols), so the hazard is in
    every Python host that ran the FMU. The status shim resets the state itself: when the host
    unloads the FMU (checked here: the pinned copy's shared_ptr is empty afterwards) and at exit
    before the destructors (an exit handler)."""
    offset = _pystate_offset()
    if offset is None:
        pytest.skip("nm or pythonfmu's linux64 wrapper not available")
    out = subprocess.run([sys.executable, "-c", PYSTATE_SCRIPT, fmu, str(offset)],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    states = json.loads(out.stdout.strip().splitlines()[-1])
    assert states, "pythonfmu's wrapper stays loaded after its first use (pinned)"
    assert all(ptr == [0, 0] for ptr in states), states  # [object, control block]


# --------------------------------------------------------------------- defaults and steps
def test_default_experiment_and_defaults_run(fmu):
    md = fmpy.read_model_description(fmu)
    de = md.defaultExperiment
    assert de is not None
    assert float(de.startTime) == 0.0 and float(de.stopTime) == P.sim.t_end
    step = float(de.stepSize)
    assert step == pytest.approx(0.01) and abs(step / P.sim.dt - round(step / P.sim.dt)) < 1e-9
    res = simulate_fmu(fmu, stop_time=0.05)  # FMPy's defaults otherwise
    assert res["time"][-1] == pytest.approx(0.05)
    assert len(res) == 6
    q = direct_q(P, res["time"][1:])
    assert np.max(np.abs(res["foot_z"][1:] - q[:, 1])) < TOL
    assert np.max(np.abs(res["foot_x"][1:] - q[:, 0])) < TOL


@pytest.mark.parametrize("h, sub", [(1.5e-3, 7.5e-4), (4e-4, 4e-4)])
def test_step_that_is_not_a_multiple_of_dt_is_sub_stepped(fmu, h, sub):
    """h = 1.5 sim.dt runs as two equal sub-steps: the run at sim.dt = h/2; h < sim.dt as one."""
    res = simulate_fmu(fmu, stop_time=0.03, step_size=h, output_interval=h,
                       output=["foot_x", "foot_z", "foot_pitch"])
    assert res["time"][-1] == pytest.approx(0.03)
    q = direct_q(P.replace(sim={"dt": sub, "t_end": 0.03}), res["time"][1:])
    for j, name in enumerate(("foot_x", "foot_z", "foot_pitch")):
        assert np.max(np.abs(res[name][1:] - q[:, j])) < 1e-9, name


# --------------------------------------------------------------------- statuses
@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
def test_solver_failure_is_an_error_with_its_reason_and_reset_recovers(fmu):
    h = Host(fmu, "diverge")
    h.init(**NO_CONVERGENCE)
    assert h.status(h.s.doStep, 0.0, 0.01) == ERROR
    assert any("did not converge" in m for m in h.errors()), h.messages
    h.messages.clear()
    assert h.status(h.s.doStep, 0.0, 0.01) == ERROR  # says why it cannot go on
    assert any("cannot continue" in m and "fmi2Reset" in m for m in h.errors()), h.messages
    h.s.reset()
    h.init()
    for k in range(3):
        h.s.doStep(k * 0.01, 0.01)
    assert h.real("foot_z") == pytest.approx(direct_q(P, [0.03])[0, 1], abs=TOL)
    h.free()


@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
def test_fmpy_simulate_raises_on_solver_failure(fmu):
    """FMPy's simulate_fmu stops with an exception (it ended silently on fmi2Discard)."""
    messages = []
    with pytest.raises(FMICallException) as err:
        simulate_fmu(fmu, stop_time=0.05, start_values=NO_CONVERGENCE,
                     logger=lambda *a: messages.append(a[-1].decode()))
    assert err.value.status == ERROR and "fmi2DoStep" in str(err.value)
    assert any("did not converge" in m for m in messages)


@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
def test_refused_step_is_an_error_and_changes_nothing(fmu):
    h = Host(fmu, "refuse")
    h.init()
    h.s.doStep(0.0, 0.01)
    assert h.status(h.s.doStep, 0.5, 0.01) == ERROR  # not where the model is
    assert any("contiguous" in m for m in h.errors()), h.messages
    assert h.status(h.s.doStep, 0.01, float("nan")) == ERROR
    assert h.status(h.s.doStep, 0.01, -0.01) == ERROR
    h.messages.clear()
    h.s.doStep(0.01, 0.01)  # the next valid step works (no stale failure)
    h.s.doStep(0.02, 0.01)
    assert h.errors() == []
    assert h.real("foot_z") == pytest.approx(direct_q(P, [0.03])[0, 1], abs=TOL)
    h.free()


@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
def test_nan_input_is_an_error_and_the_previous_value_is_kept(fmu):
    h = Host(fmu, "nan")
    h.init()
    ref = h.refs["omega_command"]
    assert h.status(h.s.setReal, [ref], [float("nan")]) == ERROR
    assert any("omega_command must be a finite number" in m for m in h.errors()), h.messages
    assert h.s.getReal([ref])[0] == P.design.omega
    for k in range(3):
        h.s.doStep(k * 0.01, 0.01)
    assert h.real("foot_z") == pytest.approx(direct_q(P, [0.03])[0, 1], abs=TOL)
    h.free()


@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
def test_bad_parameter_is_an_error_shown_without_debug_logging(fmu):
    h = Host(fmu, "param", logging_on=False)
    h.s.setupExperiment(startTime=0.0)
    h.s.enterInitializationMode()
    h.s.setReal([h.refs["design.thickness"]], [-1e-3])
    assert h.status(h.s.exitInitializationMode) == ERROR
    assert any("design.thickness" in m for m in h.errors()), h.messages
    h.s.reset()  # recovers: a new initialization with valid parameters
    h.init()
    h.s.doStep(0.0, 0.01)
    h.free()  # freeing after the error does not crash the process (it did after fmi2Fatal)


@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
def test_parameter_set_after_initialization_is_an_error(fmu):
    h = Host(fmu, "fixed")
    h.init()
    assert h.status(h.s.setReal, [h.refs["design.thickness"]], [2e-3]) == ERROR
    assert any("fixed once the model is initialized" in m for m in h.errors())
    h.free()


def test_without_the_shim_pythonfmu_statuses_and_stderr(tmp_path):
    """An FMU built without the shim (win64's case) keeps pythonfmu's statuses: a bad
    parameter is fmi2Fatal, with the message on stderr."""
    path = str(build_fmu(P, tmp_path, status_shim=False))
    with zipfile.ZipFile(path) as z:
        assert LINUX_INNER not in z.namelist()
    script = ("import sys, fmpy\n"
              "try:\n"
              f"    fmpy.simulate_fmu({path!r}, stop_time=0.02,"
              " start_values={'design.thickness': -1e-3})\n"
              "except Exception as e:\n"
              "    print('status', e.status)\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert "status 4" in out.stdout, out.stdout + out.stderr
    assert "design.thickness must be" in out.stderr


# --------------------------------------------------------------------- model description
def test_bounds_in_the_model_description_are_the_validation_bounds(fmu):
    """Every declared min/max is enforced by cbh_exu.params.problems (a value just outside is
    refused, naming the key), and an inclusive bound itself is accepted."""
    md = fmpy.read_model_description(fmu)
    names = {v.name: v for v in md.modelVariables}
    # groups to change so that the key is validated and no other rule mentions it
    base = {"design.radius": {"design": {"shape": "circle"}},
            "design.total_length": {"design": {"shape": "triangle"}},
            "sim.spectral_radius": {"beam": {"formulation": "tree"}},
            # static friction below sliding friction is refused: mu_stick's bound 0 with no slip
            "contact.mu_stick": {"contact": {"mu_slide": 0.0}},
            # the lateral perturbations: the planar robot refuses any nonzero value
            **{f"{g}.{k}": {"robot": {"kind": "spatial"}} for g, k in LATERAL_KEYS}}
    for key, (lo, hi) in PARAMETER_BOUNDS.items():
        v = names[key]
        integer = v.type == "Integer"
        assert (v.min is None) == (lo is None) and (v.max is None) == (hi is None), key
        group, field = key.split(".")
        p0 = HopperParams().replace(**base.get(key, {}))

        def complaint(value, group=group, field=field, p0=p0, key=key, integer=integer) -> bool:
            p = p0.replace(**{group: {field: int(value) if integer else float(value)}})
            return any(key in msg for msg in problems(p))

        for bound, side in ((lo, -1), (hi, +1)):
            if bound is None:
                continue
            assert float(v.min if side < 0 else v.max) == bound, key
            step = 1 if integer else max(abs(bound), 1.0) * 1e-6
            assert complaint(bound + side * step), (key, "outside", bound + side * step)
            if not (key in STRICT_MIN and side < 0):
                assert not complaint(bound), (key, "bound", bound)
        if key in OPTIONAL_FLOATS:  # 0 is "unset" (the material's value), so min 0 is true
            assert "0 in the FMU" in v.description, key
        elif key in STRICT_MIN:
            assert "> 0" in v.description, key
    assert names["contact0_state"].min == "0" and names["contact0_state"].max == "2"


# --------------------------------------------------------------------- libcosim (cosim_run)
COSIM_SETS = r"""
import sys
sys.path.insert(0, sys.argv[2])
import cosim_run
for item in sys.argv[3:]:
    code = cosim_run.main([sys.argv[1], "--stop", "0.05", "--step", "0.01", "--set", item])
    assert code == 0, (item, code)
"""
#: (name, --set text, start value for fmpy): an Integer and Reals (libcosim 0.0.6 ignores the
#: Enumeration parameters: refused by cosim_run, test below)
SETS = [("beam.n_elements", "2", 2), ("design.thickness", "1.3e-3", 1.3e-3),
        ("head.rotor_radius_r", "0.04", 0.04)]


def _cosim_run_module():
    spec = importlib.util.spec_from_file_location("cosim_run", REPO / "fmu" / "cosim_run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cosim_run_sets_integer_and_real_parameters(fmu):
    """Integer and Real start values reach the FMU in libcosim: it then agrees with FMPy."""
    pytest.importorskip("libcosimpy")
    out = subprocess.run([sys.executable, "-c", COSIM_SETS, fmu, str(REPO / "fmu"),
                          *(f"{name}={text}" for name, text, _ in SETS)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    runs = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    assert len(runs) == len(SETS)
    base = simulate_fmu(fmu, stop_time=0.05, step_size=0.01, output_interval=0.01,
                        output=["foot_z"])
    for (name, _, value), got in zip(SETS, runs, strict=True):
        ref = simulate_fmu(fmu, stop_time=0.05, step_size=0.01, output_interval=0.01,
                           start_values={name: value}, output=["foot_z", "foot_x"])
        assert np.max(np.abs(ref["foot_z"][1:] - base["foot_z"][1:])) > 1e-9, name  # it matters
        assert np.max(np.abs(np.array(got["foot_z"]) - ref["foot_z"][1:])) < TOL, name
        assert np.max(np.abs(np.array(got["foot_x"]) - ref["foot_x"][1:])) < TOL, name


@pytest.mark.parametrize("args, words", [
    (["--set", "design.thicknes=1e-3"], "did you mean design.thickness"),
    (["--set", "beam.n_elements=2.5"], "not a valid Integer"),
    (["--set", "foot_x=1"], "output"),
    (["--set", "design.thickness=-1e-3"], "design.thickness must be"),
    (["--set", "beam.n_elements=5"], "beam.n_elements must be even"),
    (["--set", "beam.kind=ancf"], "libcosim 0.0.6 ignores FMI Enumeration variables"),
    (["--omega", "0.05:nan"], "finite"),
    (["--omega", "0.05"], "expected t:w"),
    (["--step", "0"], "--step must be"),
])
def test_cosim_run_refuses_bad_input_in_one_line(fmu, capsys, args, words):
    """Refused before libcosim starts (it aborted or crashed on some of these), exit status 2."""
    pytest.importorskip("libcosimpy")
    assert _cosim_run_module().main([fmu, "--stop", "0.05", *args]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert captured.out == ""
    assert len(lines) == 1 and lines[0].startswith("cosim_run: ") and words in lines[0], lines


COSIM_NAN = r"""
import sys
sys.path.insert(0, sys.argv[2])
import cosim_run
try:
    cosim_run.run(sys.argv[1], 0.05, 0.01, [(0.02, float("nan"))])
except RuntimeError as exc:
    print("refused:", exc)
res = cosim_run.run(sys.argv[1], 0.03, 0.01)
print("again:", len(res["time"]), res["foot_z"][-1])
"""


@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
def test_libcosim_gets_an_error_for_a_nan_input_and_the_process_goes_on(fmu):
    """A NaN input in the middle of a libcosim run: the step fails with the FMU's reason (it
    was a segmentation fault), and a new run in the same process works."""
    pytest.importorskip("libcosimpy")
    out = subprocess.run([sys.executable, "-c", COSIM_NAN, fmu, str(REPO / "fmu")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "refused:" in out.stdout and "omega_command must be a finite number" in out.stdout
    z = float(out.stdout.strip().splitlines()[-1].split()[-1])
    assert z == pytest.approx(direct_q(P, [0.03])[0, 1], abs=TOL)


# --------------------------------------------------------------------- ecospy (Python API)
ECOSPY_RUN = r"""
import json, sys
from ecospy import EcosSimulation, EcosSimulationStructure
structure = EcosSimulationStructure()
structure.add_model("hopper", sys.argv[1])
sim = EcosSimulation(structure=structure, step_size=0.01)
sim.init()
out = {"time": [], "foot_x": [], "foot_z": []}
for _ in range(5):
    out["time"].append(sim.step())
    out["foot_x"].append(sim.get_real("hopper::foot_x"))
    out["foot_z"].append(sim.get_real("hopper::foot_z"))
sim.terminate()
sim.free()
print(json.dumps(out))
"""


def test_ecospy_python_api_runs_the_fmu(fmu, tmp_path):
    """ecospy 0.7.2's Python API (fmu/README.md) imports and simulates the FMU: it reproduces the
    direct run (its `ecos` command line crashes inside Exudyn, see the README)."""
    if importlib.util.find_spec("ecospy") is None:  # (importing it needs libtbb on the path)
        pytest.skip("ecospy not installed")
    tbb = sorted(Path(sys.prefix, "lib").glob("libtbb.so.12*"))
    if not tbb:
        pytest.skip("ecospy needs the tbb package's libtbb.so.12 (pip install tbb)")
    env = dict(os.environ, LD_LIBRARY_PATH=str(tbb[0].parent))
    out = subprocess.run([sys.executable, "-c", ECOSPY_RUN, fmu], capture_output=True,
                         text=True, timeout=300, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    q = direct_q(P, got["time"])
    assert np.max(np.abs(np.array(got["foot_x"]) - q[:, 0])) < TOL
    assert np.max(np.abs(np.array(got["foot_z"]) - q[:, 1])) < TOL
