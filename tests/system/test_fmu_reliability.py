"""The FMU under conditions a host meets (issues 19 and 21): paths, step sizes, memory, states,
full disks, the model description.

Each test reproduces one case that failed before (the case's number in the issue in its name's
docstring). References come from a direct :func:`cbh_exu.simulation.simulate` run, from the
parameters' facts or from closed forms, never from the FMU under test. Cases that can crash the
host run in a subprocess.
"""

from __future__ import annotations

import ast
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from support.fmu_host import ERROR, OK, Host, direct_q  # noqa: E402

from cbh_exu.fmu.build import (  # noqa: E402
    ENUMERATIONS,
    FMU_NAME,
    OPTIONAL_FLOATS,
    build_fmu,
    enumeration_items,
)
from cbh_exu.fmu.checkpoint import CheckpointedRun, resume, take_snapshot  # noqa: E402
from cbh_exu.fmu.slave import MAX_STEP_SOLVER_STEPS, solver_steps  # noqa: E402
from cbh_exu.params import HopperParams, parameter_facts  # noqa: E402
from cbh_exu.simulation.stepper import Stepper  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
LINUX = sys.platform.startswith("linux")
P = HopperParams().replace(sim={"t_end": 0.06}, beam={"n_elements": 4})
TOL = 1e-12  # [m]: the FMU reproduces the direct run to round-off (test_fmu.py)


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> str:
    return str(build_fmu(P, tmp_path_factory.mktemp("rel"), status_shim=True if LINUX else None))






def item_value(md, name: str, item: str) -> int:
    """The value of item ``item`` of Enumeration variable ``name`` (from the model description)."""
    var = next(v for v in md.modelVariables if v.name == name)
    return next(int(i.value) for i in var.declaredType.items if i.name == item)


