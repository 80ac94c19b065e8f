"""Command line: ``python -m cbh_exu [task=NAME] [KEY=VALUE ...]`` (Hydra; ``--help`` for more).

- The config is the package's ``conf/`` (package data, ``conf/config.yaml``;
:mod:`cbh_exu.app.config`).
- ``cfg.task.kind`` picks the runner (:mod:`cbh_exu.app.tasks`: :data:`TASKS`, else
  ``cbh_exu.studies.<kind>``); runners are imported lazily and have the signature
  ``f(cfg: DictConfig, params: HopperParams, outdir: pathlib.Path) -> int`` (exit code),
  ``outdir`` being Hydra's run directory.
- Everything a run refuses is refused before anything is written (:func:`check_job`: the task
  and its runner, the folder's owner (:mod:`cbh_exu.app.folders`) and whether it can be written,
  the parameters, the run's size and the runner's own input check ``runner.check``): for a
  single run by the callback :class:`Precheck` (``on_run_start``), before Hydra makes the run
  folder or writes ``.hydra/`` and the log, so a refused run leaves no folder and never rewrites
  another run's ``.hydra/``; a multirun job checks at its start.
- User errors (bad overrides, unknown keys or options, invalid parameters, a runner's
  ``ValueError``) end as one line ``error: ...`` on stderr and exit status 2, without a traceback.
  ``HYDRA_FULL_ERROR=1`` in the environment shows the full traceback instead. A full or
  read-only disk met while working is one line saying so (:func:`cbh_exu.files.disk_problem`),
  with the command that resumes a resumable task, exit status 1.
- Without ``-m/--multirun`` a bare comma list for a list-valued key (``eps=0.8,1.2``, ``task.*``) is
  read as a list (``eps=[0.8,1.2]``); with ``-m`` Hydra sweeps over it.
- Ctrl-C ends a run with one line ``interrupted`` and exit status 130 (SIGTERM: 143, SIGHUP:
  129), without partial output; an interrupted sweep or optimize keeps its finished points and
  prints the exact command that resumes it (with ``hydra.run.dir=``/``hydra.sweep.dir=``, quoted
  for Hydra's override grammar and for the shell: :func:`resume_command`), as does one that
  lost points with their workers (exit status 3). A signal while the process ends (the pools'
  workers being joined) ends it at once and quietly, with the status it had.
- A multirun exits with the largest exit status of its jobs, whatever the launcher (the jobs of
  joblib/Ray/Slurm report theirs through :class:`cbh_exu.app.collect.JobExitStatus`).
"""

from __future__ import annotations

import logging
import os
import re
import shlex
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from omegaconf import DictConfig, OmegaConf, open_dict, read_write

from ..files import check_writable, disk_problem
from ..params import HopperParams
from ..signals import as_interrupts, exit_code
from .config import CONF_DIR, GROUPS, SCHEMAS, register_configs, to_params
from .config import TOP_LEVEL_KEYS as CONFIG_KEYS
from .console import say
from .exit_status import EXIT_CODES as _EXIT_CODES
from .exit_status import SWEEP_DIRS as _SWEEP_DIRS
from .exit_status import record_exit_codes  # noqa: F401 -- public name, kept here
from .folders import claim_problem, recorded, write_claim
from .runners import INCOMPLETE
from .tasks import RECORDING_KINDS, RESUMABLE, TASKS, continuation_runner, resolve_task

try:  # hydra is a dependency of the CLI
    from hydra.experimental.callback import Callback
except ImportError:  # pragma: no cover
    Callback = object  # type: ignore[assignment,misc]

log = logging.getLogger(__name__)

#: keys whose bare comma lists become lists without -m (besides every ``task.*`` key)
LIST_KEYS = ("eps",)
#: every key the config's top level accepts: TopLevel's keys and the parameter groups
TOP_LEVEL_KEYS = (*CONFIG_KEYS, *GROUPS)

