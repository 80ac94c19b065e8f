"""Nothing lost, round two (issue 19): a crashed worker, a full or read-only disk, the size of a
run, the resume command's quoting, the refused folders, SIGHUP and Ctrl-C at exit.

Every check runs the CLI as a user does (a subprocess; a crash, a file-size limit and a signal
come from outside the package: ``os.kill`` in a test hook, ``ulimit -f`` in bash, ``kill``), and
reads the outcome from the files and the process table, not from the code under test. In
process: tests/unit/test_reliability_limits.py, tests/sim/test_reliability_summaries.py.
"""

from __future__ import annotations

import csv
import os
import shlex
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import yaml
from support.processes import HAVE_PROC, kill_session, reap, session_members, start, wait_for

from cbh_exu.app import cli

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = str(Path(sys.executable).parent)
ENV = {**{k: v for k, v in os.environ.items()
          if k not in ("HYDRA_FULL_ERROR", "CBH_EXU_FULL_ERROR", "CBH_ALLOW_LARGE")},
       "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "CBH_PROGRESS": "0",
       "PATH": f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}"}  # `python` of the venv
WAIT = 300.0
QUICK = ("sim.t_end=0.3", "beam.n_elements=8")


def cli_args(*args: str) -> list[str]:
    return [sys.executable, "-m", "cbh_exu", *args]


def run(*args: str, cwd: Path, env: dict[str, str] | None = None,
        shell_prefix: str = "") -> subprocess.CompletedProcess:
    """The CLI in a subprocess (``shell_prefix``: bash commands before it, e.g. ``ulimit``)."""
    cmd = cli_args(*args)
    if shell_prefix:
        cmd = ["bash", "-c", f"{shell_prefix}; exec {shlex.join(cmd)}"]
    return subprocess.run(cmd, cwd=cwd, env=env or ENV, capture_output=True, text=True,
                          timeout=WAIT)


def stored(folder: Path) -> list[dict]:
    """The rows of a run folder's results.db, read with sqlite3 itself (not the store; a
    read-write connection: a read-only one of a WAL database leaves its -wal/-shm behind)."""
    import json

    db = folder / "results.db"
    if not db.exists():
        return []
    con = sqlite3.connect(db, timeout=60)
    try:
        return [json.loads(t) for (t,) in con.execute("SELECT row FROM points WHERE final = 1")]
    except sqlite3.OperationalError:  # its tables are being made
        return []
    finally:
        con.close()


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("error: ")]


def resume_line(stderr: str) -> str:
    said = [ln for ln in stderr.splitlines() if ln.startswith("resume with: ")]
    assert len(said) == 1, stderr
    return said[0].removeprefix("resume with: ")


def in_bash(command: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    """A printed command pasted into bash."""
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=WAIT)


# ------------------------------------------------------------------------------------------------
# one crashed worker (case 3); the folder's name needs quoting (case 8)

#: a sitecustomize module (on the subprocesses' PYTHONPATH, so the spawned workers load it too):
#: a pool worker that evaluates the design of depth CBH_TEST_CRASH_DEPTH [m] kills itself
CRASH_HOOK = '''
import os
if os.environ.get("CBH_TEST_CRASH_LOG"):
    import multiprocessing
    import signal
    import cbh_exu.evaluate as _ev
    _real = _ev.evaluate

    def evaluate(p, robust=None, **kw):
        if multiprocessing.parent_process() is not None:  # in a pool worker
            crash = os.environ.get("CBH_TEST_CRASH_DEPTH")
            hit = crash is not None and abs(p.design.depth - float(crash)) < 1e-12
            with open(os.environ["CBH_TEST_CRASH_LOG"], "a") as fh:
                fh.write(f"{os.getpid()} {p.design.depth!r} {'crash' if hit else 'ok'}\\n")
            if hit:
                os.kill(os.getpid(), signal.SIGKILL)
        return _real(p, robust, **kw)

    _ev.evaluate = evaluate
'''
#: a run folder whose name Hydra's override grammar and bash both need quoted
ODD_NAME = "ä b,=[$x"


