"""A fingerprint of the physics: hashes of short runs of every formulation and option.

A refactoring that must not change the physics is checked by running this on both checkouts
(same machine, same packages) and comparing the output line by line::

    PYTHONPATH=/path/to/old/checkout python bench/physics_fingerprint.py > old.txt
    python bench/physics_fingerprint.py > new.txt && diff old.txt new.txt

Each line: case, ok, steps, the first 16 hex digits of the SHA-256 of the trajectory (t, q, qt,
contact forces and states) of a 1.5 s run of Table 4.1. Not a test: the digits depend on the
machine's floating-point rounding (bench/RESULTS.md).
"""
from __future__ import annotations

import hashlib

import numpy as np

from cbh_exu.params import HopperParams
from cbh_exu.simulation import simulate

cases = {
    "rigid_bodies": {}, "rigid_tree": {"beam": {"formulation": "tree"}},
    "hencky_bodies": {"beam": {"kind": "hencky_chain"}},
    "ancf8": {"beam": {"kind": "ancf", "n_elements": 8}},
    "symbolic": {"contact": {"backend": "symbolic"}},
    "step": {"sim": {"contact_update": "step"}},
}
for name, chg in cases.items():
    p = HopperParams().replace(**{**chg, "sim": {**chg.get("sim", {}), "t_end": 1.5}})
    r = simulate(p)
    h = hashlib.sha256()
    tr = r.trajectory
    for a in (tr.t, tr.q, tr.qt, tr.contact_fx, tr.contact_fz, tr.contact_state):
        h.update(np.ascontiguousarray(a).tobytes())
    print(name, r.ok, r.steps, h.hexdigest()[:16])
