"""FMI 2.0 co-simulation slave of the curved-beam hopper (pythonfmu).

Built by :mod:`cbh_exu.fmu_build` (``python -m cbh_exu task=fmu``), which ships this file, the
``cbh_exu`` package, ``requirements.txt`` and ``defaults.json`` (the parameters of the config the
FMU was built from) in the FMU's resources. Every scalar field of the parameter groups design,
foot, head, contact, beam and sim is a parameter named ``group.field``; the model is built in
``exit_initialization_mode`` from the values the importer set, and driven by
:class:`cbh_exu.stepper.Stepper`. See fmu/README.md.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import fields
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

_HERE = Path(__file__).resolve().parent
if (_HERE / "cbh_exu").is_dir() and str(_HERE) not in sys.path:
    sys.path.insert(0, str(_HERE))  # the cbh_exu package shipped in the FMU's resources

from cbh_exu.fmu_build import (  # noqa: E402 -- needs the path above
    GROUPS,
    OPTIONAL_FLOATS,
    OUTPUT_UNITS,
    PARAMETER_INFO,
    STRUCTURAL,
)
from cbh_exu.params import HopperParams, problems  # noqa: E402

_INITIAL_CACHE: dict[str, dict[str, float]] = {}


def _initial_outputs(p: HopperParams) -> dict[str, float]:
    key = json.dumps(p.to_dict(), sort_keys=True)
    if key not in _INITIAL_CACHE:
        from cbh_exu.stepper import Stepper

        st = Stepper(p, record=False).initialize()
        _INITIAL_CACHE[key] = st.outputs()
        st.close()
    return _INITIAL_CACHE[key]


class CurvedBeamHopper(Fmi2Slave):
    """Curved-beam hopper (planar, Exudyn): input omega_command, outputs foot/head/rotor/contact."""

    author = "cbh_exu"
    description = ("Curved-beam hopper robot (Exudyn multibody model): commanded rotor speed in,"
                   " foot, head, rotor and ground-contact outputs")
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        res = Path(self.resources) if self.resources else _HERE
        path = res / "defaults.json"
        data = json.loads(path.read_text()) if path.is_file() else HopperParams().to_dict()
        self._base = HopperParams.from_dict(data)
        self._values: dict[str, object] = {}
        for group in GROUPS:
            sub = getattr(self._base, group)
            for f in fields(sub):
                key = f"{group}.{f.name}"
                if key not in PARAMETER_INFO:
                    continue
                value = getattr(sub, f.name)
                if key in OPTIONAL_FLOATS and value is None:
                    value = 0.0
                self._values[key] = value
                self._register_parameter(key, value)
        self._n_points = int(self._base.contact.points)
        self._omega_input = float(self._base.design.omega)
        self._omega_input_set = False
        self.register_variable(Real(
            "omega_command", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
            start=self._omega_input, getter=lambda: self._omega_input, setter=self._set_omega,
            description="commanded rotor speed omega_des [rad/s] (magnitude; head.direction sets"
                        " the sense); until set, design.omega"))
        from cbh_exu.stepper import OUTPUT_NAMES, contact_output_names

        self._out: dict[str, float] = {}
        names = list(OUTPUT_NAMES) + contact_output_names(self._n_points)
        initial = _initial_outputs(self._base)  # the outputs at t = 0 of the built defaults
        for name in names:
            self._out[name] = int(initial[name]) if name.endswith("_state") else initial[name]
            unit, desc = OUTPUT_UNITS[name.split("_", 1)[1] if name.startswith("contact") else
                                      name]
            if name.startswith("contact"):
                desc = f"contact point {name[7]} (0 = back): {desc}"
            cls = Integer if name.endswith("_state") else Real
            var = Fmi2Variability.discrete if cls is Integer else Fmi2Variability.continuous
            self.register_variable(cls(
                name, causality=Fmi2Causality.output, variability=var,
                initial=Fmi2Initial.exact, start=self._out[name], description=desc,
                getter=lambda n=name: self._out[n]))
        self.stepper = None

    # ----------------------------------------------------------------------------------------
    def _register_parameter(self, key: str, value: object) -> None:
        unit, desc = PARAMETER_INFO[key]
        if key in STRUCTURAL:
            desc += " (structural: fixed when the FMU was built)"
        kw = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                  description=f"{desc} [{unit}]" if unit else desc,
                  getter=lambda k=key: self._values[k],
                  setter=lambda v, k=key: self._values.__setitem__(k, v))
        if isinstance(value, bool) or isinstance(value, str):
            self.register_variable(String(key, start=str(value), **kw))
        elif isinstance(value, int):
            self.register_variable(Integer(key, start=int(value), **kw))
        else:
            self.register_variable(Real(key, start=float(value), **kw))

    def _set_omega(self, value: float) -> None:
        self._omega_input = float(value)
        self._omega_input_set = True
        if self.stepper is not None and self.stepper.solver is not None:
            self.stepper.set_omega_command(self._omega_input)

    def _params(self) -> tuple[HopperParams | None, list[str]]:
        data = self._base.to_dict()
        for key, value in self._values.items():
            group, name = key.split(".")
            if key in OPTIONAL_FLOATS:
                value = None if float(value) == 0.0 else float(value)
            data[group][name] = value
        found = []
        if int(self._values["contact.points"]) != self._n_points:
            found.append(f"contact.points is structural: this FMU was built with"
                         f" {self._n_points} contact points"
                         f" (outputs contact0..{self._n_points - 1});"
                         f" rebuild it with contact.points={self._values['contact.points']}")
        try:
            p = HopperParams.from_dict(data)
        except Exception as exc:  # noqa: BLE001 -- reported as problems
            return None, found + [str(exc)]
        return p, found + problems(p)

    def _error(self, msg: str) -> None:
        self.log(msg, Fmi2Status.error)
        # fmpy/libcosim print the log through their logger; a host without one still sees stderr
        print(f"[{self.instance_name}] {msg}", file=sys.stderr)

    # ----------------------------------------------------------------------------------------
    def exit_initialization_mode(self):
        from cbh_exu.stepper import Stepper

        p, found = self._params()
        if found:
            for msg in found:
                self._error(f"invalid parameter: {msg}")
            raise ValueError("invalid parameters: " + "; ".join(found))
        record = os.environ.get("CBH_FMU_RECORD", "0") == "1"
        self.stepper = Stepper(p, record=record).initialize()
        if self._omega_input_set:
            self.stepper.set_omega_command(self._omega_input)
        else:
            self._omega_input = float(p.design.omega)
        self._update_outputs()

    def do_step(self, current_time: float, step_size: float) -> bool:
        st = self.stepper
        if st is None:
            self._error("do_step before the model was initialized")
            return False
        ok = st.do_step(current_time, step_size)
        if not ok:
            self._error(f"step from t = {current_time:.6g} s failed: {st.failure}")
            return False
        self._update_outputs()
        return True

    def _update_outputs(self) -> None:
        out = self.stepper.outputs()
        for name in self._out:
            v = out[name]
            self._out[name] = int(v) if name.endswith("_state") else float(v)
            if isinstance(v, float) and not math.isfinite(v):
                self._error(f"output {name} is not finite")

    def terminate(self):
        if self.stepper is not None:
            self.stepper.close()
            self.stepper = None

    def __del__(self):
        try:
            self.terminate()
        except Exception:  # noqa: BLE001
            pass

    # ----------------------------------------------------------------------------------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["__omega_input"] = [self._omega_input, self._omega_input_set]
        if self.stepper is not None:
            state["__stepper"] = self.stepper.get_state()
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        st = state.pop("__stepper", None)
        omega, omega_set = state.pop("__omega_input", [self._omega_input, False])
        for name in list(state):
            if name in self._out or name == "omega_command":
                state.pop(name)  # outputs are recomputed, the input is restored below
        super()._set_fmu_state(state)
        self._omega_input, self._omega_input_set = float(omega), bool(omega_set)
        if st is not None:
            if self.stepper is None:
                p, found = self._params()
                if found:
                    raise ValueError("; ".join(found))
                from cbh_exu.stepper import Stepper

                self.stepper = Stepper(p, record=False)
            self.stepper.set_state(st)
            self._update_outputs()
