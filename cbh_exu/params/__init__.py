"""Typed, validated parameters of a curved-beam hopper simulation.

Every number here is in SI units. Each field carries its facts once, as dataclass field metadata
(:mod:`.facts`: unit, the report's symbol that maps the code to ``cbh-report.txt`` chapter 2,
Tables 2.1-2.5 and 4.1, a description, bounds); the Hydra schema, the validation, ``--help``, the
design files' comments and the FMU's variables read them there. Configs (Hydra, FMU parameters,
notebooks) are turned into these objects at the edge; the physics modules only ever see them.

- :mod:`.groups`: the frozen dataclasses ``Design``, ``Foot``, ``Head``, ``Contact``,
  ``BeamModel``, ``Sim``, ``Start``, ``Robot`` and ``HopperParams`` (defaults and facts);
- :mod:`.validation`: :func:`problems` (fmpy's style: a list of human-readable problems, empty when
  the parameters are fine; key by key, from the facts) and :func:`validate` (raises
  :class:`ParameterError` with all of them); the whole check of a robot (beam kinds, a robot
  that cannot be) is :mod:`cbh_exu.checks`;
- :mod:`.facts`: :class:`Fact`, :func:`param` and the views of the facts (``facts()``,
  ``help_table``).

Report ambiguities decided here
-------------------------------
- ``design.depth`` is the report's "depth of the beam shape a/2": the ellipse's horizontal
  semi-axis. ``design.height`` is the report's "height b": the full height of the beam shape, i.e.
  twice the ellipse's vertical semi-axis.
- Table 4.1's depth 0.15 m and height 0.3 m are rounded: ``current_param.m`` (appendix D.5.1)
  builds the shape from ``.3032/2``, so the defaults are depth 0.1516 m and height 0.3032 m (a
  semicircle of radius 0.1516 m). See README "Reading the report".
- The foot's pitch inertia is read in the report simulation's y-up frame (see :class:`Foot`).
- The head (the report's top element, carrying M_top) is a part of the design: the last of the
  ``design.head_n_chords`` = 16 equal chords of the centre curve, whatever the beam model
  (see :mod:`cbh_exu.beams.layout`).
- Table 2.5 prints k_z, d_z, k_xy, d_xy with rotational units ([Nm/rad], [Nm/(rad/s)]); they act on
  displacements, so they are read as N/m and N·s/m, per foot corner.
- The head mass M_top is distributed uniformly on the top beam element, in addition to that
  element's own beam mass (Table 2.4 gives it the inertia M_top·l_elem²/12 of that element).
"""

from __future__ import annotations

from .facts import FACT_KEY, Fact, fact, fact_of, field_facts, fmi_unit, param
from .groups import (
    CONTACT_BACKENDS,
    CONTACT_UPDATES,
    FOOT_INERTIA_MODELS,
    FORMULATIONS,
    GROUP_CLASSES,
    MATERIALS,
    ROBOT_KINDS,
    SHAPES,
    START_KINDS,
    BeamModel,
    Contact,
    Design,
    Foot,
    Head,
    HopperParams,
    Material,
    ParameterError,
    Robot,
    Sim,
    Start,
    parameter_facts,
    window_start,
)
from .validation import LATERAL_KEYS, problems, start_warnings, validate

__all__ = [
    "CONTACT_BACKENDS", "CONTACT_UPDATES", "FACT_KEY", "FOOT_INERTIA_MODELS",
    "FORMULATIONS", "GROUP_CLASSES", "LATERAL_KEYS", "MATERIALS", "ROBOT_KINDS", "SHAPES",
    "START_KINDS", "BeamModel", "Contact", "Design", "Fact", "Foot", "Head", "HopperParams",
    "Material", "ParameterError", "Robot", "Sim", "Start", "fact", "fact_of", "field_facts",
    "fmi_unit", "param", "parameter_facts", "problems", "start_warnings", "validate",
    "window_start",
]