@pytest.mark.slow
def test_a_crashed_worker_loses_its_point_only_and_the_printed_resume_computes_just_it(tmp_path):
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(CRASH_HOOK)
    attempts = tmp_path / "attempts.txt"
    folder = tmp_path / ODD_NAME
    depth0 = 0.1516  # Table 4.1; task=size scales it by eps: eps = 1.0 is the crashing point
    env = {**ENV, "PYTHONPATH": f"{hook}{os.pathsep}{ROOT}", "CBH_TEST_CRASH_LOG": str(attempts),
           "CBH_TEST_CRASH_DEPTH": repr(depth0)}
    res = run("task=size", "eps=[0.9,1.0,1.1]", *QUICK, "workers=2",
              f"hydra.run.dir='{folder}'", cwd=tmp_path, env=env)
    assert res.returncode == 3, res.stderr
    assert "Traceback" not in res.stderr
    assert "1 point(s) LOST with their workers" in res.stdout, res.stdout
    log = attempts.read_text().splitlines()
    crashes = [ln for ln in log if ln.endswith(" crash")]
    assert len(crashes) == 2, log  # the first attempt and the retry alone, in another worker
    assert crashes[0].split()[0] != crashes[1].split()[0]
    rows = stored(folder)
    assert sorted(round(r["eps"], 9) for r in rows) == [0.9, 1.1], rows  # the neighbours
    assert all(r["success"] in (0, 1) for r in rows)  # ran (not stored as failed)
    assert len(csv_rows(folder / "results.csv")) == 2

    # the printed command, pasted into bash, resumes this folder and tries only the lost point
    command = resume_line(res.stderr)
    attempts.write_text("")
    again = in_bash(command, tmp_path, env)
    assert again.returncode == 3, again.stderr
    tried = attempts.read_text().splitlines()
    assert tried and all(float(ln.split()[1]) == pytest.approx(depth0) for ln in tried), tried
    assert "(0 computed" in again.stdout and len(stored(folder)) == 2
    # with the crash gone the same command computes it, and nothing else
    fixed = {k: v for k, v in env.items() if k != "CBH_TEST_CRASH_DEPTH"}
    attempts.write_text("")
    done = in_bash(command, tmp_path, fixed)
    assert done.returncode == 0, done.stderr
    assert "(1 computed" in done.stdout, done.stdout
    assert [float(ln.split()[1]) for ln in attempts.read_text().splitlines()] == [
        pytest.approx(depth0)]
    assert sorted(round(r["eps"], 9) for r in stored(folder)) == [0.9, 1.0, 1.1]
    assert [p.name for p in tmp_path.iterdir() if p.is_dir()].count(ODD_NAME) == 1


# ------------------------------------------------------------------------------------------------
# the resume command's quoting (case 8)


@pytest.mark.slow
@pytest.mark.parametrize("name", [ODD_NAME, "it's", 'a"b', "${oops}", "x\\y\\", "tab\there",
                                  "a b/ c", "2026-12-19/10-00-00"])
def test_the_resume_command_runs_in_bash_and_names_the_folder_exactly(tmp_path, name, monkeypatch):
    folder = tmp_path / name
    monkeypatch.setattr(cli, "_ARGV", ["task=size", "eps=0.8,1.2", "hydra.run.dir=elsewhere"])
    command = cli.resume_command(folder)
    assert "elsewhere" not in command
    # Hydra reads the command's folder back as this very path (what the run would use)
    res = in_bash(f"{command} --cfg hydra --resolve --package hydra.run", tmp_path, ENV)
    assert res.returncode == 0, res.stderr
    assert yaml.safe_load(res.stdout)["dir"] == str(folder.resolve())


# ------------------------------------------------------------------------------------------------
# a full disk, a file-size limit, a read-only store (case 5)


def one_disk_line(res: subprocess.CompletedProcess, *words: str) -> str:
    assert res.returncode == 1, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr and "Logging error" not in res.stderr, res.stderr
    lines = error_lines(res.stderr)
    assert len(lines) == 1, res.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@pytest.mark.slow
