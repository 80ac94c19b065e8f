"""Each task kind's adapter: a composed config → the study's typed settings → its result.

A runner is ``f(cfg: DictConfig, params: HopperParams, outdir: Path) -> exit code``
(:data:`cbh_exu.app.tasks.TASKS` names them). It reads ``cfg.task`` and the top-level keys
(``eps``, ``n``, ``workers``, ``robust``, ``continuation``), refuses a bad value in one line
(a ``ValueError``: the CLI prints ``error: ...`` and exits 2) before any work starts, calls the
study with plain values (the studies never see Hydra or OmegaConf), and says the result on the
console (:func:`cbh_exu.app.console.say`).

**Input checks before anything is written**: a runner's refusals are its ``check(cfg, params,
outdir)`` (:func:`checked_by`), which the CLI calls before Hydra makes the run folder
(:func:`cbh_exu.app.cli.check_job`) and the runner calls again itself; it writes nothing and
also refuses a study of more than :data:`cbh_exu.checks.MAX_RUNS` simulations
(``CBH_ALLOW_LARGE=1`` lifts it) and, for the kinds with a results store, a folder of another
config or one that cannot be written (:func:`cbh_exu.studies.store.check_folder`).

**Exit codes**: 0 done; 1 a single run failed, or every run of a study failed (its summary says
so instead of a figure computed from failed runs); :data:`INCOMPLETE` some points were lost with
their workers (the summary says how many; for a resumable task the CLI prints the command that
computes them, for the others the same command runs the study again); 128 + the signal after
Ctrl-C/SIGTERM/SIGHUP (the finished results are kept; the CLI prints the command that resumes).
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ..checks import runs_problem
from ..params import HopperParams
from .config import to_plain
from .console import say

log = logging.getLogger(__name__)

#: exit status of a study that finished with points missing (lost with their workers)
INCOMPLETE = 3
#: exit status of a single run that failed, or of a study none of whose runs ran
FAILED = 1
#: how the studies mark a row whose worker died twice (``reason`` = "lost: ...")
LOST_PREFIX = "lost:"

Check = Callable[[Any, HopperParams, Path], Any]


def checked_by(check: Check) -> Callable[[Callable[..., int]], Callable[..., int]]:
    """Give a runner its input check (module docstring): ``runner.check = check``."""
    def mark(runner: Callable[..., int]) -> Callable[..., int]:
        runner.check = check  # type: ignore[attr-defined]
        return runner
    return mark


class StudyConfigError(ValueError):
    """A study task's config is invalid (one line)."""


# ------------------------------------------------------------------------------------------------
# reading a config


def cfg_value(cfg: Any, key: str, default: Any = None) -> Any:
    """``cfg[key]`` as a plain value; ``default`` when absent or ``cfg`` is not a mapping."""
    try:
        return to_plain(cfg.get(key, default))
    except AttributeError:
        return default


def task_dict(cfg: Any) -> dict[str, Any]:
    """``cfg.task`` as a plain dict (``cfg`` a DictConfig or a mapping)."""
    task = cfg.get("task") if hasattr(cfg, "get") else None
    return dict(to_plain(task) or {})


def refuse_sweep_keys(cfg: Any, kind: str) -> None:
    """The top-level sweep keys ``eps`` and ``n`` mean nothing to a study: refuse them."""
    for key in ("eps", "n"):
        if hasattr(cfg, "get") and cfg.get(key) is not None:
            raise StudyConfigError(f"task={kind} takes no {key} (a key of the sweep tasks; see"
                                   f" conf/task/{kind}.yaml for this task's keys)")


def check_keys(task: Mapping[str, Any], allowed: Sequence[str]) -> None:
    """Refuse task keys the study does not know, naming the allowed ones."""
    unknown = sorted(set(task) - set(allowed) - {"name", "kind"})
    if unknown:
        raise StudyConfigError(f"task {task.get('name')!r}: unknown key(s) {', '.join(unknown)}"
                               f" (allowed: {', '.join(allowed)})")


def integer(task: Mapping[str, Any], key: str, default: int | None, low: int) -> int | None:
    """``task[key]`` as an integer >= ``low`` (one-line error), ``default`` when absent."""
    v = task.get(key, default)
    if v is None and default is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise StudyConfigError(f"task.{key} must be an integer >= {low} (got {v!r})")
    return v


def workers_of(cfg: Any) -> int | None:
    """The top-level ``workers`` (None = all cores); one-line error for a bad value."""
    w = to_plain(cfg.get("workers")) if hasattr(cfg, "get") else None
    if w is None:
        return None
    if isinstance(w, bool) or not isinstance(w, int) or w < 1:
        raise StudyConfigError(f"workers must be an integer >= 1 or null for all cores"
                               f" (got {w!r})")
    return w


def robust_of(cfg: Any, task: Mapping[str, Any] | None = None) -> int | None:
    """K starts per design: ``task.robust`` where the task has it, else the top-level
    ``robust`` (None = one start)."""
    r = (task or {}).get("robust", None)
    if r is None:
        r = cfg_value(cfg, "robust")
    if r is None:
        return None
    if isinstance(r, bool) or not isinstance(r, int) or r < 1:
        raise StudyConfigError(f"robust must be an integer >= 1 or null (got {r!r})")
    return r