# ------------------------------------------------------------------ 1. resource locations
PATH_RUN = r"""
import json, os, sys
import fmpy
res = fmpy.simulate_fmu(sys.argv[1], stop_time=0.02, step_size=0.01, output_interval=0.01)
print(json.dumps(res["foot_z"].tolist()))
"""


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="the status shim (which decodes the location) is linux64")
@pytest.mark.parametrize("folder", ["ünï", "50%", "a%20b", "sp ace"])
def test_unpacked_under_a_non_ascii_or_percent_path(fmu, tmp_path, folder):
    """Case 1: the host died (SIGSEGV, rc 139) in fmi2Instantiate under such a folder: fmpy
    passes "file:///…/%C3%BCn%C3%AF/resources" and pythonfmu only decoded %20. A literal "%20"
    in a folder name (the fd fallback of the shim) and a space (pythonfmu's own case) too."""
    where = tmp_path / folder
    where.mkdir()
    with zipfile.ZipFile(fmu) as z:
        z.extractall(where)
    out = subprocess.run([sys.executable, "-c", PATH_RUN, str(where)], capture_output=True,
                         text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, (out.returncode, out.stderr[-2000:])
    z_fmu = np.array(json.loads(out.stdout.strip().splitlines()[-1]))
    q = direct_q(P, [0.01, 0.02])
    assert np.max(np.abs(z_fmu[1:] - q[:, 1])) < TOL


URI_FORMS = r"""
import ctypes, json, os, sys
from ctypes import byref
import fmpy
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation
unzip, locations = sys.argv[1], json.loads(sys.argv[2])
md = fmpy.read_model_description(os.path.join(unzip, "modelDescription.xml"))
out = []
for loc in locations:
    messages = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda _e, _n, st, _c, m: messages.append(m.decode()))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="uri")
    s.callbacks = cb
    comp = s.fmi2Instantiate(b"uri", fmi2CoSimulation, md.guid.encode(), loc.encode(),
                             byref(cb), 0, 0)
    if not comp:
        out.append([None, messages])
        s.freeLibrary()
        continue
    s.component = comp
    s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    out.append([s.getReal([refs["foot_z"]])[0], messages])
    s.terminate(); s.freeInstance()
print(json.dumps(out))
"""


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="the status shim (which decodes the location) is linux64")
def test_resource_location_uri_forms(fmu, tmp_path):
    """Case 1: FMI 2.0 resource locations are URIs: percent-encoded (either case of hex), with
    and without an authority ("file:/p", "file:///p", "file://localhost/p"), and the scheme in
    any case. A location that is no local folder is refused with a message, not a crash."""
    folder = tmp_path / "ünï 50%"
    folder.mkdir()
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    enc = (tmp_path / "ünï 50%").as_uri()  # file:///…/%C3%BCn%C3%AF%2050%25
    path = enc[len("file://"):]
    good = [f"{enc}/resources", f"file:{path}/resources", f"file://localhost{path}/resources",
            f"FILE://LocalHost{path}/resources", f"file://{path.lower()}/resources"]
    bad = [f"file://elsewhere.example{path}/resources", f"http://x{path}/resources",
           f"file://{path}%zz/resources", "resources"]
    out = subprocess.run([sys.executable, "-c", URI_FORMS, str(folder), json.dumps(good + bad)],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, (out.returncode, out.stderr[-2000:])
    got = json.loads(out.stdout.strip().splitlines()[-1])
    z = direct_q(P, [0.01])[0, 1]
    for loc, (value, _) in zip(good, got[: len(good)], strict=True):
        assert value is not None and abs(value - z) < TOL, loc
    words = ["names the host", "not a file URI", "malformed percent-encoding",
             "not an absolute path"]
    for loc, (value, messages), w in zip(bad, got[len(good):], words, strict=True):
        assert value is None, loc
        assert any(w in m for m in messages), (loc, messages)


# ------------------------------------------------------------------ 2. doStep's bound
def test_solver_steps_of_a_communication_step():
    assert solver_steps(0.01, 1e-3) == 10  # a multiple: h / dt
    assert solver_steps(1.5e-3, 1e-3) == 2  # equal sub-steps: ceil
    assert solver_steps(4e-4, 1e-3) == 1
    assert solver_steps(3 * 0.1, 0.1) == 3  # 0.30000000000000004 / 0.1: not 4
    assert solver_steps(1e9, 1e-3) == 10**12


@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
def test_absurd_step_is_refused_at_once_and_changes_nothing(fmu):
    """Case 2: doStep(0, 1e9) never returned (1e12 solver steps). A step of more than
    MAX_STEP_SOLVER_STEPS solver steps is refused with fmi2Error, as FMI 2.0 says for a step
    that "could not be carried out at all", with a one-line reason; the model stays where it
    was and the next valid step continues the direct run."""
    h = Host(fmu, "bound")
    h.init()
    too_long = (MAX_STEP_SOLVER_STEPS + 1) * P.sim.dt
    for size in (1e9, too_long, math.inf):
        assert h.status(h.s.doStep, 0.0, size) == ERROR, size
    msgs = [m for m in h.errors() if "step refused" in m]
    assert len(msgs) == 3 and all("\n" not in m for m in msgs)
    assert f"more than the {MAX_STEP_SOLVER_STEPS}" in msgs[0] and "the model stays at t = 0" \
        in msgs[0]
    for k in range(2):
        assert h.status(h.s.doStep, 0.01 * k, 0.01) == OK
    q = direct_q(P, [0.02])
    assert abs(h.real("foot_z") - q[0, 1]) < TOL and abs(h.real("foot_x") - q[0, 0]) < TOL
    h.free()


# ------------------------------------------------------------------ 3. memory
CYCLES = r"""
import ctypes, gc, json, sys
import fmpy
from fmpy.fmi2 import FMU2Slave
fmu, n, warm = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
md = fmpy.read_model_description(fmu)
unzip = fmpy.extract(fmu)
libc = ctypes.CDLL("libc.so.6")
def rss():
    gc.collect()
    libc.malloc_trim(0)  # what the process holds, not what malloc keeps for later
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
out = []
for k in range(warm + n):
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    s.instantiate()
    s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    s.terminate(); s.freeInstance()
    if k + 1 == warm or (k + 1 > warm and (k + 1 - warm) % 100 == 0):
        mod = sys.modules["CurvedBeamHopper"]
        out.append([k + 1, rss(), sys.getrefcount(mod.__dict__)])
print(json.dumps(out))
"""


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="/proc and glibc's malloc_trim")
def test_instantiate_free_cycles_keep_memory_flat(tmp_path):
    """Case 3: 500 instantiate/free cycles grew RSS by 3.4 MB per 100 (pythonfmu evaluated the
    slave file per instance and kept its new classes). After 100 cycles of warm-up, 500 more
    add < 2 MB, and the module's globals keep their reference count (pythonfmu's extra decref
    is given back, nothing more)."""
    tiny = HopperParams().replace(sim={"t_end": 0.02}, beam={"n_elements": 2})
    path = build_fmu(tiny, tmp_path)
    out = subprocess.run([sys.executable, "-c", CYCLES, str(path), "500", "100"],
                         capture_output=True, text=True, timeout=1800, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = json.loads(out.stdout.strip().splitlines()[-1])
    growth = rows[-1][1] - rows[0][1]
    assert growth < 2.0, rows  # MB over 500 cycles
    assert len({r[2] for r in rows}) == 1, rows


# ------------------------------------------------------------------ 4. bounded, exact states
TINY = HopperParams().replace(sim={"t_end": 1.0}, beam={"n_elements": 4})


def _full_newton(monkeypatch) -> None:
    """Exudyn's full Newton (a Jacobian per iteration): a restarted solver has nothing left
    that the snapshot did not carry."""
    import cbh_exu.simulation.stepper as stepper_module

    orig = stepper_module.solver_settings

    def settings(*args, **kwargs):
        ss = orig(*args, **kwargs)
        ss.timeIntegration.newton.useModifiedNewton = False
        return ss

    monkeypatch.setattr(stepper_module, "solver_settings", settings)


@pytest.mark.parametrize("kind, formulation, update", [
    ("rigid_chain", "bodies", "event"), ("rigid_chain", "tree", "step"),
    ("ancf", "bodies", "event")])
def test_snapshot_holds_the_whole_state(monkeypatch, kind, formulation, update):
    """With full Newton a run resumed from a snapshot (q, q̇, q̈, the algorithmic accelerations,
    the contact states, the command) continues bit for bit like the uninterrupted run: the
    snapshot misses nothing of the integrator's state. (With modified Newton the resumed run's
    fresh Jacobian moves it within the Newton tolerance: that is why the live run restarts at
    its checkpoints too, see cbh_exu/fmu/checkpoint.py.)"""
    _full_newton(monkeypatch)
    p = TINY.replace(beam={"kind": kind, "formulation": formulation},
                     sim={"contact_update": update})
    a = Stepper(p, record=False).initialize()
    t = 0.0
    for _ in range(30):
        assert a.do_step(t, 0.01)
        t += 0.01
    a.set_omega_command(24.0)
    b = resume(p, take_snapshot(a))
    for _ in range(40):
        assert a.do_step(t, 0.01) and b.do_step(t, 0.01)
        t += 0.01
        qa, qta = a.state_vectors()
        qb, qtb = b.state_vectors()
        assert np.array_equal(qa, qb) and np.array_equal(qta, qtb), t
    assert [pt.state for pt in a.robot.points] == [pt.state for pt in b.robot.points]
    a.close()
    b.close()


def test_checkpointed_run_restores_bitwise_and_stays_bounded():
    """Case 4: the journal grew by ~120 B per step and setFMUstate replayed the run from t = 0.
    With a checkpoint every 100 solver steps (the FMU: CHECKPOINT_STEPS) the journal holds at
    most 100 steps, and a state saved before or after a checkpoint, restored after further
    checkpoints, continues bit for bit like the original run (which restarted at the same
    checkpoints)."""
    run = CheckpointedRun(TINY, every=100)
    t, h = 0.0, 0.01
    saved = {}
    journals = []
    for k in range(60):  # 600 solver steps: checkpoints at 1, 2, ... 6 s... of 0.1 s each
        if k in (15, 33):
            saved[k] = (t, run.get_state())
        assert run.do_step(t, h)
        if k == 20:
            run.set_omega_command(23.0)
        t += h
        journals.append(run.journal_length())
    assert run.n_checkpoints == 6 and max(journals) <= 10 + 1  # 10 steps (+ a command)
    for k, (t0, state) in saved.items():
        ref = CheckpointedRun(TINY, every=100)
        tt = 0.0
        for j in range(k):
            ref.do_step(tt, h)
            if j == 20:
                ref.set_omega_command(23.0)
            tt += h
        run.set_state(state)
        tt = t0
        for j in range(k, k + 25):
            assert run.do_step(tt, h) and ref.do_step(tt, h)
            if j == 20:
                run.set_omega_command(23.0)
                ref.set_omega_command(23.0)
            tt += h
            assert np.array_equal(run.stepper.state_vectors()[0], ref.stepper.state_vectors()[0])
            assert run.outputs() == ref.outputs(), (k, j)
        ref.close()
    run.close()


@pytest.mark.slow
def test_fmu_state_across_a_checkpoint_is_exact_and_bounded(tmp_path):
    """Case 4 through the FMU: states saved before and after the first checkpoint
    (CHECKPOINT_STEPS solver steps) are restored after it and continue bit for bit like the
    original run; the state then holds the journal since that checkpoint only."""
    from cbh_exu.fmu.checkpoint import CHECKPOINT_STEPS

    p = HopperParams().replace(sim={"t_end": 3.0}, beam={"n_elements": 2})
    dt_comm = 0.01
    # where the first checkpoint falls (the run's own count of accepted solver steps)
    run = CheckpointedRun(p)
    first = 0
    while run.n_checkpoints == 0:
        run.do_step(first * dt_comm, dt_comm)
        first += 1
    assert first <= round(CHECKPOINT_STEPS * p.sim.dt / dt_comm)
    n_steps = first + 40
    for k in range(first, n_steps):
        run.do_step(k * dt_comm, dt_comm)
    assert run.n_checkpoints == 1
    assert run.journal_length() == n_steps - first  # the journal since the checkpoint only
    run.close()
    path = str(build_fmu(p, tmp_path))
    h = Host(path, "ckpt")
    h.init()
    names = ["foot_x", "foot_z", "rotor_angle", "contact0_fn", "contact1_ft"]
    refs = [h.refs[n] for n in names]
    before, after = first - 30, first + 10
    saved, outputs = {}, {}
    for k in range(n_steps):
        if k in (before, after):
            saved[k] = h.s.getFMUstate()
        h.s.doStep(k * dt_comm, dt_comm)
        outputs[k + 1] = h.s.getReal(refs)
    for k, state in saved.items():
        h.s.setFMUstate(state)
        for j in range(k, n_steps):
            h.s.doStep(j * dt_comm, dt_comm)
            assert h.s.getReal(refs) == outputs[j + 1], (k, j)
        h.s.freeFMUstate(state)
    h.free()


# ------------------------------------------------------------------ 5. a full disk
@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="ulimit -f")
def test_full_disk_is_one_line_and_leaves_no_half_written_fmu(tmp_path):
    """Case 5: a file-size limit (EFBIG; ENOSPC and EROFS take the same path) while building:
    one line naming the FMU and the reason, no traceback, exit status 1, nothing half-written
    in the destination, and an FMU already there stays as it was."""
    dest = tmp_path / "out"
    dest.mkdir()
    old = dest / FMU_NAME
    old.write_bytes(b"an FMU built before")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    cmd = (f"ulimit -f 400; exec {sys.executable} -m cbh_exu task=fmu task.dest={dest}"
           f" hydra.run.dir={tmp_path / 'run'}")
    out = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300,
                         env=env, cwd=tmp_path)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "Traceback" not in out.stderr, out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert lines == [f"error: cannot write {old}: file too large"], out.stderr
    assert sorted(p.name for p in dest.iterdir()) == [FMU_NAME]
    assert old.read_bytes() == b"an FMU built before"


