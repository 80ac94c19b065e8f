"""A multirun sweep through Hydra's Ray launcher on a local Ray instance, collected into one table.

Ray listens on loopback only. Given a folder (``_temp_dir``, ``RAY_TMPDIR``), it keeps its
temporary files there, and they are the user's; given none, the multirun gives it one of its own
and removes it at the end (:class:`cbh_exu.app.collect.RayTempDir`): no ``session_*`` folder is
left behind. Skipped where Ray or hydra-ray-launcher is not installed (optional: ``pip install
hydra-ray-launcher``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # starts a local Ray cluster

pytest.importorskip("ray")
pytest.importorskip("hydra_plugins.hydra_ray_launcher")

from cbh_exu.studies.sweep import read_table  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def test_ray_multirun_collects_one_sweep(tmp_path):
    # Ray's socket paths must stay below ~107 characters: a short folder inside tmp_path's root
    ray_tmp = Path(tempfile.mkdtemp(prefix="ray", dir=tmp_path.parent if len(str(tmp_path)) > 40
                                    else tmp_path))
    sweep_dir = tmp_path / "multi"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "CBH_PROGRESS": "0",
           "RAY_USAGE_STATS_ENABLED": "0", "RAY_TMPDIR": str(ray_tmp),
           "RAY_ENABLE_UV_RUN_RUNTIME_ENV": "0"}
    args = [sys.executable, "-m", "cbh_exu", "-m", "hydra/launcher=ray_local",
            "task=size", "eps=0.9,1.0,1.1",
            "sim.t_end=0.3", "beam.n_elements=8",
            f"hydra.sweep.dir={sweep_dir}",
            f"+hydra.launcher.ray.init._temp_dir={ray_tmp}",
            "+hydra.launcher.ray.init._node_ip_address=127.0.0.1",
            "+hydra.launcher.ray.init.num_cpus=2"]
    # the local Ray instance started by the launcher's ray.init ends with the driver process
    out = subprocess.run(args, capture_output=True, text=True, env=env, cwd=tmp_path,
                         timeout=240)
    assert out.returncode == 0, out.stderr[-3000:]
    rows = read_table(sweep_dir / "results.csv")
    assert [float(r["eps"]) for r in rows] == [0.9, 1.0, 1.1]
    assert sorted(r["job"] for r in rows) == ["0", "1", "2"]
    assert all(r["success"] in ("1", "0", "-1") for r in rows)
    assert (sweep_dir / "speed_vs_eps.png").exists()
    if any(r["success"] == "1" for r in rows):
        assert (sweep_dir / "best_design.yaml").exists()
    assert any(ray_tmp.iterdir())  # Ray wrote its session there: the user's folder, kept


def _sessions(root: Path) -> set[str]:
    return {p.name for p in root.glob("session_*")} if root.is_dir() else set()


def test_ray_leaves_no_session_folder_behind(tmp_path):
    temp = Path(tempfile.mkdtemp(prefix="t", dir="/tmp"))  # short: Ray's socket paths
    default = Path("/tmp/ray")  # where Ray puts its sessions when told nothing
    before = _sessions(default)
    env = {k: v for k, v in os.environ.items() if k not in ("RAY_TMPDIR",)}
    env.update(PYTHONPATH=str(ROOT), MPLBACKEND="Agg", CBH_PROGRESS="0", TMPDIR=str(temp),
               RAY_USAGE_STATS_ENABLED="0", RAY_ENABLE_UV_RUN_RUNTIME_ENV="0")
    try:
        out = subprocess.run(
            [sys.executable, "-m", "cbh_exu", "-m", "hydra/launcher=ray_local", "task=size",
             "eps=0.9,1.1", "sim.t_end=0.3", "beam.n_elements=8",
             f"hydra.sweep.dir={tmp_path / 'multi'}",
             "+hydra.launcher.ray.init._node_ip_address=127.0.0.1",
             "+hydra.launcher.ray.init.num_cpus=2"],
            capture_output=True, text=True, env=env, cwd=tmp_path, timeout=240)
        assert out.returncode == 0, out.stderr[-3000:]
        assert len(read_table(tmp_path / "multi" / "results.csv")) == 2
        assert list(temp.iterdir()) == []  # our folder for Ray: gone, with its session
        assert _sessions(default) <= before  # and none in Ray's default place
    finally:
        import shutil

        shutil.rmtree(temp, ignore_errors=True)
