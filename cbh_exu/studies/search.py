"""``task=search``: a full-dimensional optimization of the design with Optuna.

The report reduced a six-dimensional search to four one-parameter sweeps because one run took
minutes; here a run takes under a second, so a sampler can move every parameter at once. The box
(``task.params``, :mod:`cbh_exu.studies.space`) defaults to the six design parameters of
Table 4.1 in a factor-2 box around it (``conf/task/search.yaml``).

- **Samplers** (``task.sampler``): ``cmaes`` (CMA-ES through the ``cmaes`` package), ``tpe``
  (multivariate TPE with the constant liar for trials in flight), ``random``; ``task.seed``.
- **Objective**: the speed [m/s] (the study's metric ``speed [m/s]``), maximized over the
  feasible designs: each trial carries the Optuna constraint values of
  :mod:`cbh_exu.studies.constraints` (it ran and did not fall, the beam did not yield, the gait
  limits ``task.min_hop_height`` / ``task.max_slide_share``), which TPE uses and CMA-ES turns into
  a penalty rank (:mod:`cbh_exu.studies.study`); ``task.constraint_mode=filter`` tells infeasible
  trials as failed instead. A run without a speed (it failed or fell early) is a failed trial.
  ``task.robust=K`` scores the median speed over K initial rotor phases
  (:func:`cbh_exu.evaluate.evaluate`).
- **Start**: trial 0 is the composed design (``task.start``), the report's starting point.
- **Storage** (``task.storage``, :mod:`cbh_exu.studies.study`): by default ``study.journal``
  (Optuna's journal file) in the run folder; ``sqlite`` (``study.db`` there), a path (``*.db``:
  SQLite, else a journal file) or a database URL (``postgresql://...``, ``mysql://...``) that
  several machines reach. ``optuna-dashboard <run>/study.journal`` (``sqlite:///<run>/study.db``)
  inspects a study.
- **Resume and sharing**: ``task.n_trials`` is the size of the whole study. Running the command
  again with the same storage (``hydra.run.dir=<run folder>``, or a shared ``task.storage``)
  continues it, and only with the settings it was made with (:func:`study_identity`: the box,
  sampler, objective and every parameter group but the box's keys; anything else is refused in
  one line before a file is written): trials of a process that died are evaluated again once,
  Ctrl-C keeps every finished trial. Several processes (``-m task.worker=0,1,2`` through any
  Hydra launcher: joblib, Ray, Slurm) with one shared storage fill one study together; they may
  start on a fresh storage at the same moment.
- **Determinism**: one process asks trials in a fixed order and tells them in that order with
  ``task.window`` trials in flight, whatever the number of workers: the same config gives the same
  trials, serial or parallel. A resumed or shared study is not bit-identical to an uninterrupted
  one (the sampler's random state restarts).

Outputs in the run folder (each written atomically, :func:`cbh_exu.files.atomic_write`):
``trials.csv`` (a row per evaluated trial: parameters, speed, feasibility, the gait and stress
metrics, :mod:`cbh_exu.studies.trials`), ``config.yaml``, ``best_design.yaml`` and
``conf/design/best.yaml`` (the best feasible trial; ``python -m cbh_exu -cd <run>/conf
design=best``), ``search_summary.json`` (best trial, parameters at a bound of the box, settings)
and the plots of :mod:`cbh_exu.studies.search_plots`.

Why one module of ~430 lines: the ask/tell loop, its Ctrl-C and SIGTERM handling (trials in
flight are finished or voided) and the outputs read the same study and settings; the storage,
sampler, box, constraints and plots are already their own modules (see above).
"""

from __future__ import annotations

import json
import logging
import math
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from ..evaluate import Evaluation, evaluate, plain
from ..files import atomic_write
from ..params import HopperParams
from . import pool
from .constraints import (
    ConstraintError,
    Constraints,
    canonical_mode,
    constraint_values,
    violation_of,
)
from .space import SearchSpace, parse_space
from .study import SAMPLERS, Heartbeats, counted, open_study, owner, recover_stale, set_constraints
from .trials import BUDGET_VOID, FEASIBLE_ATTR, METRICS_ATTR, OWNER, trial_rows, write_trials

