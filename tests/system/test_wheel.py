"""The package works when installed from a wheel, not only as an editable checkout.

``pip wheel .`` builds the wheel (setuptools from the package registry, as ``pip install .``
does); the wheel must carry the Hydra configs and the FMU's sources as package data. A fresh
virtual environment gets the wheel alone (``--no-deps``) and borrows the third-party packages of
this test's environment through a path entry, so nothing of the checkout is importable there (no
editable finder: ``.pth`` files of a path entry are not executed). Then, from an unrelated folder,
``python -m cbh_exu sim.t_end=1`` and ``python -m cbh_exu task=fmu`` run as the README says.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

#: files that only exist in the checkout's conf/ and fmu/ unless the wheel ships them
PACKAGE_DATA = ("cbh_exu/conf/config.yaml", "cbh_exu/conf/design/table4_1.yaml",
                "cbh_exu/conf/task/shape.yaml", "cbh_exu/conf/hydra/callbacks/collect.yaml",
                "cbh_exu/fmu/CurvedBeamHopper.py", "cbh_exu/fmu/requirements.txt",
                "cbh_exu/fmu/shim/fmi2_status_shim.c")


#: what a fresh clone does not have
CHECKOUT_ONLY = (".git", ".venv*", "build", "dist", "*.egg-info", "outputs", "multirun",
                 "__pycache__", ".pytest_cache", ".ruff_cache", ".ipynb_checkpoints")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # a clean copy: setuptools reuses a checkout's build/ and *.egg-info/SOURCES.txt, which would
    # let a wheel pass with files that the package data no longer names
    src = out / "src"
    shutil.copytree(ROOT, src, symlinks=True, ignore=shutil.ignore_patterns(*CHECKOUT_ONLY))
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                            str(out), str(src)], capture_output=True, text=True, timeout=900)
    if built.returncode != 0 and "Could not find a version" in built.stderr:
        pytest.skip(f"pip could not fetch the build backend: {built.stderr.strip()[-300:]}")
    assert built.returncode == 0, built.stderr
    (path,) = out.glob("cbh_exu-*.whl")
    return path


@pytest.fixture(scope="module")
def fresh_python(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    env_dir = tmp_path_factory.mktemp("venv") / "fresh"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                              "['purelib'])"], capture_output=True, text=True, check=True)
    # this environment's third-party packages, as a plain path entry after the venv's own
    (Path(purelib.stdout.strip()) / "borrowed_site.pth").write_text(
        "\n".join(site.getsitepackages()) + "\n")
    inst = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index",
                           str(wheel)], capture_output=True, text=True, timeout=600)
    assert inst.returncode == 0, inst.stderr
    return py


def _env() -> dict[str, str]:
    """No PYTHONPATH (a helper's or CI's checkout must not leak in); Agg backend."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["MPLBACKEND"] = "Agg"
    return env


def test_wheel_carries_the_configs_and_the_fmu_sources(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = [f for f in PACKAGE_DATA if f not in names]
    assert not missing, f"the wheel lacks {missing}"
    # every YAML of the checkout's conf/ is in the wheel
    yamls = {f"cbh_exu/conf/{p.relative_to(ROOT / 'cbh_exu' / 'conf')}"
             for p in (ROOT / "cbh_exu" / "conf").rglob("*.yaml")}
    assert yamls and yamls <= names, sorted(yamls - names)


def test_installed_package_is_not_the_checkout(fresh_python: Path, tmp_path: Path) -> None:
    out = subprocess.run([str(fresh_python), "-c", "import cbh_exu; print(cbh_exu.__file__)"],
                         capture_output=True, text=True, cwd=tmp_path, env=_env(), timeout=120)
    assert out.returncode == 0, out.stderr
    where = Path(out.stdout.strip()).resolve()
    assert ROOT not in where.parents, f"imported the checkout: {where}"
    assert "site-packages" in where.parts


def test_simulate_from_an_unrelated_folder(fresh_python: Path, tmp_path: Path) -> None:
    run = subprocess.run([str(fresh_python), "-m", "cbh_exu", "sim.t_end=1",
                          f"hydra.run.dir={tmp_path / 'run'}"], capture_output=True, text=True,
                         cwd=tmp_path, env=_env(), timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["ok"] is True and metrics["speed"] == metrics["speed"]  # not NaN
    assert (tmp_path / "run" / ".hydra" / "config.yaml").exists()


def test_fmu_task_from_an_unrelated_folder(fresh_python: Path, tmp_path: Path) -> None:
    pytest.importorskip("pythonfmu")
    pytest.importorskip("fmpy")
    run = subprocess.run([str(fresh_python), "-m", "cbh_exu", "task=fmu",
                          f"hydra.run.dir={tmp_path / 'run'}"], capture_output=True, text=True,
                         cwd=tmp_path, env=_env(), timeout=900)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert "fmpy validate: no problems" in run.stdout
    fmu = tmp_path / "run" / "CurvedBeamHopper.fmu"
    names = zipfile.ZipFile(fmu).namelist()
    assert "resources/CurvedBeamHopper.py" in names
    assert "resources/cbh_exu/conf/config.yaml" in names
