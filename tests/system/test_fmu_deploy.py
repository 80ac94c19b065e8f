"""fmu/README.md's recipe for a Python host, followed literally in a fresh virtual environment.

A new venv gets only what the README says (pythonfmu for the deploy command, fmpy as the host);
``pythonfmu deploy -f CurvedBeamHopper.fmu`` installs the FMU's own requirements (exudyn, numpy);
the FMU then runs there without cbh_exu installed and reproduces a direct run of this process.
Needs the package registry (as CI has); it is skipped when pip cannot reach it.
"""

from __future__ import annotations

import json
import os
import subprocess
import venv
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # builds a fresh venv and installs into it

pytest.importorskip("pythonfmu")

from cbh_exu.fmu.build import build_fmu  # noqa: E402
from cbh_exu.params import HopperParams  # noqa: E402
from cbh_exu.robots.registry import build_robot  # noqa: E402
from cbh_exu.simulation import simulate  # noqa: E402

P = HopperParams().replace(sim={"t_end": 0.3}, beam={"n_elements": 4})

RUN = """
import json, sys
import fmpy
res = fmpy.simulate_fmu(sys.argv[1], stop_time=0.3, output_interval=0.01,
                        output=["foot_x", "foot_z", "head_z"])
print(json.dumps({k: res[k].tolist() for k in ("time", "foot_x", "foot_z", "head_z")}))
"""


def _pip(py: Path, *args: str) -> None:
    out = subprocess.run([str(py), "-m", "pip", "install", "-q", *args], capture_output=True,
                         text=True, timeout=900)
    if out.returncode != 0:
        pytest.skip(f"pip could not install {args}: {out.stderr.strip().splitlines()[-1:]}")


def test_deploy_recipe_in_a_fresh_venv(tmp_path: Path) -> None:
    fmu = build_fmu(P, tmp_path / "fmu")
    env_dir = tmp_path / "host"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    _pip(py, "pythonfmu==0.7.0", "fmpy")
    deploy = subprocess.run([str(env_dir / "bin" / "pythonfmu"), "deploy", "-f", str(fmu)],
                            capture_output=True, text=True, timeout=900)
    assert deploy.returncode == 0, deploy.stderr
    # the host environment has exudyn now, and no cbh_exu: the FMU carries its own copy (and a
    # PYTHONPATH pointing at this checkout, as for the test run itself, must not add one)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    probe = subprocess.run([str(py), "-c", "import exudyn, importlib.util as u;"
                            " print(u.find_spec('cbh_exu') is None)"],
                           capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env)
    assert probe.stdout.strip() == "True", probe.stderr
    run = subprocess.run([str(py), "-c", RUN, str(fmu)], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path, env=env)
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout.strip().splitlines()[-1])

    ref = simulate(P)
    assert ref.ok
    kin = build_robot(P).kinematics(ref.trajectory.q, ref.trajectory.qt)
    t = np.asarray(got["time"])
    idx = [int(np.argmin(np.abs(ref.trajectory.t - ti))) for ti in t]
    assert np.max(np.abs(ref.trajectory.t[idx] - t)) < 1e-9
    np.testing.assert_allclose(got["foot_x"], kin["foot"][idx, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["foot_z"], kin["foot"][idx, 1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["head_z"], kin["head"][idx, 1], rtol=0, atol=1e-9)
