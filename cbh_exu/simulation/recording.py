"""What a simulation records: the trajectory, its recorder, a run's :class:`Result`, the run-size
limit checked before a run, and :data:`SIGNALS` (the recorded and streamed quantities)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..params import HopperParams
    from ..robots.protocol import HopperModel

#: signal name → (unit, meaning): the one table of the recorded and streamed quantities; the
#: trajectory files (:data:`cbh_exu.app.outputs.UNITS`) and the FMU's outputs
#: (:data:`cbh_exu.fmu.build.OUTPUT_UNITS`) read it. Frames: x forward, z up, y lateral to
#: the left; angles CCW. The lateral signals exist for the spatial robot (robot.kind=spatial).
SIGNALS: dict[str, tuple[str, str]] = {
    "t": ("s", "time"),
    "foot_x": ("m", "forward position x of the foot's middle"),
    "foot_z": ("m", "height z of the foot's middle (underside of the plate)"),
    "foot_pitch": ("rad", "pitch angle of the foot, + = counter-clockwise"),
    "head_x": ("m", "forward position x of the head (centre of the top element)"),
    "head_z": ("m", "height z of the head"),
    "rotor_angle": ("rad", "rotor angle relative to the head, in the commanded sense"),
    "rotor_speed": ("rad/s", "rotor speed relative to the head, in the commanded sense"),
    "rotor_speed_cmd": ("rad/s", "commanded rotor speed"),
    "forward_speed": ("m/s", "forward speed: foot velocity vx"),
    "foot_y": ("m", "lateral position y of the foot's middle, + = to the left (spatial robot)"),
    "foot_yaw": ("rad", "heading (yaw) of the foot, + = counter-clockwise seen from above"
                        " (spatial robot)"),
    "foot_roll": ("rad", "roll of the foot about the forward axis, + = left side up (spatial"
                         " robot)"),
    "contact_fz": ("N", "normal contact force"),
    "contact_fx": ("N", "tangential contact force (+ = forward)"),
    "contact_state": ("", "contact state: 0 air, 1 stick, 2 slide"),
}

#: [B] largest trajectory a run may record (t, q, qt and the contact data of every sample in
#: memory; the files of ``task=simulate`` are about as large). 200 MB is ~220 s of the default
#: rigid chain at 1 ms (906 B per sample), 22x the report's 10 s run; beyond it
#: :func:`run_size_problems` refuses the run and names the ``sim.record_every`` that fits.
MAX_RECORD_BYTES = 200e6

@dataclass
class Trajectory:
    """Samples of the state at step ends: t (T,), q and qt (T, n), contact data (T, points)."""

    t: np.ndarray
    q: np.ndarray
    qt: np.ndarray
    contact_fx: np.ndarray  # tangential force per contact point [N]
    contact_fz: np.ndarray  # normal force per contact point [N]
    contact_state: np.ndarray  # 0 air, 1 stick, 2 slide


@dataclass
class Result:
    """Outcome of one simulation: its trajectory and robot, or why it failed (its metrics:
    :func:`cbh_exu.analysis.metrics.compute_metrics`)."""

    params: HopperParams
    ok: bool  # False when the solver failed or the state became non-finite
    reason: str  # empty when ok
    trajectory: Trajectory | None
    robot: HopperModel | None  # a robot of robots.build_robot
    wall_time: float  # [s]
    newton_iterations: int = 0
    steps: int = 0


class Recorder:
    """Samples of a run in preallocated arrays (capacity doubled when full)."""

    def __init__(self, capacity: int, n_coords: int, n_points: int):
        self._cap = max(1, capacity)
        self._t = np.zeros(self._cap)
        self._q = np.zeros((self._cap, n_coords))
        self._qt = np.zeros((self._cap, n_coords))
        self._fx = np.zeros((self._cap, n_points))
        self._fz = np.zeros((self._cap, n_points))
        self._state = np.zeros((self._cap, n_points), dtype=np.int8)
        self._k = 0

    def __len__(self) -> int:
        return self._k

    def _grow(self) -> None:
        self._cap *= 2
        for name in ("_t", "_q", "_qt", "_fx", "_fz", "_state"):
            old = getattr(self, name)
            new = np.zeros((self._cap,) + old.shape[1:], dtype=old.dtype)
            new[: len(old)] = old
            setattr(self, name, new)

    def store(self, t: float, q: np.ndarray, qt: np.ndarray,
              forces: list[tuple[float, float, int]]) -> None:
        """One sample: time [s], q, qt and (F_x [N], F_z [N], state code) of every point."""
        k = self._k
        if k >= self._cap:
            self._grow()
        self._t[k] = t
        self._q[k] = q
        self._qt[k] = qt
        for j, (fx, fz, code) in enumerate(forces):
            self._fx[k, j] = fx
            self._fz[k, j] = fz
            self._state[k, j] = code
        self._k = k + 1

    def trajectory(self) -> Trajectory:
        """The samples so far (copies)."""
        k = self._k
        return Trajectory(self._t[:k].copy(), self._q[:k].copy(), self._qt[:k].copy(),
                          self._fx[:k].copy(), self._fz[:k].copy(), self._state[:k].copy())


def record_bytes_per_sample(n_coords: int, n_points: int) -> int:
    """[B] one recorded sample: t, q and qt (float64), contact fx, fz (float64), state (int8)."""
    return 8 * (1 + 2 * n_coords + 2 * n_points) + n_points


def run_size_problems(p: HopperParams, n_coords: int, n_points: int) -> list[str]:
    """The recorded trajectory of a run with ``n_coords`` coordinates and ``n_points`` contact
    points, estimated before it starts: [] or one sentence when above :data:`MAX_RECORD_BYTES`.

    Steps = t_end/dt, samples = steps/record_every + 1 (t = 0), bytes per sample from
    :func:`record_bytes_per_sample`.
    """
    s = p.sim
    steps = max(1, int(round(s.t_end / s.dt)))
    per = record_bytes_per_sample(n_coords, n_points)
    samples = steps // s.record_every + 1
    size = samples * per
    if size <= MAX_RECORD_BYTES:
        return []
    every = math.ceil(steps / (MAX_RECORD_BYTES / per - 1))
    return [f"the run would record {_bytes(size)} of trajectory ({samples} samples of"
            f" {per} B: sim.t_end / (sim.dt * sim.record_every) = {s.t_end:g} s /"
            f" ({s.dt:g} s * {s.record_every})), more than {MAX_RECORD_BYTES / 1e6:.0f} MB;"
            f" set sim.record_every={every} (or larger), or a shorter sim.t_end or larger"
            " sim.dt"]


def _bytes(n: float) -> str:
    return f"{n / 1e9:.3g} GB" if n >= 1e9 else f"{n / 1e6:.3g} MB"
