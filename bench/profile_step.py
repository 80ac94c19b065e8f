"""Where the microseconds of one time step go: Exudyn's solver timers per variant.

For variants of ``bench_speed.py`` (same names), one 10 s Table 4.1 hop at ω = 20 rad/s with
Exudyn's solver timers on (``show.computationTime``; they cost a few % themselves), printed per
accepted step [µs]: residual parts (ODE2 right-hand side incl. loads, algebraic equations,
reaction forces Cᵀλ), the Newton increment (back substitution), Jacobians and their
factorizations, the Python user functions (contact law and the once-per-step hooks), and the
counts that multiply them (Newton iterations and Jacobians per step).

    PYTHONPATH=. python bench/profile_step.py [--variants fast fast_symbolic ancf16_fast]

Measured table and its reading: bench/RESULTS.md, section "Where the microseconds of a step go".
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import exudyn as exu

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_speed import VARIANTS, params  # noqa: E402

from cbh_exu.simulation import Simulation, solver_settings  # noqa: E402

PARTS = (("ODE2RHS", "ODE2RHS"), ("AERHS", "AERHS"), ("Cᵀλ", "reactionForces"),
         ("incr.", "newtonIncrement"), ("M", "massMatrix"), ("jacODE2", "jacobianODE2"),
         ("jacAE", "jacobianAE"), ("fact.", "factorization"), ("user", "python"))


def profile(name: str) -> dict[str, float]:
    """Timers [µs per step] and counts of one 10 s run of variant ``name``."""
    p = params(20.0, VARIANTS[name][0])
    sim = Simulation(p)
    ss = solver_settings(p, sim.n_steps, sim.robot)
    ss.show.computationTime = True
    ss.timeIntegration.verboseMode = 0
    solver = exu.MainSolverImplicitSecondOrder()
    solver.SolveSystem(sim.robot.mbs, ss)
    steps = max(1, sim.steps)
    t = solver.timer
    row = {label: 1e6 * getattr(t, attr) / steps for label, attr in PARTS}
    row["other"] = 1e6 * t.total / steps - sum(row.values())
    row.update(total=1e6 * t.total / steps, steps=steps,
               it=solver.it.newtonStepsCount / steps, jac=solver.it.newtonJacobiCount / steps)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="*",
                    default=["plain", "bodies", "fast", "fast_symbolic", "ancf16_fast"])
    a = ap.parse_args(argv)
    labels = [label for label, _ in PARTS] + ["other"]
    print(f"{'variant':<14} {'steps':>6} {'it/st':>6} {'jac/st':>6} {'total':>6} "
          + " ".join(f"{label:>7}" for label in labels) + "   [µs per step]")
    for name in a.variants:
        r = profile(name)
        print(f"{name:<14} {r['steps']:>6} {r['it']:6.2f} {r['jac']:6.2f} {r['total']:6.0f} "
              + " ".join(f"{r[label]:7.0f}" for label in labels), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
