"""Tests of ``python -m cbh_exu`` (subprocesses): outputs, help, user errors, eps lists. The
in-process parts (argv rewriting, error lines): tests/unit/test_cli_parse.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml

from cbh_exu.app.config import write_design
from cbh_exu.evaluate import evaluate
from cbh_exu.params import HopperParams
from cbh_exu.params.models import apply_model

REPO = Path(__file__).resolve().parents[2]


def run_cli(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("HYDRA_FULL_ERROR", "CBH_EXU_FULL_ERROR")}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    env["MPLBACKEND"] = "Agg"
    return subprocess.run([sys.executable, "-m", "cbh_exu", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


# ------------------------------------------------------------------------------------------------
# a short run, end to end

T_END = 0.3


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    out = tmp / "out"
    res = run_cli(f"sim.t_end={T_END}", f"hydra.run.dir={out}", cwd=tmp)
    return res, out


def test_simulate_writes_all_files(short_run):
    res, out = short_run
    assert res.returncode == 0, res.stderr
    for name in ("config.yaml", "metrics.json", "trajectory.npz", "trajectory.csv",
                 "summary.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert not (out / "animation.gif").exists()
    assert "speed" in res.stdout and "m/s" in res.stdout


def test_metrics_json_is_strict_json_with_all_metrics(short_run):
    _, out = short_run

    def no_constants(token):
        raise AssertionError(f"non-standard JSON constant {token}")

    metrics = json.loads((out / "metrics.json").read_text(), parse_constant=no_constants)
    # the CLI's default: the report's robot in the converged model (params.models)
    ref = evaluate(apply_model(HopperParams(), "converged").replace(sim={"t_end": T_END})).metrics
    assert set(metrics) == set(ref)
    assert metrics["success"] is True and isinstance(metrics["speed"], float)
    assert metrics["speed"] == pytest.approx(ref["speed"], rel=1e-9)
    assert metrics["t_fall"] is None  # NaN → null


def test_config_yaml_is_the_resolved_config(short_run):
    _, out = short_run
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["sim"]["t_end"] == T_END
    assert cfg["design"]["thickness"] == 1.1e-3
    assert cfg["task"]["kind"] == "simulate"


def test_trajectory_files(short_run):
    _, out = short_run
    data = np.load(out / "trajectory.npz")
    n_t = len(data["t"])
    assert data["t"][-1] == pytest.approx(T_END)
    for key in ("q", "qt", "contact_fx", "contact_fz", "contact_state", "foot_x", "foot_z",
                "foot_pitch", "head_x", "head_z", "rotor_speed", "rotor_speed_cmd", "nodes"):
        assert len(data[key]) == n_t, key
    units = json.loads(str(data["units"]))
    assert units["foot_x"] == "m" and units["rotor_speed"] == "rad/s"
    assert data["rotor_speed_cmd"][0] == pytest.approx(-19.45)
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t [s]", "foot_x [m]", "foot_z [m]"]
    assert "rotor_speed [rad/s]" in header and "contact_fz_0 [N]" in header
    csv = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert csv.shape == (n_t, len(header))
    np.testing.assert_allclose(csv[:, 1], data["foot_x"], rtol=1e-8, atol=1e-12)


@pytest.mark.slow
def test_animate_writes_gif(tmp_path):
    from PIL import Image

    out = tmp_path / "out"
    res = run_cli("sim.t_end=0.2", "animate=true", f"hydra.run.dir={out}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    with Image.open(out / "animation.gif") as gif:
        assert gif.n_frames >= 4
    # the rendering shows its progress (frames) on stderr
    assert "rendering animation.gif" in res.stderr and "frame" in res.stderr


@pytest.mark.slow
def test_saved_design_runs_with_one_override(tmp_path):
    p = HopperParams().replace(design={"omega": 21.25, "thickness": 1.2e-3})
    write_design(p, tmp_path / "saved", "best")
    out = tmp_path / "out"
    res = run_cli("--config-dir", str(tmp_path / "saved"), "design=best", "sim.t_end=0.1",
                  f"hydra.run.dir={out}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["design"]["omega"] == 21.25 and cfg["design"]["thickness"] == 1.2e-3


# ------------------------------------------------------------------------------------------------
# help


@pytest.mark.slow
def test_version_is_ours(tmp_path):
    """``--version`` prints the installed distribution's version (not Hydra's), and writes no
    run folder."""
    from importlib.metadata import version

    res = run_cli("--version", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith(f"cbh_exu {version('cbh_exu')} ")
    assert f"exudyn {version('exudyn')}" in res.stdout
    assert not any(tmp_path.iterdir())


def test_help_names_tasks_keys_units_and_examples(tmp_path):
    res = run_cli("--help", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    text = res.stdout
    for word in ("simulate", "sweep", "optimize", "fidelity", "fmu", "design.depth",
                 "design.height", "design.thickness", "design.width", "design.omega",
                 "design.offset_angle", "beam.n_elements", "sim.t_end", "sim.dt", "eps",
                 "workers", "animate", "rad/s", "Examples", "--config-dir", "--hydra-help",
                 "rigid_chain", "table4_1"):
        assert word in text, word
    assert "(now 19.45)" in text
    res = run_cli("--hydra-help", cwd=tmp_path)
    assert res.returncode == 0 and "Hydra" in res.stdout


# ------------------------------------------------------------------------------------------------
# user errors: one line on stderr naming the key, status 2, no traceback

ERRORS = {
    "negative thickness": (["design.thickness=-0.001"], ["design.thickness", "> 0"]),
    "zero depth": (["design.depth=0"], ["design.depth"]),
    "odd N": (["beam.n_elements=15"], ["beam.n_elements", "even"]),
    "unknown shape": (["design.shape=blob"], ["design.shape", "ellipse_trim"]),
    "unknown material": (["design.material=wood"], ["design.material", "aluminium", "steel"]),
    "non-number": (["design.thickness=abc"], ["design.thickness", "abc"]),
    "non-integer": (["beam.n_elements=abc"], ["beam.n_elements"]),
    "unknown key": (["design.typo=1"], ["design.typo", "thickness"]),
    "unknown top-level key": (["typo=1"], ["typo", "eps"]),
    "unknown group option": (["beam=nonexistent"], ["beam", "rigid_chain", "hencky_chain"]),
    "unknown task": (["task=nonexistent"], ["task", "simulate"]),
    "unknown task kind": (["task.kind=nope"], ["task.kind", "simulate", "fidelity"]),
    "ambiguous comma list": (["design.omega=18,20"], ["design.omega", "--multirun"]),
    "bad points": (["design.shape=polyline", "design.points=[[0,0],[a]]"], ["design.points"]),
    "unknown flag": (["--bogus"], ["--bogus", "--help"]),
    "override syntax": (["eps=[0.8"], ["eps", "override_grammar"]),
    # physics that cannot be (issue 12): refused before the run
    "no ground": (["contact.k_z=0"], ["contact.k_z", "cannot carry"]),
    "head in the ground": (["design.offset_angle=3.14"], ["design.offset_angle", "ground"]),
    "beam in the ground": (["design.shape=polyline", "beam.n_elements=8",
                            "design.points=[[0,0],[-0.1,-0.05],[-0.1,0.25],[0,0.3]]"],
                           ["design.points", "inside the ground"]),
    "no gravity": (["sim.gravity_g=0"], ["sim.gravity_g", "> 0"]),
    "speed window too long": (["sim.t_end=3", "sim.speed_window=20"],
                              ["sim.speed_window", "sim.t_end"]),
    # the report's chain: 16 elements, 906 B a sample; 10**7 steps (the step limit) record 9 GB
    "tiny step": (["model=report", "sim.t_end=10", "sim.dt=1e-6"], ["GB", "sim.record_every=46"]),
    "2e12 steps": (["sim.t_end=2", "sim.dt=1e-12", "sim.record_every=1000000000"],
                   ["sim.t_end / sim.dt", "2e+12 time steps", "CBH_ALLOW_LARGE=1"]),
    "long run": (["sim.t_end=300"], ["MB", "sim.record_every=2"]),
    "fidelity odd N": (["task=fidelity", "task.rigid_n=[7]"], ["task.rigid_n", "even"]),
    "fidelity N = 0": (["task=fidelity", "task.ancf_n=[0]"], ["task.ancf_n"]),
    "fidelity t_end": (["task=fidelity", "task.t_end=-1"], ["task.t_end"]),
    "sweep of a soft ground": (["task=size", "contact.k_z=1"], ["contact.k_z"]),
}


@pytest.fixture(scope="module")
def error_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("errors")
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = {name: pool.submit(run_cli, "sim.t_end=0.05", *args, cwd=tmp)
                   for name, (args, _) in ERRORS.items()}
        return {name: f.result() for name, f in futures.items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ERRORS))
def test_user_error_is_one_line(error_runs, name):
    res = error_runs[name]
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error: ")
    for word in ERRORS[name][1]:
        assert word in lines[0], (word, lines[0])


def one_error_line(res: subprocess.CompletedProcess, *words: str) -> str:
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


@pytest.mark.slow
def test_malformed_design_file_is_one_line_naming_it(tmp_path):
    bad = tmp_path / "bad" / "design"
    bad.mkdir(parents=True)
    (bad / "broken.yaml").write_text("shape: ellipse\ndepth: [0.1\n")
    for extra in ([], ["--help"]):
        res = run_cli("-cd", str(tmp_path / "bad"), "design=broken", *extra, cwd=tmp_path)
        one_error_line(res, str(bad / "broken.yaml"), "line 2", "malformed YAML")


def test_malformed_yaml_in_conf_is_one_line_even_for_help(tmp_path):
    import shutil

    copy = tmp_path / "repo"
    shutil.copytree(REPO / "cbh_exu", copy / "cbh_exu",
                    ignore=shutil.ignore_patterns("__pycache__"))
    broken = copy / "cbh_exu" / "conf" / "sim" / "default.yaml"  # conf/ is package data
    broken.write_text(broken.read_text() + "oops: [1, 2\n")
    env = {k: v for k, v in os.environ.items()
           if k not in ("HYDRA_FULL_ERROR", "CBH_EXU_FULL_ERROR")}
    env.update(PYTHONPATH=str(copy), MPLBACKEND="Agg")
    res = subprocess.run([sys.executable, "-m", "cbh_exu", "--help"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    one_error_line(res, str(broken), "malformed YAML")


@pytest.mark.slow
def test_unwritable_output_folder_is_one_line(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    res = run_cli("sim.t_end=0.05", f"hydra.run.dir={blocker / 'out'}", cwd=tmp_path)
    one_error_line(res, str(blocker / "out"), "Not a directory")
    res = run_cli("task=fmu", f"task.dest={blocker / 'fmu'}", f"hydra.run.dir={tmp_path / 'o'}",
                  cwd=tmp_path)
    one_error_line(res, str(blocker))


@pytest.mark.slow
def test_help_examples_do_not_mislead(tmp_path):
    """A value task's eps is the value itself: its example must lie in the task's range."""
    from cbh_exu.app.task_files import load_task

    text = run_cli("--help", cwd=tmp_path).stdout
    examples = [ln.split("#")[0].split() for ln in text.splitlines()
                if "python -m cbh_exu" in ln and " eps=" in ln]
    assert any("task=frequency" in words for words in examples)
    for words in examples:
        args = dict(w.split("=", 1) for w in words if "=" in w)
        task = load_task(args["task"])
        eps = [float(v) for v in args["eps"].split(",")]
        lo, hi = task.eps_range
        if task.mode == "value":  # e.g. frequency: omega [rad/s], default range 18.5..20
            assert all(lo / 2 <= v <= 2 * hi for v in eps), (words, task.eps_range)
        else:  # a scale factor around the design (1 = the design)
            assert all(0.2 <= v <= 5 for v in eps), words


@pytest.mark.slow
def test_value_sweep_far_outside_its_range_warns(tmp_path):
    res = run_cli("task=frequency", "eps=0.8,1.2", "n=2", "sim.t_end=0.05", "workers=1",
                  f"hydra.run.dir={tmp_path / 'out'}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    warn = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warn) == 1 and "design.omega" in warn[0] and "rad/s" in warn[0], res.stderr


# ------------------------------------------------------------------------------------------------
# eps lists


def test_eps_comma_list_is_a_list_without_multirun(tmp_path):
    res = run_cli("eps=0.8,1.2", "--cfg", "job", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert yaml.safe_load(res.stdout)["eps"] == [0.8, 1.2]


@pytest.mark.slow
def test_eps_comma_list_sweeps_with_multirun(tmp_path):
    sweep = tmp_path / "multi"
    res = run_cli("-m", "eps=0.8,1.2", "sim.t_end=0.05", f"hydra.sweep.dir={sweep}",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    eps = sorted(yaml.safe_load((d / "config.yaml").read_text())["eps"]
                 for d in sweep.iterdir() if d.is_dir())
    assert eps == [0.8, 1.2]


# ------------------------------------------------------------------------------------------------
# logging: Hydra's job log tells the story of a run


@pytest.mark.slow  # the CLI in a subprocess
def test_job_log_has_the_progress_and_the_result_which_the_console_shows_once(tmp_path):
    run = tmp_path / "run"
    res = run_cli("sim.t_end=0.1", "n=3", f"hydra.run.dir={run}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    log = (run / "cbh_exu.log").read_text()
    # progress and diagnostics: the package's loggers, with their names and levels
    assert ("[cbh_exu.app.runners][INFO] - simulating 0.1 s of ellipse (hencky_chain,"
            " 24 elements, static start; model=converged)") in log
    assert "[cbh_exu.app.runners][WARNING] - n is used by sweep tasks" in log
    # the final result: in the log file, and on the console exactly once
    assert f"[cbh_exu.result][INFO] - outputs: {run}" in log
    assert "speed" in log and "metrics:" in log
    assert res.stdout.count(f"outputs: {run}") == 1
    assert res.stdout.count("metrics:") == 1
    # stdout is the result alone (`> out`); the log lines are on stderr
    assert "[INFO]" not in res.stdout and "[WARNING]" not in res.stdout
    assert "[WARNING] cbh_exu.app.runners: n is used by sweep tasks" in res.stderr