# Hydra flags that take the next argument as their value
_VALUE_FLAGS = {"--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd",
                "--cfg", "-c", "--package", "-p", "--experimental-rerun"}
_ARGV: list[str] = []  # the command line as the user gave it (for the resume command)
_MAIN_PID: list[int] = []  # the process that runs main() (basic launcher: jobs run in it)
_INTERRUPTED: list[str] = []  # resume command of an interrupted multirun (basic launcher)
_FULL_ERROR_ENV = "CBH_EXU_FULL_ERROR"  # HYDRA_FULL_ERROR as the user set it (main() sets it to 1)


# ------------------------------------------------------------------------------------------------
# the resume command

#: a value Hydra's override grammar reads as this very string without quotes
_PLAIN = re.compile(r"[A-Za-z0-9_/.+\-]+")
#: ... unless it reads as a number, a boolean or null
_NOT_A_STRING = re.compile(r"[-+]?[0-9._]*([eE][-+]?[0-9]+)?|(?i:true|false|null|[-+]?inf|"
                           r"[-+]?nan)")


def hydra_quote(value: str) -> str:
    """``value`` as a Hydra override's value that gives back exactly this string: unchanged when
    plain, else quoted (``'...'``, or ``"..."`` when it holds a ``'``): the quote char and the
    backslashes before a quote or at the end escaped, ``${`` escaped as ``\\${`` (no
    interpolation; backslashes before it doubled)."""
    if _PLAIN.fullmatch(value) and not _NOT_A_STRING.fullmatch(value):
        return value
    q = '"' if "'" in value and '"' not in value else "'"
    out: list[str] = []
    i = 0
    while i < len(value):
        j = i
        while j < len(value) and value[j] == "\\":
            j += 1
        if j > i:  # a run of backslashes: doubled where Hydra or OmegaConf would read them
            doubled = j == len(value) or value[j] == q or value.startswith("${", j)
            out.append("\\" * ((j - i) * (2 if doubled else 1)))
            i = j
            continue
        if value[i] == q:
            out.append("\\" + q)
        elif value.startswith("${", i):
            out.append("\\$")
        else:
            out.append(value[i])
        i += 1
    return q + "".join(out) + q


def resume_command(run_dir: Path, *, multirun: bool = False) -> str:
    """The command line of this run with its run (or sweep) folder: it resumes the run.

    Pasted into bash it runs as given, whatever the folder's name (spaces, non-ASCII letters,
    ``,``, ``=``, ``[``, ``$``, quotes): the folder is quoted for Hydra's override grammar
    (:func:`hydra_quote`) and every argument for the shell (:func:`shlex.join`).
    """
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    args = [a for a in _ARGV if not a.lstrip("+").startswith(f"{key}=")]
    folder = hydra_quote(str(Path(run_dir).resolve()))
    return shlex.join(["python", "-m", "cbh_exu", *args, f"{key}={folder}"])


#: exit statuses of an interrupted job: 128 + SIGHUP, SIGINT, SIGTERM
INTERRUPTED_CODES = (129, 130, 143)


# ------------------------------------------------------------------------------------------------
# the checks before a job, and the job


class FolderError(ValueError):
    """The run folder belongs to another task or config (one line)."""


class _Refused(BaseException):  # noqa: N818 -- Hydra turns a callback's Exception into a warning
    """A job refused by :class:`Precheck` (carries the error; :func:`main` says it)."""

    def __init__(self, error: Exception, resume: str = "") -> None:
        super().__init__(str(error))
        self.error, self.resume = error, resume


def _records(kind: Any, cfg: DictConfig) -> bool:
    """Whether the job's runs record trajectories at the config's sim settings (an unknown
    kind, a study of ``cbh_exu.studies``, is taken to)."""
    return (kind in RECORDING_KINDS or kind not in TASKS
            or cfg.get("continuation") is not None)


