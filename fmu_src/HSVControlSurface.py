"""HSVControlSurface: FMI 2.0 co-simulation slave (pythonfmu) over the hsvcs model.

A thin adapter: the variable table, XML enrichment, input checks, stepping and
FMU state live in :mod:`hsvcs.fmu`; the model in ``hsvcs.system``.
Build with ``python build_fmu.py``.

Note (pythonfmu): pythonfmu's loader looks for ``class <Name>(Fmi2Slave):``
literally in this file, so keep that line as it is.
"""

from __future__ import annotations

from typing import Any

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

try:  # inside the FMU: the private copy of hsvcs embedded in resources/ (build_fmu.py)
    from _hsvcs_fmu import fmu as hf
except ImportError:  # building from the source tree
    from hsvcs import fmu as hf

_KINDS = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}


class HSVControlSurface(Fmi2Slave):
    author = "hsvcs project"
    description = ("Aerothermoelastic reduced-order model of a hypersonic all-moving control surface "
                   "(piston theory, thermal stresses, modal structure); SI units")
    version = "0.1.0"
    license = "MIT"
    default_experiment = hf.DEFAULT_EXPERIMENT       # single source: hsvcs.fmu

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        info = hf.read_build_info(self.resources)          # written by build_fmu.py
        self.core = core = hf.SlaveCore(self.resources, self._log, n_exposed=info["n_exposed"])
        for s in core.specs:
            if s.causality == "input":
                get = (lambda n=s.name: core.inputs[n])
                put = (lambda v, n=s.name: core.set_input(n, v))
            elif s.causality == "parameter":
                get = (lambda n=s.name: core.params[n])
                put = (lambda v, n=s.name: core.set_param(n, v))
            elif s.name == "stability_margin":
                get, put = core.stability_margin, None
            elif s.name == "buckled":
                get, put = core.buckled, None
            else:
                get, put = (lambda i=core.output_index[s.name]: core.output(i)), None
            var = _KINDS[s.kind](
                s.name,
                causality=getattr(Fmi2Causality, s.causality),
                variability=getattr(Fmi2Variability, s.variability),
                description=s.description,
                getter=get, setter=put)
            self.register_variable(var, nested=False)
        # fast paths for the per-step calls (pythonfmu's loop costs ~1 us per variable)
        vr = {v.name: v.value_reference for v in self.vars.values()}
        self._input_slot = {vr[n]: i for i, n in enumerate(core.input_names)}
        self._output_slot = {vr[n]: i for i, n in enumerate(core.out_names)}
        self._last_set_vrs: list[int] | None = None
        self._last_set_idx: list[int] = []

    def _log(self, msg: str, status: Fmi2Status) -> None:
        self.log(msg, status)

    # -- XML ---------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] = dict()):
        return hf.enrich_model_description(super().to_xml(model_options), self.core.specs)

    # -- variable access (same semantics as Fmi2Slave's, faster) ------------
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if vrs == self._last_set_vrs:               # a host sets the same inputs every step
            idx = self._last_set_idx
        else:
            slot = self._input_slot
            idx = [slot.get(vr) for vr in vrs]
            if None in idx:                         # parameters or wrong type: pythonfmu's path
                for vr, value in zip(vrs, values):
                    if slot.get(vr) is None:
                        super().set_real([vr], [value])
                    else:
                        self.core.inp[slot[vr]] = value
                self.core.inputs_changed()
                return
            self._last_set_vrs, self._last_set_idx = list(vrs), idx
        inp = self.core.inp
        for i, value in zip(idx, values):
            inp[i] = value
        self.core.inputs_changed()

    def get_real(self, vrs: list[int]) -> list[float]:
        slot = self._output_slot
        try:
            idx = [slot[vr] for vr in vrs]
        except KeyError:                    # not only the exposed Real outputs
            y = self.core.outputs()
            return [y[slot[vr]] if vr in slot else super(HSVControlSurface, self).get_real([vr])[0]
                    for vr in vrs]
        y = self.core.outputs()
        return [y[i] for i in idx]

    # Other accessors: pythonfmu raises TypeError for a wrong value reference or
    # type, which pythonfmu 0.7 turns into fmi2Fatal (and a corrupted instance);
    # log an error instead and keep the instance usable.
    def _guard(self, fn, vrs, *args, default=None):
        try:
            return fn(vrs, *args)
        except Exception as e:
            self.log(f"{fn.__name__}({list(vrs)}): {type(e).__name__}: {e}", Fmi2Status.error)
            return None if default is None else [default] * len(vrs)

    def set_integer(self, vrs, values):
        self._guard(super().set_integer, vrs, values)

    def set_boolean(self, vrs, values):
        self._guard(super().set_boolean, vrs, values)

    def set_string(self, vrs, values):
        self._guard(super().set_string, vrs, values)

    def get_integer(self, vrs):
        return self._guard(super().get_integer, vrs, default=0)

    def get_boolean(self, vrs):
        return self._guard(super().get_boolean, vrs, default=False)

    def get_string(self, vrs):
        return self._guard(super().get_string, vrs, default="")

    # -- FMI calls ---------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self.core.time = float(start_time)

    def exit_initialization_mode(self) -> None:
        # fixed parameters may be set until here, so they are applied here;
        # initialize() logs bad parameters instead of raising (see hsvcs.fmu)
        self.core.initialize()

    def do_step(self, current_time: float, step_size: float) -> bool:
        return self.core.step(current_time, step_size)     # never raises

    # -- FMU state -----------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        return self.core.get_state()

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        before = self.core.get_state()
        try:
            self.core.set_state(state)
        except Exception as e:                # keep the previous state, never raise
            self.core.set_state(before)
            self.log(f"fmi2SetFMUstate: {type(e).__name__}: {e}; the previous state is kept",
                     Fmi2Status.error)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return hf.state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        try:
            return hf.state_from_bytes(state)
        except Exception as e:                # rejected by _set_fmu_state, with a message
            return {"format": "invalid", "error": f"{type(e).__name__}: {e}"}
