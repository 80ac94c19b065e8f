"""A chain beam registered in ``beams/registry.py`` alone is a beam kind everywhere.

ARCHITECTURE.md's "add a chain beam model" touches two files: the beam's module and its record
in :data:`cbh_exu.beams.registry.BEAMS`. Here a chain with every joint spring twice the report's
is registered at run time (monkeypatch) and then used by validation, both chain formulations, the
structure analyses and the fidelity study without any other change. Closed forms: the clamped
structure's linear stiffness is linear in the joint springs (gravity off, no contact), so it
doubles exactly, and every eigenfrequency grows by √2 (same masses, K → 2·K).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from cbh_exu.analysis import structure
from cbh_exu.beams import registry
from cbh_exu.beams.chain import ChainBeam, rigid_chain
from cbh_exu.checks import problems
from cbh_exu.params import HopperParams
from cbh_exu.robots.registry import build_robot, structure_class
from cbh_exu.studies import fidelity


def stiff_chain(p: HopperParams) -> ChainBeam:
    """The report's chain with every joint spring doubled."""
    beam = rigid_chain(p)
    return replace(beam, stiffness=2.0 * beam.stiffness)


@pytest.fixture
def registered(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setitem(registry.BEAMS, "stiff_chain", registry.BeamKind(chain=stiff_chain))
    return "stiff_chain"


BASE = HopperParams().replace(beam={"n_elements": 8})


def test_validation_and_both_formulations_accept_it(registered: str) -> None:
    p = BASE.replace(beam={"kind": registered})
    assert problems(p) == []
    assert registered in registry.beam_kinds() and registered in registry.beam_kinds_text()
    ref = rigid_chain(BASE).stiffness
    for formulation in ("tree", "bodies"):
        robot = build_robot(p.replace(beam={"formulation": formulation}))
        np.testing.assert_array_equal(robot.beam.stiffness, 2.0 * ref)


def test_unregistered_kind_is_refused_everywhere() -> None:
    p = BASE.replace(beam={"kind": "stiff_chain"})
    assert any("beam.kind" in msg for msg in problems(p))
    with pytest.raises(ValueError, match="beam.kind"):
        structure_class("stiff_chain")
    with pytest.raises(ValueError, match="task.stiff_n"):
        fidelity.model_list(stiff_n=[8])


@pytest.mark.parametrize("head", [False, True])
def test_structure_stiffness_doubles_and_frequencies_grow_by_sqrt2(registered: str,
                                                                   head: bool) -> None:
    p = BASE.replace(beam={"kind": registered})
    at = "head" if head else "beam_end"
    k_ref = structure.stiffness_matrix(BASE, at=at, head=head)
    k_new = structure.stiffness_matrix(p, at=at, head=head)
    np.testing.assert_allclose(k_new, 2.0 * k_ref, rtol=1e-8, atol=1e-9 * np.abs(k_ref).max())
    f_ref = structure.modes(BASE, 3, head=head).frequencies_hz
    f_new = structure.modes(p, 3, head=head).frequencies_hz
    np.testing.assert_allclose(f_new, math.sqrt(2.0) * f_ref, rtol=1e-8)
    assert structure.clamped(p, head=head).end_node == structure.clamped(BASE, head=head).end_node


def test_fidelity_study_includes_it(registered: str) -> None:
    assert fidelity.count_key(registered) == "stiff_n"
    assert fidelity.default_counts(registered) == registry.CHAIN_COUNTS
    models = fidelity.model_list((8,), (), (), stiff_n=(8,))
    assert models == [("rigid_chain", 8), ("stiff_chain", 8)]  # the registry's order
    with pytest.raises(ValueError, match="task.stiff_n: stiff_chain with N = 7"):
        fidelity.check_settings(BASE, [8], [], [], stiff_n=[7])  # the chains' even N on ellipses
    rows = fidelity.compare(BASE, (8,), (), (), simulate_runs=False, stiff_n=(8,))
    assert [r["model"] for r in rows] == ["rigid_chain", "stiff_chain"]
    assert rows[1]["k_zz"] == pytest.approx(2.0 * rows[0]["k_zz"], rel=1e-8)
    fig = fidelity.figures(rows)["success"]
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == [
        "rigid chain (the report's)", "stiff_chain"]  # unlabelled kinds go by their name
    colours = {fidelity.model_style(k)[0] for k in registry.beam_kinds()}
    assert len(colours) == len(registry.beam_kinds()) and "C3" not in colours  # C3 marks failures


def test_two_kinds_with_one_fidelity_task_key_are_refused_by_name(monkeypatch) -> None:
    monkeypatch.setitem(registry.BEAMS, "rigid_stiff",
                        registry.BeamKind(chain=stiff_chain))  # rigid_n is taken
    with pytest.raises(ValueError, match="rigid_chain and rigid_stiff share .*task.rigid_n"):
        fidelity.count_keys()


def test_a_constrained_kind_is_named_in_the_registry_alone(monkeypatch) -> None:
    """Validation asks the registry which kinds carry index-3 constraints (ρ∞ = 1 refused)."""
    shell = registry.BeamKind("shell", robot="robots.ancf:AncfRobot")
    monkeypatch.setitem(registry.BEAMS, "shell", shell)
    p = BASE.replace(beam={"kind": "shell"}, sim={"spectral_radius": 1.0})
    assert not [m for m in problems(p) if "spectral_radius" in m]
    monkeypatch.setitem(registry.BEAMS, "shell", replace(shell, constrained=True))
    (msg,) = [m for m in problems(p) if "spectral_radius" in m]
    assert "beam=shell" in msg and "beam=ancf" in msg