def test_a_file_size_limit_mid_sweep_is_one_line_with_the_resume_command(tmp_path):
    folder = tmp_path / "run"
    args = ("task=size", "n=30", *QUICK, "workers=2", f"hydra.run.dir={folder}")
    # 60 KiB: the store's journal reaches it after a few points
    res = run(*args, cwd=tmp_path, shell_prefix="ulimit -f 60")
    line = one_disk_line(res, "file-size limit", "finished results are kept",
                         "resume with: python -m cbh_exu")
    kept = stored(folder)
    assert 1 <= len(kept) < 30, kept
    # a limit below the healthy database: the disk is named, not the file ("not readable")
    again = run(*args, cwd=tmp_path, shell_prefix="ulimit -f 20")
    line = one_disk_line(again, "file-size limit", "results.db")
    assert "readable" not in line and "move it away" not in line
    assert len(stored(folder)) == len(kept)
    # without a limit, the printed command computes the rest
    done = in_bash(line.split("resume with: ")[1], tmp_path, ENV)
    assert done.returncode == 0, done.stderr
    assert f"({30 - len(kept)} computed" in done.stdout
    assert len(stored(folder)) == 30


def _without_override() -> None:
    """preexec_fn: root without the right to write what it may not (Linux: CAP_DAC_OVERRIDE and
    CAP_DAC_READ_SEARCH dropped from the bounding set; the files' modes then apply to it)."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
        if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def _unprivileged(env: dict[str, str], cwd: Path) -> dict | None:
    """subprocess.run arguments that run a command without root's right to write anything, or
    None when that cannot be had here (then the test is skipped)."""
    if os.geteuid() != 0:
        return {"env": env, "cwd": cwd}
    probe = Path(cwd) / "probe"
    probe.write_text("")
    probe.chmod(0o444)
    try:
        res = subprocess.run([sys.executable, "-c", f"open({str(probe)!r}, 'a')"], env=env,
                             cwd=cwd, preexec_fn=_without_override, capture_output=True,
                             timeout=120)
    except OSError:
        return None
    finally:
        probe.unlink()
    return {"env": env, "cwd": cwd, "preexec_fn": _without_override} if res.returncode \
        else None


@pytest.mark.slow
@pytest.mark.parametrize("what", ["results.db", "folder"])
def test_a_read_only_store_is_refused_before_anything_is_computed(what):
    base = Path(tempfile.mkdtemp(prefix="cbh_ro_"))  # readable by everyone (not tmp_path)
    try:
        base.chmod(0o755)
        folder = base / "run"
        args = ("task=size", "n=2", *QUICK, "workers=1", f"hydra.run.dir={folder}")
        assert run(*args, cwd=base).returncode == 0
        before = {p.name: p.stat().st_mtime_ns for p in folder.rglob("*")}
        env = {**ENV, "MPLCONFIGDIR": str(base / "mpl"), "HOME": str(base)}
        if what == "results.db":  # the folder is writable, the database is not
            for p in [folder, *folder.rglob("*")]:
                p.chmod(0o777 if p.is_dir() else 0o666)
            (folder / "results.db").chmod(0o444)
        else:
            for p in [folder, *folder.rglob("*")]:
                p.chmod(0o555 if p.is_dir() else 0o444)
        how = _unprivileged(env, base)
        if how is None:
            pytest.skip("cannot run a process without root's right to write here")
        res = subprocess.run(cli_args("task=size", "n=4", *QUICK, "workers=1",
                                      f"hydra.run.dir={folder}"), capture_output=True, text=True,
                             timeout=WAIT, **how)
        line = one_disk_line(res, "permission denied", "resume with:")
        assert str(folder) in line
        assert "to compute" not in res.stderr  # refused before the sweep planned a point
        assert len(stored(folder)) == 2
        assert {p.name: p.stat().st_mtime_ns for p in folder.rglob("*")} == before
    finally:
        for p in [base, *base.rglob("*")]:
            p.chmod(0o700)
        shutil.rmtree(base, ignore_errors=True)


# ------------------------------------------------------------------------------------------------
# the size of a run or study (case 6)

SIZE = {
    "points": (["task=size", "n=1000000000"], ["n,", "10000", "CBH_ALLOW_LARGE=1"]),
    "a million points": (["task=size", "n=1000000"], ["1000000 points", "10000"]),
    "explicit points": (["task=size", "task.n_points=20000"], ["task.n_points", "10000"]),
    "steps": (["sim.dt=1e-12", "sim.t_end=2", "sim.record_every=1000000000"],
              ["sim.t_end / sim.dt", "2e+12", "1e+07", "CBH_ALLOW_LARGE=1"]),
    "elements": (["beam.n_elements=20000"], ["beam.n_elements", "1024", "CBH_ALLOW_LARGE=1"]),
    "search trials": (["task=search", "task.n_trials=1000000"], ["task.n_trials", "10000"]),
    "sobol": (["task=sobol", "task.n_base=100000"], ["task.n_base", "10000"]),
    "robust starts": (["task=robustness", "task.n_phases=100000"], ["task.n_phases", "10000"]),
    "sensitivity of an endless run": (["task=sensitivity", "sim.t_end=1e9"], ["sim.t_end"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SIZE))
def test_a_run_or_study_too_large_to_be_meant_is_refused_in_one_line(tmp_path, name):
    args, words = SIZE[name]
    # 2 GB of address space: a run this size fits, planning 1e9 points (7.45 GiB) would not
    res = run(*args, cwd=tmp_path, shell_prefix="ulimit -v 2000000")
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not (tmp_path / "outputs").exists()  # refused before Hydra made a folder


@pytest.mark.slow
def test_workers_beyond_the_cores_are_capped_with_one_note_on_the_console(tmp_path):
    # task=optimize maps a sweep per stage: the note is said once all the same
    res = run("task=optimize", "task.stages=[frequency]", "task.rounds=2", "n=2", *QUICK,
              "workers=1000", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    notes = [ln for ln in res.stderr.splitlines() if "workers=1000 capped at the" in ln]
    assert len(notes) == 1, res.stderr
    assert notes[0].startswith("[INFO] cbh_exu.studies.pool: ")


# ------------------------------------------------------------------------------------------------
# SIGHUP, Ctrl-C at exit (case 10)


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_PROC, reason="reads the process table in /proc (Linux)")
def test_sighup_ends_a_sweep_with_its_message_and_resume_command(tmp_path):
    folder = tmp_path / "run"
    proc = start(cli_args("task=size", "n=12", "sim.t_end=3", "workers=2",
                          f"hydra.run.dir={folder}"), cwd=tmp_path, env=ENV)
    try:
        assert wait_for(lambda: len(stored(folder)) >= 1, WAIT)
        os.kill(proc.pid, signal.SIGHUP)
        code, _, err = reap(proc, 120)
        gone = wait_for(lambda: not session_members(proc.pid), 30)
    finally:
        kill_session(proc.pid)
    assert code == 129, err
    assert "sweep interrupted; finished results are kept" in err
    assert "Traceback" not in err and gone
    command = resume_line(err)
    assert f"hydra.run.dir={folder}" in command
    assert 1 <= len(stored(folder)) < 12


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_PROC, reason="reads the process table in /proc (Linux)")
def test_ctrl_c_while_the_process_ends_is_quiet(tmp_path):
    folder = tmp_path / "run"
    proc = start(cli_args("task=size", "n=4", *QUICK, "workers=2", f"hydra.run.dir={folder}"),
                 cwd=tmp_path, env=ENV)
    log = folder / "cbh_exu.log"
    try:
        # the summary is in the log (flushed per line): the process is about to end
        assert wait_for(lambda: log.exists() and "results in" in log.read_text(), WAIT)
        sent = 0
        while proc.poll() is None and sent < 400:  # Ctrl-C again and again while it ends
            try:
                os.killpg(proc.pid, signal.SIGINT)
            except ProcessLookupError:
                break
            sent += 1
            time.sleep(0.01)
        code, _, err = reap(proc, 60)
    finally:
        kill_session(proc.pid)
    assert "Traceback" not in err, err
    assert code in (0, 130), err


# ------------------------------------------------------------------------------------------------
# a folder belongs to one task and config (case 2); a refused run writes nothing (issue 21)


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file under ``folder``: its bytes and modification time [ns]."""
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_other_tasks_and_configs_are_refused_in_a_sweeps_folder_before_anything_is_written(
        tmp_path):
    folder = tmp_path / "sweep"
    first = run("task=size", "eps=[0.9,1.0,1.1]", *QUICK, "workers=1",
                f"hydra.run.dir={folder}", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    before = snapshot(folder)
    for name in (".hydra/config.yaml", ".hydra/overrides.yaml", "cbh_exu.log", "config.yaml",
                 "best_design.yaml", "conf/design/best.yaml", "results.db"):
        assert name in before, name
    others = {
        "search": (["task=search", "task.n_trials=2"], "belongs to task=size"),
        "a plain run": ([], "belongs to task=size"),
        "robustness": (["task=robustness", "task.n_phases=2"], "belongs to task=size"),
        "another sweep": (["task=shape", "eps=0.9"], "belongs to task=size"),
        "a continuation": (["task=frequency", "continuation=up", "eps=19"], "belongs to"),
        "another design": (["task=size", "eps=0.9", "design.omega=20"],
                           "design.omega: 19.45 there, 20"),
        "another K": (["task=size", "eps=0.9", "robust=2"], "robust"),
    }
    results = {}
    for what, (args, _) in others.items():
        results[what] = run(*args, *QUICK, f"hydra.run.dir={folder}", cwd=tmp_path)
    for what, (_, words) in others.items():
        res = results[what]
        assert res.returncode == 2, (what, res.stderr)
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), (what, res.stderr)
        assert words in lines[0] and "hydra.run.dir" in lines[0], (what, lines[0])
    assert snapshot(folder) == before  # not one byte, not one time stamp (.hydra/ included)
    # the same sweep with more points resumes there
    more = run("task=size", "eps=[0.9,1.0,1.1,1.2]", *QUICK, "workers=2",
               f"hydra.run.dir={folder}", cwd=tmp_path)
    assert more.returncode == 0, more.stderr
    assert "(1 computed" in more.stdout