def check_job(cfg: DictConfig, outdir: Path) -> tuple[Callable[..., int], HopperParams]:
    """Everything a job refuses, before anything is written: the runner of its task kind, the
    run folder (its owner: :func:`cbh_exu.app.folders.claim_problem`; whether it can be
    written), the parameters (:func:`cbh_exu.app.config.to_params`: keys, physics, size), the
    size of its runs' trajectories, and the runner's own check of its inputs (``runner.check(cfg,
    params, outdir)``, when it has one). Returns the runner and the parameters."""
    from .runners import robust_of, workers_of

    kind = cfg.task.get("kind")
    runner = resolve_task(kind)
    if cfg.get("continuation") is not None:  # a sweep carried from point to point
        runner = continuation_runner()
    workers_of(cfg)  # top-level keys every kind reads or ignores: meaningless values refused
    robust_of(cfg)
    problem = claim_problem(outdir, OmegaConf.to_container(cfg, resolve=True),
                            resumable=kind in RESUMABLE and cfg.get("continuation") is None)
    if problem:
        raise FolderError(problem)
    check_writable(outdir)
    params = to_params(cfg)
    if _records(kind, cfg):
        from ..simulation.run import check_run_size

        check_run_size(params)  # an absurd trajectory is refused before the run
    check = getattr(runner, "check", None)
    if check is not None:
        check(cfg, params, outdir)
    return runner, params


_CHECKED: dict[str, tuple[Callable[..., int], HopperParams]] = {}  # run folder -> check_job's


