"""Shared base of the closed-loop example's pythonfmu slaves (RigidVehicle, SurfaceActuator).

Not a module of hsvcs: :func:`hsvcs.build.build_loop_fmu` puts this file at the top of
each FMU's resources/ (next to ``_hsvcs_fmu``), where the slave scripts import it.

A :class:`LoopSlave` declares its variables in four tables (SI units, see each script):
``PARAMETERS`` and ``INPUTS`` (name -> (start, description, type, (min, max))), ``OUTPUTS``
(name -> (description, type)) and ``STATES`` (names). A subclass implements
``derivatives(t, x)`` (the right-hand side with the inputs held over the step, ZOH),
``initial_state()``, ``outputs(t, x)`` and optionally ``begin_step(t, h, x)`` (once per
step, before the substeps). Steps are classical RK4 in equal substeps of at most ``MAX_SUBSTEP``; a
step with a non-finite input, or one that would leave a non-finite state, is rejected
(fmi2Error) and the state is kept.
"""

from __future__ import annotations

import json
import math
from typing import Any

from _hsvcs_fmu.fmu.slave import read_build_info
from _hsvcs_fmu.fmu.variables import VarSpec, enrich_model_description
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment

Table = dict[str, tuple[float, str, str | None, tuple[float | None, float | None]]]
MAX_SUBSTEP = 1e-3  # s, RK4 substep (the fastest closed-loop pole, ~60 rad/s, gives h|s| < 0.1)
MAX_SUBSTEPS = 1_000_000  # bound of the substep loop (a 1000 s communication step)


class LoopSlave(Fmi2Slave):
    author = "hsvcs project"
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=1e-3)
    PARAMETERS: Table = {}
    INPUTS: Table = {}
    OUTPUTS: dict[str, tuple[str, str | None]] = {}
    STATES: tuple[str, ...] = ()

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.version = read_build_info(self.resources)["version"]
        self.time = 0.0
        self._failed = ""
        for table, causality, variability in (
            (self.PARAMETERS, Fmi2Causality.parameter, Fmi2Variability.fixed),
            (self.INPUTS, Fmi2Causality.input, Fmi2Variability.continuous),
        ):
            for name, (start, text, _, _) in table.items():
                setattr(self, name, float(start))
                self.register_variable(
                    Real(name, causality=causality, variability=variability, description=text)
                )
        for name, (text, _) in self.OUTPUTS.items():
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.output,
                    variability=Fmi2Variability.continuous,
                    description=text,
                    getter=lambda n=name: self._y[n],
                )
            )
        self._x = self.initial_state()
        self._y = self.outputs(0.0, self._x)

    # -- to be implemented by the slaves ------------------------------------------------
    def initial_state(self) -> list[float]:
        return [0.0] * len(self.STATES)

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        raise NotImplementedError

    def outputs(self, t: float, x: list[float]) -> dict[str, float]:
        raise NotImplementedError

    def begin_step(self, t: float, h: float, x: list[float]) -> list[float]:
        """Called once before a step of h from t with (a copy of) the state x; returns the
        state the substeps start from (e.g. a discrete limiter's move), and sets what is
        held over the step. h = 0: only the held values at t (for the outputs)."""
        return x

    # -- FMI ------------------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None):
        params = tuple(self.PARAMETERS)
        specs = [
            VarSpec(k, "Real", "parameter", text, start, typ, lo, hi)
            for k, (start, text, typ, (lo, hi)) in self.PARAMETERS.items()
        ]
        specs += [
            VarSpec(k, "Real", "input", text, start, typ, lo, hi)
            for k, (start, text, typ, (lo, hi)) in self.INPUTS.items()
        ]
        specs += [
            VarSpec(
                k,
                "Real",
                "output",
                text,
                None,
                typ,
                depends_on=tuple(self.INPUTS),
                initial_depends_on=params + tuple(self.INPUTS),
            )
            for k, (text, typ) in self.OUTPUTS.items()
        ]
        return enrich_model_description(super().to_xml(model_options or {}), specs)

    def _check(self, table: Table, what: str) -> str:
        for name, (_, _, _, (lo, hi)) in table.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                return f"{what} {name} = {v!r} is not a finite number"
            if (lo is not None and v < lo) or (hi is not None and v > hi):
                rng = f"[{'-inf' if lo is None else lo:g}, {'inf' if hi is None else hi:g}]"
                return f"{what} {name} = {v!r} is outside its allowed range {rng}"
        return ""

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self.time = float(start_time)

    def exit_initialization_mode(self) -> None:
        self._failed = self._check(self.PARAMETERS, "parameter")
        if self._failed:
            self.log(f"{type(self).__name__}: invalid parameters: {self._failed}")
            return
        try:  # e.g. a trim altitude outside the standard atmosphere
            x = self.initial_state()
            self.begin_step(self.time, 0.0, x)
            self._x, self._y = x, self.outputs(self.time, x)
        except Exception as exc:  # never raise into pythonfmu (fmi2Fatal)
            self._failed = str(exc)
            self.log(f"{type(self).__name__}: invalid parameters: {exc}")

    def do_step(self, current_time: float, step_size: float) -> bool:
        name = type(self).__name__
        if self._failed:
            self.log(f"{name}: not stepping, invalid parameters: {self._failed}")
            return False
        bad = self._check(self.INPUTS, "input")
        if not bad and not (math.isfinite(step_size) and 0.0 < step_size <= 1e3):
            bad = f"step size {step_size!r} is outside (0, 1000] s"
        if bad:
            self.log(f"{name}: step at t = {current_time:g} s rejected, state kept: {bad}")
            return False
        try:
            x = self.begin_step(current_time, step_size, list(self._x))
            n = min(MAX_SUBSTEPS, max(1, math.ceil(step_size / MAX_SUBSTEP - 1e-9)))
            h = step_size / n
            t = current_time
            for k in range(n):
                t = current_time + k * h
                k1 = self.derivatives(t, x)
                k2 = self.derivatives(
                    t + h / 2, [a + h / 2 * b for a, b in zip(x, k1, strict=True)]
                )
                k3 = self.derivatives(
                    t + h / 2, [a + h / 2 * b for a, b in zip(x, k2, strict=True)]
                )
                k4 = self.derivatives(t + h, [a + h * b for a, b in zip(x, k3, strict=True)])
                x = [
                    a + h / 6 * (b + 2 * c + 2 * d + e)
                    for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)
                ]
            t_end = current_time + step_size
            y = self.outputs(t_end, x)
            if not all(math.isfinite(v) for v in x + list(y.values())):
                raise FloatingPointError("the state or an output is not finite")
        except Exception as exc:  # never raise into pythonfmu (fmi2Fatal)
            self.log(f"{name}: step at t = {current_time:g} s failed, state kept: {exc}")
            return False
        self._x, self._y, self.time = x, y, t_end
        return True

    # FMU state: time, state vector, parameters and inputs
    def _get_fmu_state(self) -> dict[str, Any]:
        names = list(self.PARAMETERS) + list(self.INPUTS)
        return {"time": self.time, "x": list(self._x), **{k: getattr(self, k) for k in names}}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        for k in list(self.PARAMETERS) + list(self.INPUTS):
            setattr(self, k, float(state[k]))
        self.time = float(state["time"])
        self._failed = self._check(self.PARAMETERS, "parameter")
        self._x = [float(v) for v in state["x"]]
        self.begin_step(self.time, 0.0, self._x)
        self._y = self.outputs(self.time, self._x)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return json.dumps(state).encode()

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return json.loads(bytes(state).decode())
