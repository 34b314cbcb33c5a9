"""HSVControlSurface: FMI 2.0 co-simulation slave (pythonfmu) over the hsvcs model.

A thin adapter over :class:`_hsvcs_fmu.fmu.slave.SlaveCore` (the FMU's private copy of
the ``hsvcs`` package, embedded in resources/ by hsvcs.build, which also builds
from a staged copy of this file so that the import below is the same at build
time). Status mapping: the core returns a status and logs its message first; an
error makes do_step return False, which the FMU's binary shim reports as fmi2Error
(docs/fmu.md, "Errors and warnings").

One process, several unpacked copies: pythonfmu imports this script by its module
name, so a second FMU instance from another unpack folder (fmpy unpacks every
``simulate_fmu`` call into a new temporary folder and deletes it afterwards) would get
the first copy's module and package from ``sys.modules``, whose files may be gone (a
lazy import of ``_hsvcs_fmu.model.coupling`` then failed). Every instance therefore
runs the code of its own resources/: the first copy keeps the names ``HSVControlSurface``
and ``_hsvcs_fmu``, another copy is imported under ``HSVControlSurface__<k>`` and
``_hsvcs_fmu__<k>`` (:func:`_module_of`; the package imports itself relatively), and
``HSVControlSurface.__new__`` hands the construction to the class of the instance's copy.

Note (pythonfmu): pythonfmu's loader looks for ``class <Name>(Fmi2Slave):``
literally in this file, so keep that line as it is.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

_SCRIPT, _EMBEDDED = "HSVControlSurface", "_hsvcs_fmu"


def _origin(resources: str | Path) -> tuple[str, int, int, int]:
    """What tells two unpacked copies apart: the resources/ folder and the identity of its
    package's ``__init__.py`` (a copy unpacked again into the same place is another one)."""
    st = os.stat(Path(resources) / _EMBEDDED / "__init__.py")
    return (os.path.realpath(resources), st.st_dev, st.st_ino, st.st_mtime_ns)


def _gone(origin: Any) -> bool:
    """True if the copy ``origin`` (:func:`_origin`) is no longer on disk as it was."""
    try:
        return _origin(origin[0]) != origin
    except (OSError, TypeError, IndexError):
        return True


def _module_of(name: str, resources: str | Path, file: str, package: bool) -> ModuleType:
    """The module ``resources/file`` imported once per copy (:func:`_origin`): under
    ``name`` if that is free, else under the first free ``name__<k>``. The modules of
    copies that are gone from disk are dropped from ``sys.modules`` (a batch of runs in
    one process keeps one copy, not one per run; live instances keep their modules)."""
    origin, k = _origin(resources), 0
    while (mod := sys.modules.get(alias := name if k == 0 else f"{name}__{k}")) is not None:
        theirs = getattr(mod, "__hsvcs_origin__", None)
        if theirs == origin:
            return mod
        if theirs is not None and _gone(theirs):
            for m in [m for m in sys.modules if m == alias or m.startswith(alias + ".")]:
                del sys.modules[m]
            continue
        k += 1
    path = Path(resources) / file
    where = [str(path.parent)] if package else None
    spec = importlib.util.spec_from_file_location(alias, path, submodule_search_locations=where)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    mod = importlib.util.module_from_spec(spec)
    mod.__hsvcs_origin__ = origin  # type: ignore[attr-defined]
    sys.modules[alias] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[alias]
        raise
    return mod


if "hf" not in globals():
    # pythonfmu 0.7 executes this file once more at every instantiation, in the namespace
    # of the module it imported first (whose __file__ may be gone): only the first time
    # here, and nothing below this block may depend on the file's location
    _HERE = Path(__file__).resolve().parent
    __hsvcs_origin__ = _origin(_HERE)
    _PACKAGE = _module_of(_EMBEDDED, _HERE, f"{_EMBEDDED}/__init__.py", package=True)
    hf = importlib.import_module(f"{_PACKAGE.__name__}.fmu.slave")

_KINDS = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_ERROR = hf.Status.ERROR
_X = hf.DEFAULT_EXPERIMENT


