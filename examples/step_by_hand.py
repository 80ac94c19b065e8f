"""Build one hopper and step it by hand with the public API, printing how far it went.

    python examples/step_by_hand.py                    # the Table 4.1 design, 2 s
    python examples/step_by_hand.py --t-end 1 --kind hencky_chain --omega 20

What it shows, in order: typed parameters (:class:`cbh_exu.HopperParams`, validated once), the
robot a beam model and formulation assemble (:func:`cbh_exu.robots.build_robot`, offering
:class:`cbh_exu.robots.HopperModel`), and a :class:`cbh_exu.simulation.stepper.Stepper` advancing
it one communication step at a time (what the FMU does), reading the foot's x [m] after every step
and changing the commanded rotor speed ω_des [rad/s] half-way. A whole run in one call is
:func:`cbh_exu.simulate` instead.
"""

from __future__ import annotations

import argparse

from cbh_exu import HopperParams
from cbh_exu.robots import HopperModel, build_robot
from cbh_exu.simulation.stepper import Stepper


def step_by_hand(p: HopperParams, h: float, omega_late: float | None = None) -> float:
    """Step ``p`` to ``sim.t_end`` [s] in communication steps of ``h`` [s] (a multiple of
    ``sim.dt``); ω_des becomes ``omega_late`` [rad/s] at half time. Returns the foot's forward
    distance x(t_end) − x(0) [m]."""
    stepper = Stepper(p).initialize()
    try:
        x0 = stepper.outputs()["foot_x"]
        n = round(p.sim.t_end / h)
        for k in range(n):
            if omega_late is not None and k == n // 2:
                stepper.set_omega_command(omega_late)
            if not stepper.do_step(k * h, h):
                raise RuntimeError(f"step {k} failed: {stepper.failure}")
        return stepper.outputs()["foot_x"] - x0
    finally:
        stepper.close()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=2.0, help="simulated time [s]")
    ap.add_argument("--h", type=float, default=0.01, help="communication step [s]")
    ap.add_argument("--kind", default="rigid_chain", help="beam.kind")
    ap.add_argument("--formulation", default=None, help="beam.formulation (tree, bodies)")
    ap.add_argument("--omega", type=float, default=None, help="ω_des [rad/s] from half time")
    a = ap.parse_args(argv)
    beam = {"kind": a.kind} | ({"formulation": a.formulation} if a.formulation else {})
    p = HopperParams().replace(sim={"t_end": a.t_end}, beam=beam)
    robot: HopperModel = build_robot(p)  # the same robot the Stepper builds inside
    print(f"robot: {type(robot).__name__}, {robot.n} coordinates, "
          f"{len(robot.points)} contact points, mass {robot.total_mass():.4f} kg")
    distance = step_by_hand(p, a.h, a.omega)
    print(f"forward distance after {a.t_end:g} s: {distance:.9f} m")


if __name__ == "__main__":
    main()
