"""One FMU instance for the FMI tests (test_fmu_infra.py, test_native_fmu.py).

A plain support module, imported as ``fmu_instance``: pytest's default import mode
(prepend) puts tests/ on sys.path for every test module and xdist worker.
conftest.py's autouse fixture frees the instances a test left in ``LIVE``.
"""

from __future__ import annotations

from typing import Any, ClassVar

from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2True,
)

OK, WARNING, DISCARD, ERROR, FATAL = range(5)  # fmi2Status

LIVE: list[Inst] = []  # instantiated and not yet freed


class Inst:
    """One Co-Simulation (or, ``me=True``, Model Exchange) instance of an unpacked FMU
    ``b`` (``{"md": model description, "dir": extraction, "vr": {name: variable}}``),
    its log messages captured as (status, message).

    With ``init`` (the default) it is initialized at once with ``params`` and then
    ``inputs``; else by ``initialize()`` later. The status of
    fmi2ExitInitializationMode is kept in ``init_status`` (an fmi2Error too), unless
    the class says ``raise_init_errors``: then fmpy's FMICallException goes on.
    """

    raise_init_errors: ClassVar[bool] = False

    def __init__(
        self,
        b: dict[str, Any],
        name: str = "i1",
        params: dict | None = None,
        inputs: dict | None = None,
        *,
        init: bool = True,
        logging_on: bool = True,
        me: bool = False,
    ) -> None:
        self.b, self.vr = b, b["vr"]
        self.messages: list[tuple[int, str]] = []
        md = b["md"]
        cls, ident = (FMU2Model, md.modelExchange) if me else (FMU2Slave, md.coSimulation)
        self.fmu = cls(
            guid=md.guid,
            unzipDirectory=b["dir"],
            modelIdentifier=ident.modelIdentifier,
            instanceName=name,
        )
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # no fmpy.logging.addLoggerProxy: it keeps ONE global Python logger for all
        # instances (messages go to the last instance, a freed one crashes the process);
        # the FMU's messages contain no printf conversions, so the plain callback is exact.
        self._callbacks = cb  # the FMU keeps a pointer: keep alive
        self.fmu.instantiate(callbacks=cb, loggingOn=logging_on)
        self._freed = False
        LIVE.append(self)
        self.t = 0.0
        self.init_status: int | None = None
        if init:
            self.initialize(params, inputs)

    def _logger(self, env, instance, status, category, message):
        self.messages.append((status, message.decode("utf-8", "replace")))

    def initialize(self, params: dict | None = None, inputs: dict | None = None) -> int:
        """Set up at t = 0, set ``params`` then ``inputs`` in initialization mode, and
        leave it: the status of fmi2ExitInitializationMode."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**(params or {}))
        self.set(**(inputs or {}))
        try:
            self.init_status = self.fmu.exitInitializationMode()
        except FMICallException as e:
            self.init_status = e.status
            if self.raise_init_errors:
                raise
        return self.init_status

    def set(self, **values: Any) -> None:
        for name, val in values.items():
            v = self.vr[name]
            setter = {
                "Real": self.fmu.setReal,
                "Integer": self.fmu.setInteger,
                "Boolean": self.fmu.setBoolean,
                "String": self.fmu.setString,
            }[v.type]
            setter([v.valueReference], [val])

    def get(self, names: list[str]) -> list[float]:
        return self.fmu.getReal([self.vr[n].valueReference for n in names])

    def get_bool(self, name: str) -> bool:
        return bool(self.fmu.getBoolean([self.vr[name].valueReference])[0])

    def step(self, h: float = 1e-3) -> int:
        """fmi2DoStep(t, h): its status (fmpy's doStep hides fmi2Warning); t advances
        unless it is fmi2Error or worse."""
        try:
            status = self.fmu.fmi2DoStep(self.fmu.component, self.t, h, fmi2True)
        except FMICallException as e:
            return e.status
        self.t += h
        return status

    def new_messages(self) -> list[tuple[int, str]]:
        """The messages since the last call (and clears them)."""
        m, self.messages = self.messages, []
        return m

    def free(self) -> None:
        if not self._freed:
            self._freed = True
            self.fmu.terminate()
            self.fmu.freeInstance()


def free_live() -> None:
    """Free every instance not freed yet, the last made first."""
    while LIVE:
        LIVE.pop().free()