class HSVControlSurface(Fmi2Slave):
    author = "hsvcs project"
    description = (
        "Aerothermoelastic reduced-order model of a hypersonic all-moving control surface "
        "(piston theory, thermal stresses, modal structure); SI units"
    )
    license = "MIT"
    default_experiment = DefaultExperiment(
        start_time=_X.start_time, stop_time=_X.stop_time, step_size=_X.step_size
    )

    def __new__(cls, **kwargs: Any) -> Any:
        """An instance of the class of the instance's own copy (module docstring)."""
        resources = kwargs.get("resources")
        if resources is None or _origin(resources) == __hsvcs_origin__:
            return super().__new__(cls)
        own = _module_of(_SCRIPT, resources, f"{_SCRIPT}.py", package=False).HSVControlSurface
        return own(**kwargs)  # not a subclass of cls: Python calls no __init__ after this

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        info = hf.read_build_info(self.resources)  # raises: no silent defaults
        self.version = info["version"]  # hsvcs' version at build time
        self.core = core = hf.SlaveCore(
            self._log, n_exposed=info["n_exposed"], resources=self.resources
        )
        outputs = {"stability_margin": core.stability_margin, "buckled": core.buckled}
        for k, name in enumerate(hf.THERMAL_OUTPUT_NAMES):
            outputs[name] = lambda k=k: core.thermal_outputs()[k]
        for s in core.specs:
            if s.causality == "input":
                get = lambda i=core.input_index[s.name]: core.inp[i]
                put = lambda v, n=s.name: core.set_input(n, v)
            elif s.causality == "parameter":
                get = lambda n=s.name: core.params[n]
                put = lambda v, n=s.name: core.set_param(n, v)
            else:
                i = core.output_index.get(s.name)
                get = outputs[s.name] if i is None else (lambda i=i: core.outputs()[i])
                put = None
            self.register_variable(
                _KINDS[s.kind](
                    s.name,
                    causality=getattr(Fmi2Causality, s.causality),
                    variability=getattr(Fmi2Variability, s.variability),
                    description=s.description,
                    getter=get,
                    setter=put,
                ),
                nested=False,
            )
        # fast paths for the per-step calls (pythonfmu's loop costs ~1 us per variable)
        vr = {v.name: v.value_reference for v in self.vars.values()}
        self._input_slot = {vr[n]: i for i, n in enumerate(core.input_names)}
        self._output_slot = {vr[n]: i for i, n in enumerate(core.out_names)}
        # the other Real variables (inputs, parameters, stability_margin): their getters,
        # so that a host reading every variable (libcosim does, each step) skips
        # pythonfmu's per-variable loop
        self._real_getter = {
            v.value_reference: v.getter
            for v in self.vars.values()
            if isinstance(v, Real) and v.value_reference not in self._output_slot
        }
        self._last_set: tuple[list[int], list[int]] = ([], [])
        # the shim's C fast path for the per-step calls (hsvcs.fmu.fastpath; none when this
        # binary is not the shim, i.e. a pythonfmu FMU built without it)
        binary = Path(self.resources).parent / "binaries" / "linux64" / f"{_SCRIPT}.so"
        other = ("stability_margin", *hf.THERMAL_OUTPUT_NAMES)  # served in C where they can be
        core.attach_fast(binary, self._input_slot, self._output_slot, {vr[n]: n for n in other})

    def _log(self, msg: str, status: hf.Status) -> None:
        # the FMI logger's message is a printf format string (FMI 2.0 section 2.1.5)
        self.log(msg.replace("%", "%%"), Fmi2Status(int(status)))

    # -- XML ---------------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None):
        return hf.enrich_model_description(super().to_xml(model_options or {}), self.core.specs)

    # -- variable access (same semantics as Fmi2Slave's, faster) -----------------------
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        last_vrs, idx = self._last_set
        if vrs != last_vrs:  # a host sets the same inputs every step
            slot = self._input_slot
            if not all(vr in slot for vr in vrs):  # parameters, or a wrong reference
                self._guard(super().set_real, vrs, values)
                self.core.inputs_changed()
                return
            idx = [slot[vr] for vr in vrs]
            self._last_set = (list(vrs), idx)
        self.core.set_inputs(idx, values)

    def get_real(self, vrs: list[int]) -> list[float]:
        slot = self._output_slot
        y = self.core.outputs()
        if all(vr in slot for vr in vrs):
            return [y[slot[vr]] for vr in vrs]
        getter = self._real_getter
        if all(vr in slot or vr in getter for vr in vrs):
            return [y[slot[vr]] if vr in slot else float(getter[vr]()) for vr in vrs]
        return self._guard(super().get_real, vrs, default=0.0)  # a wrong reference

    # Other accessors: pythonfmu raises TypeError for a wrong value reference or type,
    # which pythonfmu 0.7 turns into fmi2Fatal (and a corrupted instance); log an error
    # (fmi2Error through the shim) and keep the instance usable.
    def _guard(self, fn, vrs, *args, default=None):
        try:
            return fn(vrs, *args)
        except Exception as e:
            self._log(f"{fn.__name__}({list(vrs)}): {type(e).__name__}: {e}", _ERROR)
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

    # -- FMI calls -----------------------------------------------------------------------
    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self.core.time = float(start_time)

    def exit_initialization_mode(self) -> None:
        # fixed parameters may be set until here, so they are applied here; an error is
        # logged (fmi2Error through the shim), never raised (fmi2Fatal in pythonfmu)
        self.core.initialize()

    def do_step(self, current_time: float, step_size: float) -> bool:
        return self.core.step(current_time, step_size) != _ERROR

    # -- FMU state -----------------------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        return self.core.get_state()

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        try:
            before = self.core.get_state()
        except Exception as e:  # never raise (pythonfmu would report fmi2Fatal)
            self._log(f"fmi2SetFMUstate: the current state cannot be read ({e})", _ERROR)
            return
        try:
            self.core.set_state(state)
        except Exception as e:  # keep the previous state, never raise
            try:
                self.core.set_state(before)
            except Exception:  # e.g. a model that never loaded: parameters back at least
                self.core.params, self.core.overridden = before["params"], set(before["overridden"])
                self.core.inputs_changed()
            self._log(f"fmi2SetFMUstate: {e}; the previous state is kept", _ERROR)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return hf.state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        try:
            return hf.state_from_bytes(state)
        except Exception as e:  # rejected by _set_fmu_state, with a message
            return {"format": "invalid", "error": f"{type(e).__name__}: {e}"}
