"""The results store without a run: an older schema refused with its CSV kept, a point kept once
and a lost worker's marker replaced, a file that is not a database named, the success code of
every table. Sweeps into a store: tests/sim/test_store.py; several processes:
tests/system/test_store_processes.py."""

from __future__ import annotations

import csv
import re
import sqlite3
from pathlib import Path

import pytest

from cbh_exu.studies.store import DB_NAME, ResultsStore, StoreError
from cbh_exu.studies.sweep import read_table


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


# ------------------------------------------------------------------------------------------------
# a folder of an older store


def test_a_store_of_an_older_schema_is_refused_with_its_csv_kept(tmp_path):
    import json

    with ResultsStore(tmp_path, {"kind": "test"}, ["key"]) as st:
        st.add({"key": "a", "success": 1, "speed": 0.1}, "h")
        st.export_csv()
    con = sqlite3.connect(tmp_path / DB_NAME)
    con.execute("UPDATE study SET schema = 1")
    con.commit()
    con.close()
    with pytest.raises(StoreError, match="older cbh_exu.*schema 1.*results.csv stays readable"):
        ResultsStore(tmp_path, {"kind": "test"}, ["key"])
    assert read_table(tmp_path / "results.csv")[0]["speed"] == "0.1"
    assert json.loads(json.dumps(read_table(tmp_path / "results.csv")))  # still a plain table


# ------------------------------------------------------------------------------------------------
# the store alone


def test_store_keeps_a_point_once_and_replaces_a_lost_worker_marker(tmp_path):
    with ResultsStore(tmp_path, {"kind": "test"}, ["key", "eps", "reason"]) as st:
        assert st.add({"key": "a", "eps": 1.0, "reason": "worker error X"}, "h", final=False)
        assert st.finished() == {}
        assert st.add({"key": "a", "eps": 1.0, "reason": ""}, "h")
        assert not st.add({"key": "a", "eps": 1.0, "reason": "again"}, "h")
        assert st.finished()["a"]["reason"] == ""
        with pytest.raises(StoreError, match="another config"):
            st.finished({"a": "other hash"})
        st.export_csv()
    assert [r["key"] for r in csv_rows(tmp_path / "results.csv")] == ["a"]
    with pytest.raises(StoreError, match=r"kind: 'test' there, 'other' here"):
        ResultsStore(tmp_path, {"kind": "other"}, ["key"])


def test_a_file_that_is_not_a_database_is_named(tmp_path):
    (tmp_path / DB_NAME).write_bytes(b"not sqlite at all" * 100)
    with pytest.raises(StoreError, match=re.escape(str(tmp_path / DB_NAME))):
        ResultsStore(tmp_path, {"kind": "test"}, ["key"])


# ------------------------------------------------------------------------------------------------
# the success code of every table


def test_every_table_codes_success_as_1_0_minus_1(tmp_path):
    """The one CSV writer writes a metrics row's success flag as the tables' one code (issue 21:
    1/0/-1 in results and trials, True/False in the other tables before)."""
    from cbh_exu.evaluate import failed_metrics
    from cbh_exu.studies.store import read_csv, write_csv

    rows = [{"name": "hop", "ok": True, "success": True},
            {"name": "fell", "ok": True, "success": False, "fallen": True},
            {"name": "failed", **failed_metrics("solver diverged")},
            {"name": "coded", "success": -1}]  # already a code: unchanged
    path = write_csv(tmp_path / "t.csv", rows, ["name", "success"])
    assert [r["success"] for r in read_csv(path)] == ["1", "0", "-1", "-1"]
    assert [r["ok"] for r in read_csv(path)] == ["1", "1", "0", ""]
