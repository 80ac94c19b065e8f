"""Every notebook in notebooks/ runs top to bottom (quick mode: CBH_QUICK=1), so none can rot;
and the notebooks' result tables have rows (each notebook is executed once per session)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # every notebook runs end to end in a kernel

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NB_DIR = Path(__file__).resolve().parents[2] / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("*.ipynb"))
_EXECUTED: dict[Path, object] = {}


@pytest.fixture(scope="session")
def executed(tmp_path_factory: pytest.TempPathFactory):
    """``executed(path)``: the notebook run in quick mode in a fresh folder (cached)."""

    def run(path: Path):
        if path not in _EXECUTED:
            nb = nbformat.read(path, as_version=4)
            with pytest.MonkeyPatch.context() as mp:
                mp.setenv("CBH_QUICK", os.environ.get("CBH_QUICK", "1"))
                mp.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend shows figures
                client = nbclient.NotebookClient(
                    nb, timeout=900, kernel_name="python3",
                    resources={"metadata": {"path": str(tmp_path_factory.mktemp(path.stem))}})
                client.execute()
            _EXECUTED[path] = nb
        return _EXECUTED[path]

    return run


def stream_text(nb) -> list[str]:
    """The printed non-blank lines of every code cell, in order."""
    return [line for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
            if o.get("output_type") == "stream" for line in o["text"].splitlines()
            if line.strip()]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path: Path, executed) -> None:
    nb = executed(path)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    warned = [o["text"] for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "stream" and "TqdmWarning" in o["text"]]
    assert not warned  # progress bars: the console bar where ipywidgets is missing (issue 21)
    if "plt." in "".join(c.source for c in nb.cells if c.cell_type == "code"):
        kinds = {o.get("output_type") for c in nb.cells if c.cell_type == "code"
                 for o in c.get("outputs", [])}
        assert "display_data" in kinds  # its figures were drawn


def test_optimization_notebook_prints_the_initial_to_final_table(executed) -> None:
    # optimize_summary.csv has no `key` column; read as a sweep table it once gave no rows
    lines = stream_text(executed(NB_DIR / "optimization.ipynb"))
    head = next(i for i, s in enumerate(lines) if s.split()[:4] == ["quantity", "initial",
                                                                     "final", "ratio"])
    rows = {s.split()[0]: s.split()[1:] for s in lines[head + 1:head + 8]}
    for q in ("design.depth", "design.height", "design.thickness", "design.width",
              "design.omega", "design.offset_angle", "speed"):
        assert q in rows and len(rows[q]) == 3, (q, lines[head:head + 8])
        float(rows[q][0]), float(rows[q][1])  # numbers, not placeholders
    assert float(rows["design.depth"][0]) == pytest.approx(0.1516)  # Table 4.1 (current_param.m)


def test_report_reproduction_gives_a_verdict_per_statement(executed) -> None:
    lines = stream_text(executed(NB_DIR / "report_reproduction.ipynb"))
    verdicts = [s for s in lines if s.split()[:1] in (["agrees"], ["differs"])]
    topics = ("Table 4.1", "rotor speed", "stiffness", "initial size", "slender shape",
              "too slender", "rotor period")
    for t in topics:
        assert any(t in s for s in verdicts), (t, verdicts)
    assert len(verdicts) == len(topics)


def test_spatial_notebook_turns_and_measures_its_heading_sensitivity(executed) -> None:
    """notebooks/spatial.ipynb: the straight design has no heading drift, the turning one turns
    clockwise (a rotor to the left), and the sensitivity to the offset is negative and mirror
    symmetric."""
    lines = stream_text(executed(NB_DIR / "spatial.ipynb"))
    straight = next(s for s in lines if s.startswith("straight (d = 0):"))
    assert "heading +0.0000 rad/m" in straight and "upright" in straight
    radius = next(s for s in lines if s.startswith("turning radius R ="))
    assert float(radius.split()[4]) > 0 and "turns clockwise" in radius
    sens = next(s for s in lines if s.startswith("heading sensitivity:"))
    assert float(sens.split()[2]) < 0
    assert abs(float(sens.split("=")[-1].split()[0])) < 1e-6  # k(+d) + k(-d)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_speaks_of_the_product_alone(path: Path) -> None:
    # issue 21: no "our copy" of the report, no "withheld" numbers, no "ours" beside the report's
    text = " ".join(c.source for c in nbformat.read(path, as_version=4).cells).lower()
    for word in ("our copy", "withheld", " ours", "copy of the report"):
        assert word not in text, (path.name, word)


def test_report_reproduction_runs_the_procedure_in_both_models(executed) -> None:
    # issue 17.4: the report's procedure in model=report and model=converged, stage by stage,
    # each final design confirmed in its confirming model
    lines = stream_text(executed(NB_DIR / "report_reproduction.ipynb"))
    head = next(i for i, s in enumerate(lines) if s.split("|")[0].split() == ["stage"]
                and s.count("best eps") == 2)
    rows = {s.split("|")[0].strip(): s.split("|")[1:] for s in lines[head + 1:head + 6]}
    assert list(rows) == ["initial", "frequency", "stiffness", "size", "shape"], rows
    for name, cells in rows.items():
        assert len(cells) == 2, (name, cells)
        for cell in cells:  # best eps, median speed [m/s], 1:1 share, taken
            eps, speed, share, taken = cell.split()
            float(eps), float(speed), float(share)
            assert taken in ("yes", "no")
    notes = [s for s in lines if "in model=" in s and "CONFIRMED" in s.upper()
             and s.lstrip().upper().startswith(("CONFIRMED", "NOT CONFIRMED"))]
    assert any("model=converged" in s.split(":")[0] for s in notes), notes  # the report's design
    assert any("model=ancf16" in s.split(":")[0] for s in notes), notes  # the converged one's
    assert sum(s.startswith("answer") for s in lines) == 1