def refuse_size(n_runs: int, what: str) -> None:
    """Refuse a study of more than :data:`cbh_exu.checks.MAX_RUNS` simulations (one line)."""
    problem = runs_problem(n_runs, what)
    if problem:
        raise StudyConfigError(problem)


def lost_rows(rows: Sequence[Mapping[str, Any]]) -> int:
    """Rows of a study whose worker died twice (``reason`` "lost: ..." ; not computed)."""
    return sum(1 for r in rows if str(r.get("reason", "")).startswith(LOST_PREFIX))


def lost_note(n: int, total: int,
              rerun: str = "the same command runs the study again") -> str:
    """``; 2 of 8 LOST with their workers (...)`` or ''; ``rerun`` says how to get them."""
    return (f"; {n} of {total} LOST with their workers (each crashed twice, not computed):"
            f" {rerun}" if n else "")


def config_text(cfg: Any) -> str | None:
    """The resolved config as YAML (the run folder's ``config.yaml``)."""
    try:
        from omegaconf import OmegaConf

        return OmegaConf.to_yaml(cfg, resolve=True)
    except Exception:  # noqa: BLE001 -- a plain dict
        return yaml.safe_dump(to_plain(cfg), sort_keys=False) if cfg is not None else None


def progress_enabled() -> bool:
    """Progress bars on stderr unless ``CBH_PROGRESS=0``."""
    return os.environ.get("CBH_PROGRESS", "1") != "0"


def confirmed(cfg: Any, line: str, p: HopperParams | None, study: Mapping[str, Any] | None,
              outdir: Path, robust: int | None, *, top: Any = None) -> str:
    """``line`` (a study's summary) with its recommended design ``p`` confirmed in the
    confirming model (:mod:`cbh_exu.studies.confirm`; ``confirm=false`` skips it): a
    disagreement first, an agreement after. ``top``: (designs, metrics) of a ranking to confirm
    (a search's ``task.confirm_top``)."""
    if p is None or study is None or not cfg_value(cfg, "confirm", True):
        return line
    from ..params.models import confirming_model
    from ..studies.confirm import confirm, confirm_many, note

    model = confirming_model(p)
    n = len(top[0]) if top else 1
    say(f"confirming the recommended design{'s' if n > 1 else ''} in model={model}:"
        f" {n} design{'s' if n > 1 else ''} x {robust or 1} start(s) of 10 s", error=True)
    if top:
        rec = confirm_many(top[0], top[1], outdir, robust=robust, workers=workers_of(cfg))
    else:
        rec = confirm(p, study, outdir, robust=robust)
    text = note(rec)
    return f"{text}; {line}" if not rec["agrees"] else f"{line}; {text}"


def plan(what: str, designs: int, params: HopperParams, robust: int | None,
         workers: int | None, *, t_end: float | None = None) -> None:
    """Say, before a study starts, how much it will compute (stderr): ``designs`` designs x K
    starts = N simulations of ``t_end`` (default ``sim.t_end``) seconds each, the model they are
    computed in and the workers they run on. One line for every study (issue 21)."""
    from ..params.models import model_of
    from ..studies.pool import n_workers

    k = robust or 1
    n = designs * k
    each = f"{params.sim.t_end if t_end is None else t_end:g} s"
    how = f"{designs} design{'s' if designs != 1 else ''} x {k} start{'s' if k != 1 else ''} = "
    say(f"{what}: {how if k > 1 else ''}{n} simulation{'s' if n != 1 else ''} of {each}"
        f" (model={model_of(params)}) on {n_workers(workers, n)} worker(s)", error=True)


def _interrupted(what: str, where: Path, exc: Any) -> int:
    say(f"{what} interrupted; finished results are kept in {where}", error=True)
    return int(exc.exit_code)


# ------------------------------------------------------------------------------------------------
# the runners


