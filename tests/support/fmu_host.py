"""An FMU instance in FMPy for the FMU tests (tests/system/test_fmu_hosts.py,
test_fmu_reliability.py): its logger keeps (status, message) pairs; and the direct run an FMU
is compared against. Import it after ``pytest.importorskip("fmpy")``."""

from __future__ import annotations

import shutil

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.simulation import apply_start_values

from cbh_exu.params import HopperParams
from cbh_exu.simulation import simulate

#: FMI 2.0 statuses
OK, WARNING, DISCARD, ERROR, FATAL = range(5)

def direct_q(p: HopperParams, times) -> np.ndarray:
    """q of a direct run at the given times (t > 0)."""
    res = simulate(p)
    assert res.ok, res.reason
    tr = res.trajectory
    idx = [int(np.argmin(np.abs(tr.t - t))) for t in times]
    assert np.max(np.abs(tr.t[idx] - np.asarray(times))) < 1e-9
    return tr.q[idx]


class Host:
    """One FMU instance in FMPy with a logger that keeps (status, message) pairs."""

    def __init__(self, path: str, name: str = "host", logging_on: bool = False):
        self.md = fmpy.read_model_description(path)
        self.unzip = fmpy.extract(path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.refs = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda _e, _n, status, _c, msg: self.messages.append((status, msg.decode())))
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                           modelIdentifier=self.md.coSimulation.modelIdentifier,
                           instanceName=name)
        self.s.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def init(self, **start_values) -> None:
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        apply_start_values(self.s, self.md, dict(start_values))
        self.s.exitInitializationMode()

    def status(self, call, *args) -> int:
        """The FMI status of one call (0 OK … 4 Fatal)."""
        try:
            call(*args)
        except FMICallException as exc:
            return exc.status
        return OK

    def real(self, name: str) -> float:
        return self.s.getReal([self.refs[name]])[0]

    def errors(self) -> list[str]:
        return [m for st, m in self.messages if st >= ERROR]

    def free(self) -> None:
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)