class Precheck(Callback):
    """Hydra callback: :func:`check_job` at ``on_run_start``, before Hydra makes the run folder
    and writes ``.hydra/`` and the log into it (a single run; a multirun's jobs check
    themselves). A refusal leaves the process as :class:`_Refused` (Hydra would turn an
    Exception of a callback into a warning)."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        from hydra.core.hydra_config import HydraConfig

        HydraConfig.instance().set_config(config)  # as the job will see it (task files compose)
        # Hydra's own reading of the folder (``${now:...}`` is cached: the job's same folder)
        outdir = os.path.abspath(str(OmegaConf.select(config, "hydra.run.dir")))
        job_cfg = config.copy()
        with read_write(job_cfg), open_dict(job_cfg):
            del job_cfg["hydra"]
        try:
            _CHECKED[outdir] = check_job(job_cfg, Path(outdir))
        except Exception as exc:  # noqa: BLE001 -- main() says it (or shows its traceback)
            resumable = (job_cfg.task.get("kind") in RESUMABLE
                         and job_cfg.get("continuation") is None)
            raise _Refused(exc, resume_command(Path(outdir)) if resumable else "") from exc


def _job(cfg: DictConfig) -> int:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    outdir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    kind = cfg.task.get("kind")
    resumable = kind in RESUMABLE and cfg.get("continuation") is None
    claim: Path | None = None  # the claim this job made on a folder nobody owned
    text = ""
    try:
        checked = _CHECKED.pop(os.path.abspath(outdir), None)
        runner, params = checked or check_job(cfg, outdir)
        text = OmegaConf.to_yaml(cfg, resolve=True)
        new = recorded(outdir) is None
        path = write_claim(outdir, text)
        claim = path if new else None
        with as_interrupts():  # SIGTERM, SIGHUP end a job as Ctrl-C does
            code = int(runner(cfg, params, outdir) or 0)
    except KeyboardInterrupt as exc:
        say("interrupted", error=True)
        code = exit_code(exc)
    except Exception as exc:
        disk = None if _full_error() else disk_problem(
            exc, resume=(resume_command(Path(hc.sweep.dir), multirun=True) if multirun
                         else resume_command(outdir)) if resumable else "")
        if disk:  # a full or read-only disk: what it is, and how to go on
            say(f"error: {disk}", error=True)
            code = 1
        elif _full_error() or not _is_user_error(exc):
            raise
        else:  # a user error of this job: one line, status 2 (a multirun goes on)
            say(f"error: {one_line(exc)}", error=True)
            code = 2
            _unclaim(claim, text)  # a run refused by its study does not own the folder
    _EXIT_CODES.append(code)
    interrupted = code in INTERRUPTED_CODES
    if multirun:
        from .collect import write_job_exit_code

        write_job_exit_code(outdir, code)
        if interrupted and _MAIN_PID and os.getpid() == _MAIN_PID[0]:
            # the basic launcher runs the jobs in this process: end the multirun here
            _INTERRUPTED.append(resume_command(Path(hc.sweep.dir), multirun=True))
            raise KeyboardInterrupt
    elif (interrupted or code == INCOMPLETE) and resumable:
        say(f"resume with: {resume_command(outdir)}", error=True)
    return code


def _unclaim(path: Path | None, text: str) -> None:
    """Remove the claim ``path`` this job wrote (``text``), when it is still that one."""
    if path is None:
        return
    try:
        if path.read_text(encoding="utf-8") == text:
            path.unlink()
    except OSError:
        pass


# ------------------------------------------------------------------------------------------------
# argv rewriting and error messages


def _bare_list(value: str) -> bool:
    return "," in value and not re.search(r"[\[\]{}()'\"\\]|\$\{", value)


def rewrite_argv(argv: Sequence[str]) -> list[str]:
    """``eps=0.8,1.2`` → ``eps=[0.8,1.2]`` unless ``-m/--multirun`` is given (then unchanged).

    Only list-valued keys are rewritten: :data:`LIST_KEYS` and ``task.*`` (with or without a
    leading ``+``/``++``); other keys keep Hydra's own message for a bare comma list.
    """
    argv = list(argv)
    if any(a in ("-m", "--multirun") or a.replace(" ", "") == "hydra.mode=MULTIRUN"
           for a in argv):
        return argv
    out: list[str] = []
    skip = False
    for arg in argv:
        if skip or arg.startswith("-") or "=" not in arg:
            skip = arg in _VALUE_FLAGS
            out.append(arg)
            continue
        key, value = arg.split("=", 1)
        bare_key = key.lstrip("+")
        if (bare_key in LIST_KEYS or bare_key.startswith("task.")) and _bare_list(value):
            arg = f"{key}=[{value}]"
        out.append(arg)
    return out


def _allowed_keys(full_key: str) -> str:
    parts = full_key.split(".")
    if len(parts) == 1:
        return f" (allowed top-level keys: {', '.join(TOP_LEVEL_KEYS)})"
    if len(parts) == 2 and parts[0] in SCHEMAS:
        names = ", ".join(SCHEMAS[parts[0]].__dataclass_fields__)
        return f" (allowed: {names})"
    return ""


def _yaml_line(exc: BaseException) -> str | None:
    """``<file>, line L, column C: <problem>`` of a YAML syntax error (None for other errors)."""
    import yaml

    if not isinstance(exc, yaml.YAMLError):
        return None
    pm, cm = getattr(exc, "problem_mark", None), getattr(exc, "context_mark", None)
    problem, context = getattr(exc, "problem", None), getattr(exc, "context", None)
    mark = pm or cm
    if mark is None:
        return _squash(f"malformed YAML: {exc}")
    text = f"malformed YAML in {mark.name}, line {mark.line + 1}, column {mark.column + 1}:"
    text += f" {problem or context or exc}"
    if problem and context:
        text += f" ({context}" + (f" at line {cm.line + 1}, column {cm.column + 1})"
                                  if cm is not None else ")")
    return _squash(text)


def _os_line(exc: BaseException) -> str | None:
    """``cannot write/read <path>: <reason>`` of a file-system error naming a path."""
    if not isinstance(exc, OSError) or not getattr(exc, "filename", None):
        return None
    reason = exc.strerror or type(exc).__name__
    return _squash(f"cannot use {exc.filename}: {reason} (check hydra.run.dir, task.dest or the"
                   " path you gave)")


def one_line(exc: BaseException) -> str:
    """A one-line message for a user error from Hydra, OmegaConf, YAML, the file system or our
    validation."""
    from omegaconf.errors import ConfigKeyError, OmegaConfBaseException

    chain: list[BaseException] = []
    e: BaseException | None = exc
    while e is not None and e not in chain:
        chain.append(e)
        e = e.__cause__ or e.__context__
    for x in chain:
        text = _yaml_line(x) or _os_line(x)
        if text:
            return text
    omega = next((x for x in chain if isinstance(x, OmegaConfBaseException)), None)
    if omega is not None and getattr(omega, "full_key", None):
        full_key = str(omega.full_key)
        msg = str(getattr(omega, "msg", "") or omega).strip().splitlines()[0]
        for name, schema in SCHEMAS.items():
            msg = msg.replace(f"'{schema.__name__}'", f"'{name}'")
        msg = msg.replace("'ConfigSchema'", "the config")
        extra = _allowed_keys(full_key) if isinstance(omega, ConfigKeyError) or (
            "not in" in msg) else ""
        return _squash(f"{full_key}: {msg}{extra}")
    text = str(exc)
    override = next((x.override for x in chain
                     if isinstance(getattr(x, "override", None), str)), None)
    if override and override not in text:
        text = f"override '{override}': {text}"
    # Hydra's MissingConfigException lists the search path after the options: drop that part
    text = text.split("Config search path:")[0]
    return _squash(text)


def _squash(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    out = ""
    for ln in lines:
        if not out:
            out = ln
        elif out.endswith(":"):
            out += " " + ln
        else:
            out += ("; " if not out.endswith(";") else " ") + ln
    # "Available options in 'beam': ancf; hencky_chain" → commas
    out = re.sub(r"(Available options in '[^']+':) (.*)$",
                 lambda m: m.group(1) + " " + m.group(2).replace("; ", ", "), out)
    return out or "unknown error"


class _ArgumentError(Exception):
    pass


def check_flags(args: Sequence[str]) -> str | None:
    """Hydra's command-line flags parsed alone: None if fine, else argparse's message."""
    if "--version" in args:
        return None
    try:
        from hydra._internal.utils import get_args_parser
    except ImportError:  # pragma: no cover -- Hydra's internals moved: let Hydra parse
        return None
    parser = get_args_parser()

    def error(message: str) -> None:
        raise _ArgumentError(message)

    parser.error = error  # type: ignore[method-assign]
    try:
        parser.parse_args(list(args))
    except _ArgumentError as exc:
        return str(exc)
    return None


def version_line() -> str:
    """What ``--version`` prints: ours first, then the libraries a result depends on."""
    from importlib.metadata import PackageNotFoundError, version

    from .. import __version__

    def of(dist: str) -> str:
        try:
            return version(dist)
        except PackageNotFoundError:
            return "not installed"

    return (f"cbh_exu {__version__} (exudyn {of('exudyn')}, hydra-core {of('hydra-core')},"
            f" numpy {of('numpy')}, Python {sys.version.split()[0]})")


def _full_error() -> bool:
    """True when the user asked for full tracebacks (HYDRA_FULL_ERROR=1 before main())."""
    value = os.environ.get(_FULL_ERROR_ENV, os.environ.get("HYDRA_FULL_ERROR", ""))
    return value not in ("", "0")


def _is_user_error(exc: BaseException) -> bool:
    """Bad input: our validation, Hydra/OmegaConf, a malformed YAML file, a path that cannot be
    written (an OSError naming a file: unwritable hydra.run.dir or task.dest)."""
    import yaml
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    chain: list[BaseException] = []
    e: BaseException | None = exc
    while e is not None and e not in chain:
        chain.append(e)
        e = e.__cause__ or e.__context__
    return isinstance(exc, (ValueError, HydraException, OmegaConfBaseException)) or any(
        isinstance(x, yaml.YAMLError) or (isinstance(x, OSError) and getattr(x, "filename", None))
        for x in chain)


# ------------------------------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``python -m cbh_exu`` and the ``cbh_exu`` script; exits with the status."""
    import hydra

    args = rewrite_argv(sys.argv[1:] if argv is None else argv)
    if "--version" in args or "-V" in args:
        print(version_line())
        sys.exit(0)
    bad_flags = check_flags(args)
    if bad_flags:
        print(f"error: {bad_flags} (see: python -m cbh_exu --help)", file=sys.stderr)
        sys.exit(2)
    os.environ[_FULL_ERROR_ENV] = "1" if _full_error() else "0"  # also seen by launcher workers
    os.environ["HYDRA_FULL_ERROR"] = "1"  # let Hydra's errors reach us, we print them as one line
    register_configs()
    hydra_main = hydra.main(version_base="1.3", config_path=str(CONF_DIR),
                            config_name="config")(_job)
    _EXIT_CODES.clear()
    _INTERRUPTED.clear()
    _SWEEP_DIRS.clear()
    _CHECKED.clear()
    _ARGV[:] = list(sys.argv[1:] if argv is None else argv)
    _MAIN_PID[:] = [os.getpid()]
    sys.argv = [sys.argv[0], *args]
    try:
        hydra_main()
    except KeyboardInterrupt as exc:
        _tell(f"resume with: {_INTERRUPTED[-1]}" if _INTERRUPTED else "interrupted")
        codes = [c for c in _EXIT_CODES if c in INTERRUPTED_CODES]
        _exit(codes[-1] if codes else exit_code(exc))
    except BrokenPipeError:  # e.g. `python -m cbh_exu --help | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        _exit(1)
    except _Refused as refused:  # Precheck: nothing was written
        exc = refused.error
        disk = None if _full_error() else disk_problem(exc, resume=refused.resume)
        if disk:  # a full or read-only disk: status 1, as when met while working
            _tell(f"error: {disk}")
            _exit(1)
        if _full_error() or not _is_user_error(exc):
            raise exc from None
        _tell(f"error: {one_line(exc)}")
        _exit(2)
    except Exception as exc:
        if _full_error() or not _is_user_error(exc):
            raise
        print(f"error: {one_line(exc)}", file=sys.stderr)
        _exit(2)
    status = max(_EXIT_CODES, default=0)
    if status == INCOMPLETE and _SWEEP_DIRS:  # a multirun whose jobs lost points
        _tell(f"resume with: {resume_command(Path(_SWEEP_DIRS[-1]), multirun=True)}")
    _exit(status)


def _tell(text: str) -> None:
    """One line on stderr; a terminal that is gone (SIGHUP) does not change the exit status."""
    try:
        print(text, file=sys.stderr, flush=True)
    except OSError:
        pass


def _exit(status: int) -> NoReturn:
    """End the process with ``status``, quietly.

    The worker pools kept for a next study are ended here, not left to the interpreter's exit,
    where concurrent.futures' exit handler joins them inside ``threading._shutdown`` and a Ctrl-C
    prints a traceback (or one "Exception ignored" per finalizer it hits). While they end, a
    Ctrl-C kills their workers at once (their results were all delivered) instead of raising;
    after that, when this process is the CLI's own (not a test calling :func:`main`), Ctrl-C is
    ignored for the moment the interpreter takes to end.
    """
    pool = sys.modules.get("cbh_exu.studies.pool")
    if pool is not None:  # (no import just to end nothing)
        old = signal.signal(signal.SIGINT, lambda _s, _f: pool.kill_workers())
        try:
            pool.shutdown_pools()
        finally:
            signal.signal(signal.SIGINT, old)
    if getattr(sys.modules.get("__main__"), "main", None) is main:  # python -m cbh_exu, cbh_exu
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(status)