# ------------------------------------------------------------------ 6. the model description
def test_choice_parameters_are_enumerations_of_their_facts(fmu):
    """Case 6: the parameters whose facts have string choices (and beam.kind, the registry's
    kinds) were free Strings. They are Enumerations whose items are named as the choices, with
    the same names and the same defaults (their start is the default's item)."""
    from cbh_exu.beams.registry import beam_kinds

    md = fmpy.read_model_description(fmu)
    names = {v.name: v for v in md.modelVariables}
    stringy = {k for k, (_, f) in parameter_facts().items()
               if f.choices and all(isinstance(c, str) for c in f.choices)}
    assert stringy >= {"design.shape", "design.material", "beam.formulation", "contact.backend",
                       "sim.contact_update", "foot.pitch_inertia_model"}
    assert set(ENUMERATIONS) == stringy | {"beam.kind", "head.direction"}
    for key in stringy | {"beam.kind"}:
        v = names[key]
        assert v.type == "Enumeration" and v.causality == "parameter", key
        choices = beam_kinds() if key == "beam.kind" else parameter_facts()[key][1].choices
        assert [i.name for i in v.declaredType.items] == list(choices), key
        group, field = key.split(".")
        default = getattr(getattr(P, group), field)
        start = next(i.name for i in v.declaredType.items if i.value == v.start)
        assert start == default, key
    assert not [v.name for v in md.modelVariables if v.type == "String"]


