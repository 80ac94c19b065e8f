"""Rigid chain versus flexible beam: one design with every beam model (``task=fidelity``).

For the design of the run's parameters, every model of the list — the report's rigid chain at
several N, the Hencky chain at several N, ANCF at several N — is analysed as a structure
(:mod:`cbh_exu.structure`: linear stiffness of the head centre with the foot clamped, the first
eigenfrequencies of the clamped robot with head and locked rotor) and simulated
(:func:`cbh_exu.simulation.simulate`: forward speed, hop height, success, wall time).

``compare(params, ...)`` returns one dict per model (the rows of ``fidelity.csv``);
``run_from_config(cfg, params, outdir)`` is the CLI entry (``python -m cbh_exu task=fidelity``,
keys in ``conf/task/fidelity.yaml``) and writes ``fidelity.csv`` and ``fidelity_*.png``.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .params import HopperParams

MODELS = ("rigid_chain", "hencky_chain", "ancf")
FIELDS = ("model", "n_elements", "k_xx", "k_zz", "k_xz", "f1_hz", "f2_hz", "f3_hz",
          "omega_over_f1", "speed", "hop_height_mean", "hop_frequency", "success", "ok", "reason",
          "wall_time", "structure_time")


def _nan_row(model: str, n: int) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(FIELDS, math.nan)
    row.update(model=model, n_elements=n, success=False, ok=False, reason="")
    return row


def evaluate(p: HopperParams, *, simulate_run: bool = True, n_modes: int = 3) -> dict[str, Any]:
    """Structure figures and (optionally) the simulation metrics of one beam model."""
    from . import structure
    from .simulation import simulate

    row = _nan_row(p.beam.kind, p.beam.n_elements)
    t0 = time.perf_counter()
    try:
        k = structure.stiffness_matrix(p, at="head", head=True)
        row.update(k_xx=float(k[0, 0]), k_zz=float(k[1, 1]), k_xz=float(k[0, 1]))
        f = structure.modes(p, n_modes, head=True).frequencies_hz
        for i in range(min(3, len(f))):
            row[f"f{i + 1}_hz"] = float(f[i])
        row["omega_over_f1"] = p.design.omega / (2 * math.pi * f[0])
    except Exception as exc:  # noqa: BLE001 -- reported in the row
        row["reason"] = f"structure: {exc}"
    row["structure_time"] = time.perf_counter() - t0
    if simulate_run:
        res = simulate(p)
        m = res.metrics
        row.update(speed=m.get("speed", math.nan), hop_height_mean=m.get("hop_height_mean",
                                                                        math.nan),
                   hop_frequency=m.get("hop_frequency", math.nan),
                   success=bool(m.get("success", False)), ok=bool(res.ok),
                   reason=res.reason or row["reason"], wall_time=float(res.wall_time))
    return row


def model_list(rigid_n: Sequence[int] = (8, 16, 32), hencky_n: Sequence[int] = (8, 16, 32),
               ancf_n: Sequence[int] = (4, 8, 16)) -> list[tuple[str, int]]:
    return ([("rigid_chain", int(n)) for n in rigid_n]
            + [("hencky_chain", int(n)) for n in hencky_n]
            + [("ancf", int(n)) for n in ancf_n])


def compare(params: HopperParams, rigid_n: Sequence[int] = (8, 16, 32),
            hencky_n: Sequence[int] = (8, 16, 32), ancf_n: Sequence[int] = (4, 8, 16), *,
            t_end: float | None = None, simulate_runs: bool = True,
            progress: bool = False) -> list[dict[str, Any]]:
    """One row per (model, N) for the design of ``params`` (see :data:`FIELDS`)."""
    rows = []
    for kind, n in model_list(rigid_n, hencky_n, ancf_n):
        groups: dict[str, dict[str, Any]] = {"beam": {"kind": kind, "n_elements": n}}
        if t_end is not None:
            groups["sim"] = {"t_end": float(t_end)}
        p = params.replace(**groups)
        row = evaluate(p, simulate_run=simulate_runs)
        if progress:
            print(f"{kind:13s} N={n:3d}  f1={row['f1_hz']:.3f} Hz  k_zz={row['k_zz']:.2f} N/m"
                  f"  speed={row['speed']:.4f} m/s  wall={row['wall_time']:.2f} s", flush=True)
        rows.append(row)
    return rows


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(FIELDS))
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k) for k in FIELDS})


PLOTS = (("k_zz", "static stiffness k_zz of the head [N/m]", "stiffness"),
         ("f1_hz", "first eigenfrequency [Hz]", "frequencies"),
         ("speed", "forward speed [m/s]", "speed"),
         ("hop_height_mean", "mean hop height [m]", "hop_height"),
         ("success", "success [-]", "success"),
         ("wall_time", "wall time of the run [s]", "wall_time"))


def plot(rows: list[dict[str, Any]], outdir: Path) -> list[Path]:
    """One PNG per figure: the value against N for each model (log N axis)."""
    from .outputs import figure

    out = []
    for key, label, name in PLOTS:
        fig = figure(figsize=(5.5, 3.6))
        ax = fig.subplots()
        for model in MODELS:
            sel = [r for r in rows if r["model"] == model]
            if not sel:
                continue
            n = [r["n_elements"] for r in sel]
            if key == "f1_hz":
                for j, mk in ((1, "o-"), (2, "s--"), (3, "^:")):
                    ax.plot(n, [float(r[f"f{j}_hz"]) for r in sel], mk, label=f"{model} f{j}")
            else:
                ax.plot(n, [float(r[key]) for r in sel], "o-", label=model)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("number of elements N")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = Path(outdir) / f"fidelity_{name}.png"
        fig.savefig(path, dpi=110)
        out.append(path)
    return out


def run_from_config(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """CLI entry: ``cfg.task`` has ``rigid_n``, ``hencky_n``, ``ancf_n``, optional ``t_end``
    (null = ``sim.t_end``) and ``simulate`` (false: structure figures only). Returns 0."""
    task = cfg.task if hasattr(cfg, "task") else cfg["task"]

    def get(key: str, default: Any) -> Any:
        try:
            v = task.get(key, default)
        except AttributeError:
            v = getattr(task, key, default)
        return default if v is None else v

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    t_end = get("t_end", None)
    rows = compare(params, list(get("rigid_n", [8, 16, 32])), list(get("hencky_n", [8, 16, 32])),
                   list(get("ancf_n", [4, 8, 16])), t_end=t_end,
                   simulate_runs=bool(get("simulate", True)), progress=True)
    write_csv(rows, outdir / "fidelity.csv")
    plot(rows, outdir)
    print(f"fidelity: {len(rows)} models -> {outdir / 'fidelity.csv'}")
    return 0


def table(rows: list[dict[str, Any]]) -> str:
    """A plain-text table of the main columns (for notebooks and logs)."""
    head = f"{'model':13s} {'N':>3s} {'k_zz':>8s} {'f1':>7s} {'f2':>7s} {'speed':>8s} " \
           f"{'hop':>7s} {'ok':>3s} {'wall':>6s}"
    lines = [head]
    for r in rows:
        lines.append(f"{r['model']:13s} {r['n_elements']:3d} {r['k_zz']:8.2f} {r['f1_hz']:7.3f} "
                     f"{r['f2_hz']:7.2f} {r['speed']:8.4f} {r['hop_height_mean']:7.4f} "
                     f"{'y' if r['success'] else 'n':>3s} {r['wall_time']:6.2f}")
    return "\n".join(lines)


__all__ = ["FIELDS", "compare", "evaluate", "plot", "run_from_config", "table", "write_csv"]