def run_simulate(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """Task ``simulate``: one run, its files in ``outdir`` and a metrics table on stdout."""
    from ..evaluate import evaluate
    from . import outputs

    for key, who in (("eps", "sweep tasks"), ("n", "sweep tasks"),
                     ("robust", "studies (task=robustness runs K starts of one design)")):
        if cfg.get(key) is not None:
            log.warning("%s is used by %s; task=simulate ignores it", key, who)
    from ..params.models import model_of

    log.info("simulating %.3g s of %s (%s, %d elements, %s start; model=%s), dt = %g s",
             params.sim.t_end, params.design.shape, params.beam.kind, params.beam.n_elements,
             params.start.kind, model_of(params), params.sim.dt)
    ev = evaluate(params, keep=True, progress=progress_enabled())
    outputs.write_run(ev, cfg, outdir, progress=progress_enabled())
    say(outputs.format_metrics(ev.metrics))
    say(f"outputs: {outdir}")
    if not ev.ok:
        say(f"error: simulation failed: {ev.reason}", error=True)
        return 1
    return 0


def planned_points(task: Any, eps: Any, n: Any) -> int:
    """How many points ``eps``/``n`` give a sweep task, counted without making them (the rules
    of :func:`cbh_exu.studies.task_points.eps_values`, which refuses what is malformed)."""
    count = n if isinstance(n, int) and not isinstance(n, bool) else task.n_points
    if eps is None:
        return count
    if isinstance(eps, (list, tuple)):
        return count if len(eps) == 2 and n != 2 else len(eps)
    if isinstance(eps, str) and "," in eps:
        parts = [x for x in eps.strip("[]").split(",") if x.strip()]
        return count if len(parts) == 2 and n != 2 else len(parts)
    return 1


def _starts(robust: int | None) -> str:
    return f" x robust = {robust} starts" if robust else ""


def sweep_inputs(cfg: Any, params: HopperParams, outdir: Path) -> tuple[Any, Any, int | None]:
    """A sweep's task, ε values and K from ``cfg``, refused in one line before anything is
    written: the task, ``eps``/``n`` (the point count first: ``n=1000000000`` allocates
    nothing), ``workers``, ``robust``, couplings that the design cannot take, and the folder
    (another config's results, not writable: :func:`cbh_exu.studies.store.check_folder`)."""
    from ..studies.store import check_folder
    from ..studies.sweep import sweep_study
    from ..studies.task_points import check_applicable, eps_values
    from ..studies.task_spec import TaskError
    from .task_files import load_task

    task = load_task(cfg_value(cfg, "task"))
    if task.kind != "sweep":
        raise TaskError(f"task '{task.name}' has kind '{task.kind}', not sweep")
    robust, eps, n = robust_of(cfg), cfg_value(cfg, "eps"), cfg_value(cfg, "n")
    workers_of(cfg)
    count = planned_points(task, eps, n)
    refuse_size(count * (robust or 1), f"{count} points of task={task.name} (n, eps,"
                f" task.n_points){_starts(robust)}")
    values = eps_values(task, eps, n)
    check_applicable(task, params)
    first = ""  # refused when no point can be made (those that cannot are failed points)
    for e in values:  # (stops at the first point that can: the common case checks one)
        found = _point_problems(task, params, float(e))
        if not found:
            break
        first = first or f"at eps={e:g} {found}"
    else:
        if first:
            raise StudyConfigError(f"no point of task={task.name} can be made: {first}")
    check_folder(outdir, sweep_study(task, params, robust))
    return task, values, robust


def _point_problems(task: Any, params: HopperParams, eps: float) -> str:
    """'' or why the design of one sweep point cannot be made or run (one line)."""
    from ..checks import problems
    from ..studies.task_points import coupled_point, element_length

    try:
        p, _ = coupled_point(task, params, eps, l_elem0=element_length(params)
                             if task.xi_couplings else None)
    except ValueError as exc:
        return str(exc)
    return "; ".join(problems(p))


@checked_by(sweep_inputs)
def run_sweep(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: sweep``: the sweep of ``cfg.task`` over ``cfg.eps``/``cfg.n`` from ``params``."""
    from ..studies.pool import Interrupted
    from ..studies.sweep import run_sweep as sweep
    from ..studies.sweep import summary_line
    from ..studies.task_points import points_note, range_warning

    task, eps, robust = sweep_inputs(cfg, params, outdir)
    how = points_note(to_plain(cfg_value(cfg, "eps")), eps)
    if how:
        say(how)
    plan(f"task={task.name}", len(eps), params, robust, workers_of(cfg))
    note = range_warning(task, eps)
    if note:
        say(f"warning: {note}", error=True)
    try:
        res = sweep(task, params, eps, outdir, workers=workers_of(cfg),
                    progress=progress_enabled(), config_text=config_text(cfg), robust=robust)
    except Interrupted as exc:
        return _interrupted("sweep", Path(outdir) / "results.csv", exc)
    line = summary_line(res)
    if res.rows and all(r.get("success") == -1 for r in res.rows):
        say(line)
        say(f"error: {task.name}: every one of the {len(res.rows)} points failed"
            f" ({res.rows[0].get('reason')}); no result to report", error=True)
        return INCOMPLETE if res.lost else FAILED
    say(confirmed(cfg, line, res.best_params, res.best, Path(outdir), robust))
    return INCOMPLETE if res.lost else 0


def optimize_stages(spec: Mapping[str, Any]) -> tuple[Any, int, str]:
    """The stages, rounds and acceptance rule of an optimize task (stage tasks composed by
    Hydra, :func:`cbh_exu.app.task_files.load_task`)."""
    from ..studies.optimize import parse_stages
    from .task_files import load_task

    return parse_stages(spec, load_task)


def optimize_inputs(cfg: Any, params: HopperParams, outdir: Path) -> dict[str, Any]:
    """An optimize run's stages and settings from ``cfg``, refused in one line before anything
    is written (the stages, ``n``, ``eps``, ``workers``, ``robust``, the study's size, the
    folder)."""
    from ..studies.optimize import optimize_config, planned_runs
    from ..studies.store import check_folder
    from ..studies.task_spec import TaskError

    stages, rounds, accept = optimize_stages(cfg_value(cfg, "task"))
    n = cfg_value(cfg, "n")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 2):
        raise TaskError(f"n must be an integer >= 2 for task=optimize (got {n!r})")
    if cfg_value(cfg, "eps") is not None:
        raise TaskError("task=optimize takes no eps (set the stages' eps_range in"
                        " conf/task/optimize.yaml or task.stages=...)")
    robust = robust_of(cfg)
    workers_of(cfg)
    runs = planned_runs(stages, rounds, n)
    refuse_size(runs * (robust or 1), f"{runs} points of {len(stages)} stages x task.rounds ="
                f" {rounds} (n, the stages' n_points){_starts(robust)}")
    check_folder(outdir, optimize_config(params, stages, rounds, accept, n, robust),
                 csv_name=None)
    return {"stages": stages, "rounds": rounds, "accept": accept, "n": n, "robust": robust}


@checked_by(optimize_inputs)
def run_optimize(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: optimize``: the stages of ``cfg.task`` from ``params`` (``n`` = points)."""
    from ..studies.optimize import run_optimize as optimize
    from ..studies.pool import Interrupted

    args = optimize_inputs(cfg, params, outdir)
    from ..studies.optimize import planned_runs

    plan(f"optimize ({len(args['stages'])} stages x {args['rounds']} round(s), one after another)",
         planned_runs(args["stages"], args["rounds"], args["n"]), params, args["robust"],
         workers_of(cfg))
    try:
        res = optimize(params, args.pop("stages"), outdir, **args, workers=workers_of(cfg),
                       progress=progress_enabled(), config_text=config_text(cfg))
    except Interrupted as exc:
        return _interrupted("optimize", Path(outdir), exc)
    lost = sum(sw.lost for sw in res.sweeps)
    if not math.isfinite(res.final_speed):
        say(f"error: optimize: no design of {1 + sum(len(sw.rows) for sw in res.sweeps)}"
            f" succeeded (the initial one: {res.stages[0].get('success')}); no speed to report;"
            f" stages in {Path(outdir) / 'optimize_stages.csv'}"
            + lost_note(lost, sum(len(sw.rows) + sw.lost for sw in res.sweeps),
                        "the resume computes them"), error=True)
        return INCOMPLETE if lost else FAILED
    line = (f"optimize: speed {res.initial_speed:.4g} -> {res.final_speed:.4g} m/s;"
            f" summary in {Path(outdir) / 'optimize_summary.csv'}"
            + lost_note(lost, sum(len(sw.rows) + sw.lost for sw in res.sweeps),
                        "the resume computes them"))
    say(confirmed(cfg, line, res.final, res.final_metrics, Path(outdir), args["robust"]))
    return INCOMPLETE if lost else 0


def robustness_inputs(cfg: Any, params: HopperParams, outdir: Path) -> tuple[int, list[float]]:
    """``task.n_phases`` and ``task.omega_deltas``, refused in one line before any run."""
    from ..evaluate import starts

    refuse_sweep_keys(cfg, "robustness")
    task = task_dict(cfg)
    check_keys(task, ("n_phases", "omega_deltas"))
    n_phases = integer(task, "n_phases", 8, 1)
    deltas = task.get("omega_deltas", None) or [0.0]
    if not isinstance(deltas, (list, tuple)) or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in deltas):
        raise StudyConfigError(f"task.omega_deltas must be a list of finite numbers [rad/s]"
                               f" (got {deltas!r})")
    workers_of(cfg)
    refuse_size(n_phases * len(deltas), f"task.n_phases = {n_phases} x {len(deltas)}"
                " task.omega_deltas")
    from ..checks import problems

    for q in starts(params, 1, [float(x) for x in deltas]):  # omega + delta > 0, or one line
        found = problems(q)
        if found:
            raise StudyConfigError(f"task.omega_deltas: the start at design.omega ="
                                   f" {q.design.omega:g} rad/s cannot run: {'; '.join(found)}")
    return n_phases, [float(x) for x in deltas]


@checked_by(robustness_inputs)
def run_robustness(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: robustness``: ``robustness.csv``, ``robustness.png``, ``metrics.json``."""
    from ..analysis.metrics import METRICS
    from ..evaluate import summarize
    from ..studies.plots import design_label
    from ..studies.robustness import CSV_HEAD, plot_starts, run_starts
    from ..studies.store import write_csv
    from .outputs import write_metrics

    n_phases, deltas = robustness_inputs(cfg, params, outdir)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    log.info("robustness: %d starts of %s", n_phases * len(deltas), design_label(params))
    plan("robustness", n_phases * len(deltas), params, None, workers_of(cfg))
    rows = run_starts(params, n_phases, deltas, workers_of(cfg), progress=progress_enabled())
    summary = summarize(rows)
    write_csv(outdir / "robustness.csv", rows, [*CSV_HEAD, *METRICS])
    write_metrics({**summary, "n_phases": n_phases, "omega_deltas": deltas},
                  outdir / "metrics.json")
    plot_starts(rows, summary, design_label(params), outdir / "robustness.png")
    lost = lost_rows(rows)
    note = lost_note(lost, len(rows))
    ran = sum(1 for r in rows if r.get("ok"))
    good = sum(1 for r in rows if r.get("success"))
    if not good:  # a median over fallen or failed runs is not this design's speed
        first = next((r.get("reason") for r in rows if r.get("reason")), "")
        say(f"error: robustness: none of the {len(rows)} starts succeeded ({ran} ran to the"
            f" end, {sum(1 for r in rows if r.get('fallen'))} fell"
            + (f"; {first}" if first else "") + f"); no speed to report; rows in"
            f" {outdir / 'robustness.csv'}{note}", error=True)
        return INCOMPLETE if lost else FAILED
    say(f"robustness: speed median {summary['speed_median']:.4g} m/s (min"
        f" {summary['speed_min']:.4g}, max {summary['speed_max']:.4g}; {good} of"
        f" {len(rows)} starts succeeded), 1:1 hop from {summary['hop_fraction']:.0%} of"
        f" {summary['n_starts']} starts; {outdir}{note}")
    return INCOMPLETE if lost else 0


def run_lateral(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: lateral``: the spatial robot's perturbations of ``cfg.task`` (``lateral.csv``,
    ``lateral_path.png``, the summary line); exit 1 when no perturbation ran."""
    from ..files import atomic_write
    from ..studies import lateral
    from ..studies.plots import design_label
    from ..studies.pool import Interrupted

    refuse_sweep_keys(cfg, "lateral")
    task = task_dict(cfg)
    check_keys(task, ("perturbations", "robust"))
    if params.robot.kind != "spatial":
        raise StudyConfigError("task=lateral needs robot.kind=spatial (add robot=spatial): the"
                               " planar robot has no lateral motion")
    rows = lateral.parse_perturbations(task.get("perturbations"))
    from ..checks import problems

    for j, row in enumerate(rows):
        found = problems(lateral.perturbed(params, row))
        if found:
            raise StudyConfigError(f"task.perturbations[{j}] ({lateral.label(row)}): {found[0]}")
    robust = robust_of(cfg, task)
    plan(f"lateral ({len(rows)} perturbations)", len(rows), params, robust, workers_of(cfg))
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    text = config_text(cfg)
    if text:
        atomic_write(outdir / "config.yaml", text)
    try:
        res = lateral.run_lateral(params, rows, robust=robust, workers=workers_of(cfg),
                                  progress=progress_enabled())
    except Interrupted as exc:
        return _interrupted("lateral", outdir, exc)
    files = lateral.write_outputs(res, outdir, design_label(params))
    for r in res.rows:
        say(f"  {r['perturbation']:<34} heading {r['heading_per_metre']:+.4g} rad/m, lateral"
            f" drift {r['lateral_drift']:+.4g} m, max roll {r['max_roll']:.3g} rad,"
            f" {'fell sideways' if r['fell_sideways'] else 'upright'}")
    say(lateral.summary_line(res, files["csv"]))
    return 0 if any(r.get("ok") for r in res.rows) else 1


def search_inputs(cfg: Any, params: HopperParams, outdir: Path) -> tuple[Any, int]:
    """A search's settings (:func:`cbh_exu.studies.search.settings_from_task`), its size,
    ``task.confirm_top`` and ``workers``, refused in one line before anything is written."""
    from ..studies.search import settings_from_task

    refuse_sweep_keys(cfg, "search")
    task = task_dict(cfg)
    k = integer(task, "confirm_top", 1, 1)
    s = settings_from_task({key: v for key, v in task.items() if key != "confirm_top"}, params)
    workers_of(cfg)
    refuse_size(s.n_trials * (s.robust or 1), f"task.n_trials = {s.n_trials}"
                + (f" x task.robust = {s.robust} starts" if s.robust else ""))
    return s, k


@checked_by(search_inputs)
def run_search(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: search``: the study of ``cfg.task`` from ``params``; 128 + signal after an
    interruption (the CLI prints how to resume); 1 when every trial of the study failed to run
    (the line says so)."""
    from ..studies.search import run_search as search
    from ..studies.search import summary_line

    s, k = search_inputs(cfg, params, outdir)
    plan(f"search ({s.sampler}, {s.n_trials} trials; a resumed study runs only those missing)",
         s.n_trials, params, s.robust, workers_of(cfg))
    res = search(params, s, outdir, workers=workers_of(cfg), progress=progress_enabled(),
                 config_text=config_text(cfg))
    line = summary_line(res)
    if res.interrupted:
        say(line)
        return 128 + res.interrupted
    if res.all_failed:
        say(line)
        say(f"error: search: none of the {len(res.rows)} trials ran"
            f" ({res.rows[0].get('reason')}); no design to report", error=True)
        return FAILED
    top = None
    if k and k > 1:
        ranked = sorted((r for r in res.rows if r.get("feasible")),
                        key=lambda r: (-r["value"], r["number"]))[:k]
        top = ([s.space.apply(params, {n: r[n] for n in s.space.names}) for r in ranked],
               ranked)
    say(confirmed(cfg, line, res.best_params, res.best, Path(outdir), s.robust, top=top))
    return 0


def compare_inputs(cfg: Any, params: HopperParams, outdir: Path) -> dict[str, Any]:
    """A comparison's settings, refused in one line before anything is written."""
    from ..studies.compare import TASK_KEYS
    from ..studies.search import settings_from_task
    from ..studies.study import SAMPLERS
    from .task_files import compose_task

    refuse_sweep_keys(cfg, "compare_methods")
    task = task_dict(cfg)
    check_keys(task, TASK_KEYS)
    samplers = task.get("samplers", ["cmaes", "tpe", "random"])
    if not isinstance(samplers, list) or not samplers or any(x not in SAMPLERS
                                                              for x in samplers):
        raise StudyConfigError(f"task.samplers must be a list of {', '.join(SAMPLERS)}"
                               f" (got {samplers!r})")
    n_points = integer(task, "n_points", None, 2)
    overrides = task.get("search_overrides") or {}
    if not isinstance(overrides, Mapping):
        raise StudyConfigError(f"task.search_overrides must be a mapping (got {overrides!r})")
    search = {**_composed(compose_task, str(task.get("search", "search"))), **overrides}
    settings_from_task(search, params)  # the search's own keys, refused now
    stages, rounds, accept = optimize_stages(
        _composed(compose_task, str(task.get("optimize", "optimize"))))
    seeds = _ints(task, "seeds", (0, 1, 2), 0)
    budgets = _ints(task, "budgets", (45, 100, 200), 1)
    workers_of(cfg)
    refuse_size(len(samplers) * len(seeds) * max(budgets),
                f"{len(samplers)} task.samplers x {len(seeds)} task.seeds x task.budgets up to"
                f" {max(budgets)}")
    return {"search": search, "stages": stages, "rounds": rounds, "accept": accept,
            "samplers": samplers, "seeds": seeds, "budgets": budgets, "n_points": n_points}


@checked_by(compare_inputs)
def run_compare(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: compare_methods``: the comparison of ``cfg.task`` from ``params``."""
    from ..files import atomic_write
    from ..studies.compare import run_compare as compare
    from ..studies.pool import Interrupted

    args = compare_inputs(cfg, params, outdir)
    from ..studies.optimize import planned_runs

    runs = (planned_runs(args["stages"], args["rounds"], args["n_points"])
            + len(args["samplers"]) * len(args["seeds"]) * max(args["budgets"]))
    plan(f"compare_methods (the report's procedure and {len(args['samplers'])} samplers x"
         f" {len(args['seeds'])} seeds x {max(args['budgets'])} trials)", runs, params, None,
         workers_of(cfg))
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    text = config_text(cfg)
    if text:
        atomic_write(outdir / "config.yaml", text)
    try:
        res = compare(params, outdir, **args, workers=workers_of(cfg),
                      progress=progress_enabled())
    except Interrupted as exc:
        return _interrupted("compare_methods", outdir, exc)
    say(str(res["markdown"]).rstrip("\n"))
    best = res.get("best")
    line = (f"compare_methods: the fastest feasible design is {best['method']}'s"
            f" ({best['speed']:.4g} m/s); plot and tables in {outdir}" if best
            else f"compare_methods: no feasible design; plot and tables in {outdir}")
    say(confirmed(cfg, line, best["params"] if best else None, best["metrics"] if best else None,
                  outdir, None))
    return 0


def _composed(compose: Any, name: str) -> dict[str, Any]:
    try:
        return compose(name)
    except ValueError as exc:
        raise StudyConfigError(f"no task file task/{name}.yaml: {exc}") from None


def _ints(task: Mapping[str, Any], key: str, default: Sequence[int], low: int) -> list[int]:
    v = task.get(key, list(default))
    if not isinstance(v, (list, tuple)) or not v or not all(
            isinstance(x, int) and not isinstance(x, bool) and x >= low for x in v):
        raise StudyConfigError(f"task.{key} must be a non-empty list of integers >= {low}"
                               f" (got {v!r})")
    return list(v)


def _range(task: Mapping[str, Any], key: str, default: Sequence[float]) -> list[float]:
    v = task.get(key, default)
    if (not isinstance(v, (list, tuple)) or len(v) != 2 or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
            or not 0 < v[0] < v[1]):
        raise StudyConfigError(f"task.{key} must be [low, high] with 0 < low < high (got {v!r})")
    return [float(v[0]), float(v[1])]


def sensitivity_inputs(cfg: Any, params: HopperParams, outdir: Path) -> tuple[str, dict]:
    """The method and settings of a sensitivity task (``method``: morris, sobol or gait_map),
    refused in one line before anything is written (the sizes too: Morris makes
    n_trajectories * (D + 1) runs, Sobol n_base * (D + 2), the gait map n_omega * n_eps, each
    times K)."""
    from ..studies import sensitivity as sens
    from ..studies.space import parse_space
    from .task_files import load_task

    refuse_sweep_keys(cfg, "sensitivity")
    task = task_dict(cfg)
    method = task.get("method", "morris")
    robust = robust_of(cfg, task)
    workers_of(cfg)
    if method == "gait_map":
        from ..studies import gait_map

        check_keys(task, gait_map.MAP_KEYS)
        args = {"stiffness_task": load_task(str(task.get("stiffness_task", "stiffness"))),
                "omega_range": _range(task, "omega_range", (14, 30)),
                "n_omega": integer(task, "n_omega", 17, 2),
                "eps_range": _range(task, "eps_range", (0.6, 1.8)),
                "n_eps": integer(task, "n_eps", 11, 2), "n_modes": integer(task, "n_modes", 3, 1)}
        refuse_size(args["n_omega"] * args["n_eps"] * (robust or 1),
                    f"task.n_omega = {args['n_omega']} x task.n_eps = {args['n_eps']}"
                    f"{_starts(robust)}")
        return method, {"robust": robust, **args}
    if method not in sens.METHODS:
        raise StudyConfigError(f"task.method must be morris, sobol or gait_map (got {method!r})")
    check_keys(task, sens.KEYS[method])
    space = parse_space(task.get("params"), params)
    conf = task.get("conf_level", 0.95)
    if isinstance(conf, bool) or not isinstance(conf, float) or not 0 < conf < 1:
        raise StudyConfigError(f"task.conf_level must be in (0, 1) (got {conf!r})")
    kwargs: dict[str, Any] = {"seed": integer(task, "seed", 0, 0),
                              "num_resamples": integer(task, "num_resamples", 200, 10)}
    d = len(space.dims)
    if method == "morris":
        kwargs["n_trajectories"] = integer(task, "n_trajectories", 20, 2)
        kwargs["num_levels"] = integer(task, "num_levels", 4, 2)
        n_runs = kwargs["n_trajectories"] * (d + 1)
        what = f"task.n_trajectories = {kwargs['n_trajectories']} x ({d} task.params + 1)"
    else:
        kwargs["n_base"] = integer(task, "n_base", 64, 2)
        n_runs = kwargs["n_base"] * (d + 2)
        what = f"task.n_base = {kwargs['n_base']} x ({d} task.params + 2)"
    refuse_size(n_runs * (robust or 1), what + _starts(robust))
    return method, {"space": space, "conf_level": conf, "robust": robust, "n_runs": n_runs,
                    **kwargs}


@checked_by(sensitivity_inputs)
def run_sensitivity(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: sensitivity``: Morris screening (``method: morris``), Sobol indices (``sobol``)
    or the gait map (``gait_map``); exit 1 with one line when no run succeeded."""
    from ..files import atomic_write
    from ..studies import sensitivity as sens

    method, args = sensitivity_inputs(cfg, params, outdir)
    robust = args.pop("robust")
    outdir = Path(outdir)
    if method == "gait_map":
        from ..studies import gait_map

        plan("gait map", args["n_omega"] * args["n_eps"], params, robust, workers_of(cfg))
        outdir.mkdir(parents=True, exist_ok=True)
        text = config_text(cfg)
        if text:
            atomic_write(outdir / "config.yaml", text)
        res = gait_map.run_gait_map(params, outdir, robust=robust, workers=workers_of(cfg),
                                    progress=progress_enabled(), **args)
        say(f"gait map: {res['points']} runs; map in {outdir / 'gait_map.png'}")
        return 0
    space, n_runs = args.pop("space"), args.pop("n_runs")
    plan(f"sensitivity ({method}, {len(space.dims)} parameters)", n_runs, params, robust,
         workers_of(cfg))
    outdir.mkdir(parents=True, exist_ok=True)
    text = config_text(cfg)
    try:
        res = sens.run_sensitivity(params, space, outdir, method=method, robust=robust,
                                   workers=workers_of(cfg), progress=progress_enabled(), **args)
    except sens.SensitivityError as exc:
        say(f"error: sensitivity: {exc}", error=True)
        return 1
    if text:
        atomic_write(outdir / "config.yaml", text)
    lines = [r["text"] for r in res["resolution"].values()]
    say(f"sensitivity ({method}): {res['runs']} runs ({res['failed_runs']} failed); "
        + "; ".join(lines) + f"; indices in {outdir / 'sensitivity.csv'}")
    return 0


def fidelity_inputs(cfg: Any, params: HopperParams, outdir: Path) -> dict[str, Any]:
    """A fidelity task's element counts, ``t_end``, ``simulate`` and K, refused in one line
    before any model runs (:func:`cbh_exu.studies.fidelity.check_settings`: every model's
    parameters and run size)."""
    from ..studies import fidelity

    task = task_dict(cfg)
    refuse_sweep_keys(cfg, "fidelity")
    counts = {key: task.get(key) if task.get(key) is not None
              else list(fidelity.default_counts(kind))
              for key, kind in fidelity.count_keys().items()}
    args = {"t_end": task.get("t_end"), "simulate_runs": task.get("simulate", True), **counts}
    models = fidelity.check_settings(params, **args)
    robust = robust_of(cfg, task)
    workers_of(cfg)
    refuse_size(len(models) * (robust or 1), f"{len(models)} models (task.*_n){_starts(robust)}")
    return {**args, "robust": robust}


@checked_by(fidelity_inputs)
def run_fidelity(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: fidelity``: ``cfg.task`` has the element counts of every beam kind (``rigid_n``,
    ``hencky_n``, ``ancf_n``, ...), optional ``t_end`` (null = ``sim.t_end``) and ``simulate``
    (false: structure figures only); ``robust`` = K compares the models' medians over K starts."""
    from ..studies import fidelity

    args = fidelity_inputs(cfg, params, outdir)
    n_models = sum(len(v) for k, v in args.items() if k in fidelity.count_keys())
    if args["simulate_runs"]:
        plan(f"fidelity ({n_models} beam models)", n_models, params, args["robust"],
             workers_of(cfg), t_end=args["t_end"])
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    rows = fidelity.compare(params, progress=True, workers=workers_of(cfg), **args)
    fidelity.write_csv(rows, outdir / "fidelity.csv")
    fidelity.plot(rows, outdir, params, args["t_end"])
    lost = lost_rows(rows)
    if args["simulate_runs"] and not any(r.get("ok") for r in rows):
        say(f"error: fidelity: none of the {len(rows)} models ran ({rows[0].get('reason')});"
            f" rows in {outdir / 'fidelity.csv'}{lost_note(lost, len(rows))}", error=True)
        return INCOMPLETE if lost else FAILED
    say(f"fidelity: {len(rows)} models -> {outdir / 'fidelity.csv'}{lost_note(lost, len(rows))}")
    return INCOMPLETE if lost else 0


def continuation_inputs(cfg: Any, params: HopperParams, outdir: Path) -> tuple[list[float], str]:
    """The ω values and direction of ``continuation=up|down|both``, refused in one line."""
    from ..studies.continuation import DIRECTIONS
    from ..studies.task_points import eps_values
    from ..studies.task_spec import TaskError
    from .task_files import load_task

    raw = task_dict(cfg)
    if raw.get("kind") != "sweep":
        raise TaskError(f"continuation needs a sweep of design.omega (task=frequency); task"
                        f" '{raw.get('name')}' is of kind {raw.get('kind')}")
    task = load_task(cfg_value(cfg, "task"))
    if task.coupled != ["design.omega"] or task.mode != "value":
        raise TaskError(f"continuation needs a task that sweeps design.omega alone (value mode,"
                        f" e.g. task=frequency); task '{task.name}' couples {task.coupled}")
    direction = str(cfg_value(cfg, "continuation"))
    if direction not in DIRECTIONS:
        raise StudyConfigError(f"continuation must be one of {', '.join(DIRECTIONS)} or null"
                               f" (got {direction!r})")
    if cfg_value(cfg, "robust") is not None:
        raise StudyConfigError("continuation takes no robust: its points follow one state from"
                               " point to point (task=robustness scores starts)")
    eps, n = cfg_value(cfg, "eps"), cfg_value(cfg, "n")
    count = planned_points(task, eps, n) * (2 if direction == "both" else 1)
    refuse_size(count, f"{count} points of the continuation (n, eps, task.n_points; both"
                " branches)")
    workers_of(cfg)
    return [float(w) for w in eps_values(task, eps, n)], direction


@checked_by(continuation_inputs)
def run_continuation(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``task=frequency continuation=up|down|both``: ``continuation.csv``, ``continuation.png``."""
    from ..analysis.metrics import METRICS
    from ..studies.continuation import CSV_HEAD, plot_branches
    from ..studies.continuation import run_continuation as cont
    from ..studies.plots import design_label
    from ..studies.store import write_csv

    omegas, direction = continuation_inputs(cfg, params, outdir)
    n_branch = 2 if direction == "both" else 1
    plan(f"continuation ({n_branch} branch{'es' if n_branch > 1 else ''} of {len(omegas)}"
         " points, each branch one run carried from point to point)", n_branch * len(omegas),
         params, None, workers_of(cfg))
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    rows = cont(params, omegas, direction, workers_of(cfg), progress=progress_enabled())
    write_csv(outdir / "continuation.csv", rows, [*CSV_HEAD, *METRICS])
    plot_branches(rows, design_label(params), outdir / "continuation.png")
    lost = lost_rows(rows)
    note = lost_note(lost, len(rows))
    if not any(r.get("ok") for r in rows):
        say(f"error: continuation: none of its {len(rows)} points ran ({rows[0].get('reason')});"
            f" rows in {outdir / 'continuation.csv'}{note}", error=True)
        return INCOMPLETE if lost else FAILED
    hops = {b: [r["omega"] for r in rows if r["branch"] == b and r.get("hop_1to1")]
            for b in ("up", "down")}
    span = "; ".join(f"{b}: 1:1 hop at {len(v)} of the points"
                     + (f" ({min(v):.4g}-{max(v):.4g} rad/s)" if v else "")
                     for b, v in hops.items() if any(r["branch"] == b for r in rows))
    say(f"continuation: {span}; {outdir / 'continuation.csv'}{note}")
    return INCOMPLETE if lost else 0


def fmu_inputs(cfg: Any, params: HopperParams, outdir: Path) -> dict[str, Any]:
    """``task.fmi``, ``task.dest`` (writable), ``task.can_get_and_set_state`` and
    ``task.validate``, refused in one line before the build."""
    from ..files import check_writable

    task = task_dict(cfg)
    refuse_sweep_keys(cfg, "fmu")
    fmi = task.get("fmi", 2)
    if fmi not in (2, 3) or isinstance(fmi, bool):
        raise StudyConfigError(f"task.fmi must be 2 or 3 (FMI 2.0 or 3.0), got {fmi!r}")
    for key in ("can_get_and_set_state", "validate"):
        if not isinstance(task.get(key, True), bool):
            raise StudyConfigError(f"task.{key} must be true or false (got {task.get(key)!r})")
    dest = task.get("dest") or outdir
    check_writable(dest)
    return {"dest": dest, "fmi": fmi, "state": task.get("can_get_and_set_state", True),
            "validate": task.get("validate", True)}


@checked_by(fmu_inputs)
def run_fmu(cfg: Any, params: HopperParams, outdir: Path) -> int:
    """``kind: fmu``: build the FMU (``task.fmi``: 2 or 3) into ``outdir`` (or ``task.dest``)
    and validate it with fmpy; a file-system error is one line on stderr (exit status 1 for a
    full disk or a file-size limit, 2 for a path that cannot be written: a bad ``task.dest``)."""
    from ..fmu.build import FmuWriteError, build_fmu

    args = fmu_inputs(cfg, params, outdir)
    try:
        path = build_fmu(params, args["dest"], fmi=args["fmi"],
                         can_get_and_set_state=args["state"])
    except FmuWriteError as exc:
        import errno

        say(f"error: {exc.strerror}", error=True)
        return 1 if exc.errno in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT) else 2
    say(f"FMU: {path} (FMI {args['fmi']}.0)")
    if args["validate"]:
        from fmpy.validation import validate_fmu

        found = validate_fmu(str(path))
        for msg in found:
            say(f"fmpy validate: {msg}")
        if found:
            return 1
        say("fmpy validate: no problems")
    return 0