def test_enumeration_item_sets_the_choice(fmu):
    """Setting an enumeration's item (fmi2SetInteger) gives the run of that choice."""
    h = Host(fmu, "enum")
    h.init(**{"design.shape": item_value(h.md, "design.shape", "circle")})
    for k in range(2):
        h.s.doStep(0.01 * k, 0.01)
    q = direct_q(P.replace(design={"shape": "circle"}), [0.02])
    assert abs(h.real("foot_z") - q[0, 1]) < TOL
    h.free()


@pytest.mark.skipif(not LINUX, reason="the status shim is linux64 only")
@pytest.mark.parametrize("name, bad", [("head.direction", 0), ("design.shape", 99),
                                       ("beam.kind", -3)])
def test_value_outside_an_enumeration_is_refused(fmu, name, bad):
    """head.direction let 0 through (min -1, max 1): an item value that is not one of the
    enumeration's is refused at once, naming the key and the items; the value is kept."""
    h = Host(fmu, "bad-item")
    h.s.setupExperiment(startTime=0.0)
    h.s.enterInitializationMode()
    assert h.status(h.s.setInteger, [h.refs[name]], [bad]) == ERROR
    assert any(name in m and "must be one of its enumeration's items" in m for m in h.errors())
    assert h.s.getInteger([h.refs[name]]) == [int(h.vars[name].start)]
    h.s.exitInitializationMode()
    h.s.doStep(0.0, 0.01)
    h.free()


