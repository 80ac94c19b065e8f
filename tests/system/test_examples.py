"""examples/ run as a user runs them, and say what the package's whole-run API says."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from cbh_exu import HopperParams, simulate

ROOT = Path(__file__).resolve().parents[2]


def test_step_by_hand_goes_as_far_as_the_whole_run():
    """The hand-stepped hopper (Stepper, 0.01 s steps) reaches the foot x of one simulate() call
    of the same parameters (the stepper reproduces the continuous run)."""
    t_end = 0.5
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "step_by_hand.py"),
                          "--t-end", str(t_end)], capture_output=True, text=True, check=True,
                         timeout=600).stdout
    assert re.search(r"robot: \w+, \d+ coordinates, 2 contact points, mass 0\.\d+ kg", out)
    distance = float(re.search(r"forward distance after 0\.5 s: (\S+) m", out).group(1))
    traj = simulate(HopperParams().replace(sim={"t_end": t_end})).trajectory
    assert traj.t[-1] == pytest.approx(t_end)
    assert distance == pytest.approx(traj.q[-1, 0] - traj.q[0, 0], abs=2e-9)
    assert distance != 0.0
