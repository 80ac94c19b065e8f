"""The results store across processes: nothing lost with several writers, nothing mixed. The
expected rows come from the sweep's ε values (written here); concurrent writers are separate
processes."""

from __future__ import annotations

import csv
import os
import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from support.processes import reap, start

from cbh_exu.studies.store import DB_NAME

ROOT = Path(__file__).resolve().parents[2]
ENV = {**{k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR",
                                                           "CBH_EXU_FULL_ERROR")},
       "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "CBH_PROGRESS": "0"}


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


# ------------------------------------------------------------------------------------------------
# several writers


WRITER = """
import sys
from cbh_exu.studies.store import ResultsStore
folder, lo, hi, name = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
with ResultsStore(folder, {"kind": "test"}, ["key", "eps", "writer"]) as st:
    for i in range(lo, hi):
        st.add({"key": f"{i:020x}", "eps": i, "writer": name}, "h")
        st.export_csv()
"""


@pytest.mark.slow
def test_two_processes_writing_one_store_keep_every_row_exactly_once(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path), lo, hi, name],
                              env=ENV, stderr=subprocess.PIPE, text=True)
             for lo, hi, name in (("0", "120", "a"), ("60", "180", "b"))]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    rows = csv_rows(tmp_path / "results.csv")
    assert sorted(int(r["eps"]) for r in rows) == list(range(180))
    with sqlite3.connect(tmp_path / DB_NAME) as con:
        assert con.execute("SELECT count(*), count(DISTINCT key) FROM points").fetchone() == (
            180, 180)
    assert not list(tmp_path.glob(".results.csv.*"))  # no temporary export left


@pytest.mark.slow
def test_two_sweeps_into_one_folder_at_once_store_every_point_once(tmp_path):
    run = tmp_path / "run"
    args = [sys.executable, "-m", "cbh_exu", "task=size", "n=11", "workers=1", "sim.t_end=0.5",
            "beam.n_elements=8", f"hydra.run.dir={run}"]
    procs = [start(args, cwd=tmp_path, env=ENV) for _ in range(2)]
    outs = [reap(p, 600) for p in procs]
    assert [o[0] for o in outs] == [0, 0], [o[2][-2000:] for o in outs]
    rows = csv_rows(run / "results.csv")
    np.testing.assert_allclose(sorted(float(r["eps"]) for r in rows), np.linspace(0.8, 1.2, 11))
    assert len({r["key"] for r in rows}) == 11
    computed = [int(re.search(r"\((\d+) computed", o[1]).group(1)) for o in outs]
    assert sum(computed) == 11, computed  # each finished point stored by one of them


# ------------------------------------------------------------------------------------------------
# another config


@pytest.mark.slow
def test_cli_refuses_to_resume_a_folder_of_another_config(tmp_path):
    run = tmp_path / "run"
    common = [sys.executable, "-m", "cbh_exu", "task=size", "eps=0.9", "beam.n_elements=8",
              f"hydra.run.dir={run}"]
    first = subprocess.run([*common, "sim.t_end=0.3"], env=ENV, cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    again = subprocess.run([*common, "sim.t_end=0.4"], env=ENV, cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 2
    lines = [ln for ln in again.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "sim.t_end" in lines[0], lines
    assert yaml.safe_load((run / "config.yaml").read_text())["sim"]["t_end"] == 0.3