def test_optional_material_values_say_what_is_true(fmu):
    """design.youngs_modulus/density/yield_strength said both "0 = the material's" and "must
    be > 0". In the FMU 0 is "unset" (the material's value), a value that is set is > 0; the
    description says that, once (the facts), and 0 gives the material's run."""
    md = fmpy.read_model_description(fmu)
    names = {v.name: v for v in md.modelVariables}
    for key in OPTIONAL_FLOATS:
        desc = names[key].description
        assert "0 in the FMU" in desc and "must be > 0" not in desc, desc
        assert desc.startswith(parameter_facts()[key][1].doc), key
        assert float(names[key].min) == 0.0
    h = Host(fmu, "material")
    h.init(**{"design.youngs_modulus": 0.0, "design.density": 0.0})
    h.s.doStep(0.0, 0.01)
    assert abs(h.real("foot_z") - direct_q(P, [0.01])[0, 1]) < TOL
    h.free()


def test_negative_omega_command_is_the_signed_command(fmu):
    """omega_command was described as a magnitude while -10 reversed the rotor. It is the signed
    command in head.direction's sense (the robots drive the motor at direction·omega_des):
    rotor_speed, counted in head.direction's sense, follows a negative command to its sign (the
    controller's time constant is I_rot/k_ctrl = 0.4 ms), and 0 stops the rotor."""
    assert "signed" in {v.name: v for v in fmpy.read_model_description(fmu).modelVariables}[
        "omega_command"].description
    h = Host(fmu, "signed")
    h.init(omega_command=-15.0)
    t = 0.0
    for target in (-15.0, 0.0, 12.0):
        h.s.setReal([h.refs["omega_command"]], [target])
        for _ in range(10):
            h.s.doStep(t, 0.01)
            t += 0.01
        assert h.real("rotor_speed") == pytest.approx(target, abs=1.5), target
    h.free()


NO_EXUDYN = r"""
import sys
sys.modules["exudyn"] = None  # a host Python without exudyn
import fmpy
messages = []
try:
    fmpy.simulate_fmu(sys.argv[1], stop_time=0.02,
                      logger=lambda *a: messages.append(a[-1].decode()))
except Exception as exc:
    print("failed:", exc)
print("MESSAGES", repr(messages))
"""


@pytest.mark.slow
@pytest.mark.skipif(not LINUX, reason="the status shim forwards the message (linux64)")
def test_host_without_exudyn_gets_a_hint(fmu, tmp_path):
    """Case 6: a host Python without exudyn failed with "Failed to instantiate model" and no
    hint. The host's logger now gets one line naming the missing package and how to install it."""
    out = subprocess.run([sys.executable, "-c", NO_EXUDYN, fmu], capture_output=True,
                         text=True, timeout=300, cwd=tmp_path)
    assert "Failed to instantiate model" in out.stdout, out.stdout + out.stderr
    messages = ast.literal_eval(out.stdout.split("MESSAGES", 1)[1].strip())
    hint = [m for m in messages if "exudyn" in m]
    assert len(hint) == 1 and "\n" not in hint[0], messages  # one line
    assert "package exudyn" in hint[0] and "pythonfmu deploy" in hint[0], hint
    assert "pip install exudyn>=1.13" in hint[0], hint


def test_enumeration_items_of_a_custom_material():
    """A config's custom material (its E and rho set) is an item of its own (the start value
    stays the built one)."""
    items = enumeration_items("design.material", "titanium")
    assert [i[2] for i in items] == ["aluminium", "steel", "titanium"]
    assert items[-1][1] == 3
