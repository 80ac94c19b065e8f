"""task=sensitivity (Morris) and task=sobol through the CLI on short real runs: the design count
said before the work starts, the verdict, the index table. The machinery on analytic functions
and stubbed physics: tests/sim/test_sensitivity.py."""

from __future__ import annotations

import pytest


@pytest.mark.slow
def test_sensitivity_cli_morris_and_sobol(tmp_path):
    import subprocess
    import sys

    short = ["sim.t_end=0.3", "beam.n_elements=8", "workers=1"]
    for task, extra, n in (("sensitivity", "task.n_trajectories=2", 2 * 7),
                           ("sobol", "task.n_base=2", 2 * 8)):
        out = subprocess.run([sys.executable, "-m", "cbh_exu", f"task={task}", extra, *short,
                              f"hydra.run.dir={tmp_path / task}"], capture_output=True,
                             text=True, timeout=900, cwd=tmp_path)
        assert out.returncode == 0, out.stderr[-2000:]
        assert f"{n} simulations of" in out.stderr  # said before the work starts
        assert "speed:" in out.stdout and ("not resolved" in out.stdout
                                           or "most influential" in out.stdout)
        rows = (tmp_path / task / "sensitivity.csv").read_text().splitlines()
        assert len(rows) == 1 + 4 * 6
