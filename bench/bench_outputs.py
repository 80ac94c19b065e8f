"""Time the files of a ``task=simulate`` run: trajectory files, summary.png, animation.gif.

Usage: ``PYTHONPATH=. python bench/bench_outputs.py [--t-end 10] [--progress]``. One Table 4.1
run (ω = 20 rad/s) is simulated, then each output is written once into a temporary folder and
timed (wall clock; the machine's load shows in these numbers). ``--progress`` also shows the
bars a user sees (the GIF's frames; the run's own bar appears once a run takes > 3 s).
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

from cbh_exu import HopperParams, simulate
from cbh_exu.app.outputs import animate, plot_summary, write_trajectory


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args()
    p = HopperParams().replace(design={"omega": 20.0}, sim={"t_end": args.t_end})
    t0 = time.perf_counter()
    res = simulate(p, progress=args.progress)
    print(f"simulate {args.t_end:g} s: {time.perf_counter() - t0:.2f} s ({platform.node()})")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for name, fn in (
                ("trajectory.npz/.csv", lambda: write_trajectory(res, out / "t.npz",
                                                                 out / "t.csv")),
                ("summary.png", lambda: plot_summary(res, out / "summary.png")),
                ("animation.gif", lambda: animate(res, out / "a.gif", progress=args.progress))):
            t0 = time.perf_counter()
            fn()
            wall = time.perf_counter() - t0
            size = sum(f.stat().st_size for f in out.iterdir()) / 1e6
            print(f"{name:<20s} {wall:6.2f} s   (folder now {size:.1f} MB)")


if __name__ == "__main__":
    main()
