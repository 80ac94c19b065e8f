"""The named models: how the one robot is computed (``model=report`` | ``model=converged``).

A model is a choice of beam model, element count and start — never of the robot: the design, the
foot, the head and the contact are the same in every model (the brief's "one physical robot").
The presets live here once; ``conf/model/<name>.yaml`` selects the same config-group options
(``conf/beam/``, ``conf/start/``), which ``tests/unit/test_config.py`` checks against these values.

- ``report``: the report's robot as the report computed it — its 16-element rigid chain, the
  stress-free start with the rotor commanded to full speed at t = 0 (chapter 4 reproduces
  bitwise as before these presets).
- ``converged``: the same robot computed so that refining the beam no longer moves the answer —
  the cheapest beam whose median speed over 4 rotor phases stays within 3 % of ANCF-32's on
  every design measured, a Hencky chain of 24 elements, and the physical start (static
  equilibrium on the ground, a 0.5 s spin-up); the measurements, the costs and the choice:
  bench/RESULTS.md, section "The converged model (issue 17)". The default of ``python -m
  cbh_exu``.

:data:`CONFIRMED_BY` names the model that confirms a study's recommended design: a study in the
report model is confirmed in the converged one; a study in the converged model by ``ancf16``,
the ANCF beam of 16 elements with the physical start (a different discretization of the same
continuum beam); the spatial robot's (a chain robot: no ANCF) by ``hencky48``, its Hencky chain
refined twice.
"""

from __future__ import annotations

from typing import Any

from .groups import BeamModel, HopperParams, Start

__all__ = ["CONFIRMED_BY", "DEFAULT_MODEL", "MODELS", "SPATIAL_CONFIRMED_BY", "apply_model",
           "confirming_model", "model_of"]

#: model name -> the groups it sets (group -> field -> value)
MODELS: dict[str, dict[str, dict[str, Any]]] = {
    "report": {"beam": {"kind": "rigid_chain", "n_elements": 16},
               "start": {"kind": "stress_free", "spin_up_time": 0.0}},
    "converged": {"beam": {"kind": "hencky_chain", "n_elements": 24},
                  "start": {"kind": "static", "spin_up_time": 0.5}},
    # the check of the converged model (not a config preset): ANCF-16 with the physical start
    "ancf16": {"beam": {"kind": "ancf", "n_elements": 16},
               "start": {"kind": "static", "spin_up_time": 0.5}},
    # the spatial robot's check of the converged model (its beam is a chain: no ANCF): the
    # Hencky chain refined twice, the physical start
    "hencky48": {"beam": {"kind": "hencky_chain", "n_elements": 48},
                 "start": {"kind": "static", "spin_up_time": 0.5}},
}
#: the presets of ``conf/model/`` (the others are checks)
PRESETS = ("report", "converged")
DEFAULT_MODEL = "converged"
#: a study's model -> the model that confirms its recommended design
CONFIRMED_BY: dict[str, str] = {"report": "converged", "converged": "ancf16",
                                "custom": "converged", "ancf16": "converged",
                                "hencky48": "converged"}
#: the spatial robot's (robot.kind=spatial, chain beams only): ANCF's place taken by hencky48
SPATIAL_CONFIRMED_BY: dict[str, str] = {**CONFIRMED_BY, "converged": "hencky48"}


def apply_model(p: HopperParams, name: str) -> HopperParams:
    """``p`` computed in model ``name``: its beam kind, element count and start replaced, the
    robot (design, foot, head, contact) and the numerics unchanged."""
    if name not in MODELS:
        raise ValueError(f"model '{name}' is unknown (allowed: {', '.join(MODELS)})")
    return p.replace(**MODELS[name])


def model_of(p: HopperParams) -> str:
    """The name of the model ``p`` is computed in, or ``"custom"`` (another beam or start)."""
    for name, groups in MODELS.items():
        if all(getattr(getattr(p, g), k) == v for g, fields in groups.items()
               for k, v in fields.items()):
            return name
    return "custom"


def confirming_model(p: HopperParams) -> str:
    """The model that confirms a design recommended by a study computed like ``p`` (the spatial
    robot's: :data:`SPATIAL_CONFIRMED_BY`, its beam being a chain)."""
    table = SPATIAL_CONFIRMED_BY if p.robot.kind == "spatial" else CONFIRMED_BY
    return table[model_of(p)]


# the presets name real fields
for _groups in MODELS.values():
    for _f in _groups["beam"]:
        assert _f in BeamModel.__dataclass_fields__, _f
    for _f in _groups["start"]:
        assert _f in Start.__dataclass_fields__, _f