log = logging.getLogger(__name__)

#: keys a search task file may have (besides the ones of the constraints)
TASK_KEYS = ("name", "kind", "params", "sampler", "n_trials", "seed", "storage", "study_name",
             "window", "robust", "constraint_mode", "max_stress_ratio", "min_hop_height",
             "max_slide_share", "start", "worker", "plots")


class SearchError(ValueError):
    """A search setting is invalid (one line)."""


@dataclass(frozen=True)
class SearchSettings:
    """A validated ``task=search`` (see the module docstring for the keys)."""

    space: SearchSpace
    sampler: str = "cmaes"
    n_trials: int = 200
    seed: int = 0
    storage: str | None = None
    study_name: str = "search"
    window: int = 8  # trials in flight (asked, not yet told)
    robust: int | None = None  # K initial rotor phases, None = one start
    constraints: Constraints = field(default_factory=Constraints)
    constraint_mode: str = "constraints"
    start: bool = True  # trial 0 = the composed design
    worker: int = 0  # index of this process among several sharing one study
    plots: bool = True


def _int(key: str, v: Any, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise SearchError(f"task.{key} must be an integer >= {low} (got {v!r})")
    return v


def settings_from_task(task: Mapping[str, Any], base: HopperParams) -> SearchSettings:
    """Validate a search task's keys (a mapping as composed by Hydra); one-line errors."""
    unknown = sorted(set(task) - set(TASK_KEYS))
    if unknown:
        raise SearchError(f"task {task.get('name')!r}: unknown key(s) {', '.join(unknown)}"
                          f" (allowed: {', '.join(TASK_KEYS)})")
    sampler = task.get("sampler", "cmaes")
    if sampler not in SAMPLERS:
        raise SearchError(f"task.sampler must be one of {', '.join(SAMPLERS)} (got {sampler!r})")
    try:
        mode = canonical_mode(task.get("constraint_mode", "constraints"))
    except ConstraintError as exc:
        raise SearchError(str(exc)) from None
    robust = task.get("robust")
    if robust is not None:
        robust = _int("robust", robust, 1)
    storage = task.get("storage")
    if storage is not None and (not isinstance(storage, str) or not storage.strip()):
        raise SearchError(f"task.storage must be null, 'journal', a file path or a database URL"
                          f" (got {storage!r})")
    for key in ("start", "plots"):
        if not isinstance(task.get(key, True), bool):
            raise SearchError(f"task.{key} must be true or false (got {task.get(key)!r})")
    cons = Constraints(max_stress_ratio=task.get("max_stress_ratio", 1.0),
                       min_hop_height=task.get("min_hop_height"),
                       max_slide_share=task.get("max_slide_share"))
    space = parse_space(task.get("params"), base)
    if math.isnan(base.design.sigma_y) and "design.yield_strength" not in space.names:
        raise SearchError("design.yield_strength [Pa] is needed for the stress limit of a custom"
                          " material (design.material is not aluminium or steel)")
    return SearchSettings(
        space=space, sampler=sampler, n_trials=_int("n_trials", task.get("n_trials", 200), 1),
        seed=_int("seed", task.get("seed", 0), 0), storage=storage,
        study_name=str(task.get("study_name") or "search"),
        window=_int("window", task.get("window", 8), 1), robust=robust, constraints=cons,
        constraint_mode=mode, start=task.get("start", True),
        worker=_int("worker", task.get("worker", 0), 0), plots=task.get("plots", True))


# ------------------------------------------------------------------------------------------------
# the search


#: rounds of asking after the budget seemed used, for trials another process left to the study
REFILLS = 10
#: what the value of a trial is (a study made with another objective is refused)
OBJECTIVE = "speed [m/s]; Optuna constraints (studies/constraints.py)"


def study_identity(s: SearchSettings, base: HopperParams) -> dict[str, Any]:
    """What a resumed study must share with this search, else its trials mean something else:
    the box, sampler, objective, constraints and ``task.robust``, and every parameter of the
    base design's groups but the ones the box moves (sim, beam, contact, foot, head, the rest
    of the design, and any group the parameters have), as a sweep store's config does
    (:func:`cbh_exu.studies.sweep_points.study_config`). Not ``n_trials``, ``window``,
    ``worker``, ``seed`` or ``plots`` (a resume may add trials or run them elsewhere)."""
    model = base.to_dict()
    for path in s.space.names:
        group, key = path.split(".", 1)
        model.get(group, {}).pop(key, None)
    return {"objective": OBJECTIVE, "space": s.space.describe(), "sampler": s.sampler,
            "robust": s.robust, "constraints": s.constraints.as_dict(),
            "constraint_mode": s.constraint_mode, "model": model}


@dataclass
class SearchResult:
    settings: SearchSettings
    outdir: Path
    rows: list[dict[str, Any]]  # trials.csv
    best: dict[str, Any] | None  # the best feasible row
    best_params: HopperParams | None
    at_bounds: dict[str, str]
    computed: int = 0  # trials evaluated by this call
    interrupted: int = 0  # the signal that interrupted it (SIGINT 2, SIGTERM 15), 0 = none
    wall_time: float = 0.0
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def failed(self) -> int:
        """Trials whose run failed (``success`` -1: a solver failure, a design that cannot be
        built, an exception), as opposed to infeasible runs that ran."""
        return sum(1 for r in self.rows if r.get("success") == -1)

    @property
    def all_failed(self) -> bool:
        """Every trial of the study failed to run (nothing was learnt: exit non-zero)."""
        return bool(self.rows) and self.failed == len(self.rows)


def _metrics_attr(m: Mapping[str, Any], viol: float) -> dict[str, Any]:
    out = {k: plain(v) for k, v in m.items()}
    out["violation"] = viol
    out["feasible"] = viol == 0.0
    return out


def _progress(total: int, initial: int, enabled: bool, desc: str) -> Any:
    return pool.progress_bar(total=total, initial=initial, desc=desc, unit="trial",
                             disable=not enabled, dynamic_ncols=True)


def run_search(base: HopperParams, s: SearchSettings, outdir: str | Path, *,
               workers: int | None = None, progress: bool = True,
               config_text: str | None = None,
               evaluate_fn: Callable[[HopperParams], Evaluation] | None = None,
               write_outputs: bool = True) -> SearchResult:
    """Run (or continue) the study of ``s`` from the design ``base`` into ``outdir``.

    The study is opened (and a study made with other settings refused) before any file is
    written; ``config_text`` then becomes ``config.yaml``. Trials are asked lazily, at most
    ``task.window`` in flight, evaluated on the one pool (:func:`cbh_exu.studies.pool.map`,
    ordered) and told in ask order; ``evaluate_fn`` replaces :func:`cbh_exu.evaluate.evaluate`
    (with ``task.robust``). After Ctrl-C, SIGTERM or SIGHUP the running trials finish and are
    told; every trial asked but not told is voided and queued again
    (:attr:`SearchResult.interrupted` holds the signal).
    """
    import optuna
    from optuna.trial import TrialState

    t_start = time.perf_counter()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    study = open_study(s.storage, s.study_name, study_identity(s, base), outdir, s.sampler,
                       s.seed, s.worker, {"base_design": base.to_dict()["design"]},
                       s.constraint_mode, s.constraints.names())
    if config_text is not None:
        atomic_write(outdir / "config.yaml", config_text)
    n_stale = recover_stale(study)
    if n_stale:
        log.info("%d trial(s) of a process that died: failed, queued again once", n_stale)
    # only worker 0 queues the start design: processes that open a new shared study at the same
    # moment would otherwise both see no trial and queue it twice
    if s.start and s.worker == 0 and not study.get_trials(deepcopy=False):
        start = {d.path: d.clip(v) for d, v in zip(s.space.dims, s.space.values_of(base).values(),
                                                   strict=True)}
        study.enqueue_trial(start, user_attrs={"start": True})
    fn = evaluate_fn or partial(evaluate, robust=s.robust)
    who = owner()
    done0 = counted(study)
    bar = _progress(s.n_trials, min(done0, s.n_trials), progress, f"search {s.sampler}")
    asked: dict[int, Any] = {}  # pool index -> trial, asked and not yet told
    used = [done0]  # the budget as this process knows it
    told = [0]
    n_asked = [0]  # the pool's index of the next trial
    beats = Heartbeats(study)

    def ask() -> Any:
        with warnings.catch_warnings():  # heartbeats are recorded here, not by study.optimize
            warnings.filterwarnings("ignore", message="Heartbeat of storage")
            return study.ask()

    def asks() -> Iterator[HopperParams]:
        """Ask trials until the budget is used (the pool takes one when there is room)."""
        while used[0] < s.n_trials:
            trial = ask()
            used[0] += 1
            # numbers are dense and shared by every process: a number below the budget is in
            # it; above, count (voided trials do not count), another process may have filled it
            if trial.number >= s.n_trials and counted(study, below=trial.number) >= s.n_trials:
                trial.set_user_attr(BUDGET_VOID, "over budget")
                study.tell(trial, state=TrialState.FAIL)
                return
            # the owner first, the parameters after: a process killed in between leaves a
            # trial without an owner for one storage record only (module study: orphans)
            try:
                trial.set_user_attr(OWNER, who)
                beats.add(trial._trial_id)
                for d in s.space.dims:  # as study.ask(dists) would, in the box's order
                    trial.suggest_float(d.path, d.low, d.high, log=d.log)
            except optuna.exceptions.UpdateFinishedTrialError:
                # another process took it for an orphan (a write of ours waited a minute for
                # the storage): it is retried there; not ours, not counted here
                used[0] -= 1
                continue
            asked[n_asked[0]] = trial
            n_asked[0] += 1
            yield s.space.apply(base, trial.params)

    def tell(i: int, _p: HopperParams, ev: Evaluation | pool.Lost) -> None:
        trial = asked.pop(i)
        if isinstance(ev, pool.Lost):  # its worker died twice: void it, queue it again
            _void(study, trial, f"lost: {ev.reason}")
        else:
            _tell(study, s, trial, ev.metrics)
            told[0] += 1
        beats.discard(trial._trial_id)
        bar.update(1)

    interrupted = 0
    try:
        with beats:
            for _ in range(REFILLS):
                if used[0] >= s.n_trials:
                    break
                pool.map(fn, asks(), workers=workers, ordered=True, window=s.window,
                         on_result=tell)
                # a process sharing the study may have died or been interrupted meanwhile:
                # its trials are queued again and no longer count; take them
                recover_stale(study)
                used[0] = counted(study)
    except pool.Interrupted as exc:
        interrupted = exc.signum
        for trial in asked.values():  # asked, never told: void them, queue them again
            _void(study, trial, "interrupted")
        log.warning("interrupted: %d trial(s) in flight voided and queued again", len(asked))
    finally:
        bar.close()
    res = collect(study, s, base, outdir)
    res.computed, res.interrupted = told[0], interrupted
    res.wall_time = time.perf_counter() - t_start
    if write_outputs:
        write_search_outputs(res, study)
    return res


def _void(study: Any, trial: Any, why: str) -> None:
    """A trial that does not count (interrupted, lost): failed, marked void, queued again."""
    import optuna
    from optuna.trial import TrialState

    try:
        trial.set_user_attr(BUDGET_VOID, why)
    except optuna.exceptions.UpdateFinishedTrialError:
        return  # told just before the interruption: a finished trial
    study.tell(trial, state=TrialState.FAIL)
    study.enqueue_trial(trial.params, user_attrs={"retry_of": trial.number})


def _tell(study: Any, s: SearchSettings, trial: Any, m: Mapping[str, Any]) -> None:
    """Store the metrics and the Optuna constraints on the trial and tell its speed (FAIL for
    a run without a speed, and for an infeasible one in filter mode)."""
    from optuna.trial import TrialState

    values = constraint_values(m, s.constraints)
    viol = violation_of(values)
    trial.set_user_attr(METRICS_ATTR, _metrics_attr(m, viol))
    trial.set_user_attr(FEASIBLE_ATTR, viol == 0.0)
    set_constraints(trial, values)
    speed = float(m.get("speed", math.nan))
    if not math.isfinite(speed) or (viol > 0.0 and s.constraint_mode == "filter"):
        study.tell(trial, state=TrialState.FAIL)
    else:
        study.tell(trial, speed)


def collect(study: Any, s: SearchSettings, base: HopperParams, outdir: Path) -> SearchResult:
    """The study's evaluated trials as rows, the best feasible one and its bound flags."""
    rows = trial_rows(study, s.space)
    ok = [r for r in rows if r.get("feasible") and isinstance(r.get("value"), float)
          and math.isfinite(r["value"])]
    best = max(ok, key=lambda r: (r["value"], -r["number"])) if ok else None
    best_params = at_bounds = None
    if best is not None:
        values = {k: best[k] for k in s.space.names}
        best_params = s.space.apply(base, values)
        at_bounds = s.space.at_bounds(values)
    return SearchResult(s, outdir, rows, best, best_params, at_bounds or {})


def write_search_outputs(res: SearchResult, study: Any) -> None:
    """trials.csv, best_design.yaml (+ conf/design/best.yaml), search_summary.json, plots."""
    from .sweep import write_best

    s, out = res.settings, res.outdir
    res.files["trials"] = write_trials(res.rows, s.space, out / "trials.csv")
    b = res.best
    if res.best_params is not None and b is not None:
        bounds = ", ".join(f"{k} ({v})" for k, v in res.at_bounds.items())
        header = (f"best feasible trial {b['number']} of task=search ({s.sampler}):"
                  f" speed {b['speed']:.6g} m/s, gait {b.get('gait')}"
                  + (f"; at the box's bound: {bounds}" if bounds else ""))
        res.files.update(write_best(res.best_params, out, header))
    summary = {
        "sampler": s.sampler, "seed": s.seed, "n_trials": s.n_trials, "robust": s.robust,
        "constraints": s.constraints.as_dict(), "constraint_mode": s.constraint_mode,
        "space": s.space.describe(), "trials": len(res.rows),
        "feasible": sum(1 for r in res.rows if r.get("feasible")), "failed": res.failed,
        "computed": res.computed, "interrupted": res.interrupted, "wall_time": res.wall_time,
        "best": {k: plain(v) for k, v in b.items()} if b else None,
        "at_bounds": res.at_bounds,
    }
    path = atomic_write(out / "search_summary.json", json.dumps(summary, indent=2, default=str))
    res.files["summary"] = path
    if s.plots and res.rows:
        from .search_plots import plot_search

        res.files.update(plot_search(res, study))


def summary_line(res: SearchResult) -> str:
    """One line for the terminal: trials, failures, best speed, its gait and stress, bound flags;
    for a study whose every trial failed, that and the first reason."""
    s, b = res.settings, res.best
    n_feas = sum(1 for r in res.rows if r.get("feasible"))
    who = f", worker {s.worker}" if s.worker else ""
    if res.all_failed:
        reason = next((str(r.get("reason")) for r in res.rows if r.get("reason")), "no reason")
        return (f"search ({s.sampler}, seed {s.seed}{who}) FAILED: every one of its"
                f" {len(res.rows)} trials failed to run (first reason: {reason}); trials in"
                f" {res.outdir / 'trials.csv'}")
    failed = f", {res.failed} failed to run" if res.failed else ""
    head = (f"search ({s.sampler}, seed {s.seed}{who}): {len(res.rows)} trials ({res.computed}"
            f" computed, {len(res.rows) - n_feas} infeasible{failed}) in {res.wall_time:.1f} s")
    if b is None:
        return f"{head}; no feasible design; trials in {res.outdir / 'trials.csv'}"
    gait = (f"gait {b.get('gait')}, lift {1e3 * float(b.get('lift_height_median', math.nan)):.1f}"
            f" mm, slide {100 * float(b.get('slide_share', math.nan)):.0f} %, stress"
            f" {float(b.get('max_bending_stress', math.nan)) / 1e6:.0f} MPa"
            f" ({float(b.get('stress_ratio', math.nan)):.2f} of yield)")
    bounds = ("; AT THE BOX'S BOUND: " + ", ".join(f"{k} ({v})" for k, v in res.at_bounds.items())
              if res.at_bounds else "")
    return (f"{head}; best speed {b['speed']:.4g} m/s (trial {b['number']}; {gait}){bounds};"
            f" results in {res.outdir}")