@pytest.mark.slow
def test_a_plain_run_is_refused_in_the_folder_of_another_plain_run(tmp_path):
    folder = tmp_path / "run"
    assert run("sim.t_end=0.1", f"hydra.run.dir={folder}", cwd=tmp_path).returncode == 0
    before = snapshot(folder)
    res = run("sim.t_end=0.2", f"hydra.run.dir={folder}", cwd=tmp_path)
    assert res.returncode == 2 and "sim.t_end: 0.1 there, 0.2 here" in res.stderr, res.stderr
    assert snapshot(folder) == before
    again = run("sim.t_end=0.1", "workers=3", f"hydra.run.dir={folder}", cwd=tmp_path)
    assert again.returncode == 0, again.stderr  # the same run (workers do not change it)


@pytest.mark.slow
def test_refused_runs_started_in_the_same_second_leave_no_folder(tmp_path):
    """Hydra's default folder outputs/DATE/TIME is shared by runs started in the same second; a
    refused run never makes it (issue 21; removing it afterwards raced with the other run)."""
    from concurrent.futures import ThreadPoolExecutor

    bad = [["sim.t_end=-1"], ["beam.n_elements=15"], ["task=size", "eps=-1"],
           ["task=size", "n=1000000000"], ["task=robustness", "task.n_phases=0"],
           ["task=search", "task.sampler=nope"], ["task=fidelity", "task.rigid_n=[7]"],
           ["task=sobol", "task.n_base=1"], ["task=compare_methods", "task.seeds=[]"],
           ["task=fmu", "task.fmi=4"], ["task=frequency", "continuation=sideways"],
           ["task=optimize", "eps=1"], ["sim.dt=1e-12"], ["design.omega=2000"]]
    with ThreadPoolExecutor(max_workers=len(bad)) as ex:
        results = list(ex.map(lambda a: run(*a, cwd=tmp_path), bad))
    for args, res in zip(bad, results, strict=True):
        assert res.returncode == 2, (args, res.stderr)
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), (args, res.stderr)
    assert not (tmp_path / "outputs").exists(), list((tmp_path / "outputs").rglob("*"))
