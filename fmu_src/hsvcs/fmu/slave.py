"""The FMU's behaviour, independent of pythonfmu: :class:`SlaveCore` coordinates

- the variable table (:mod:`hsvcs.fmu.variables`),
- the model and its stepper (:class:`LoadedModel`: :mod:`hsvcs.model.system`,
  :class:`hsvcs.fmu.stepper.HeldInputStepper`, named output maps),
- the validity monitor (:mod:`hsvcs.fmu.monitor`),

and holds the FMU state: the modal state x, the inputs, the flight condition held
over the last step, the time and the active warnings. The pythonfmu slave in
``hsvcs/fmu/scripts/HSVControlSurface.py`` is a thin adapter over the public methods.

Status and messages: every method that can fail returns a :class:`Status` and logs
the reason first (``log(message, status)``), never raises. A rejected step keeps
the state. The FMU's binary (hsvcs.fmu.shim) turns a step or an
initialization that logged an error into fmi2Error and shows errors and warnings
even when the host did not switch logging on (docs/fmu.md, "Errors and warnings").
"""

from __future__ import annotations

import ctypes
import json
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np

from ..model import limits
from ..model.config import THEORIES, ConfigError, resolve_config_name, shipped_configs
from ..model.system import INPUT_NAMES, ReducedModel, load_model
from ..model.system import output_names as model_output_names
from . import compiled, fastpath
from .heating import HEATING_WARNINGS, AerodynamicHeating, ProfileTemperatures
from .monitor import WARNING_KINDS, ValidityMonitor
from .stepper import HeldInputStepper, StepMatrixOverflow
from .variables import (  # noqa: F401  (re-exported: the FMU's public constants)
    A_85KFT,
    DEFAULT_EXPERIMENT,
    FMU_OPTIONS,
    HEATING_MODES,
    MACH_START,
    N_EXPOSED,
    OVERRIDE_KEYS,
    P_85KFT,
    PARAMETER_NAMES,
    Q_START,
    SPEC_BY_NAME,
    THERMAL_OUTPUT_NAMES,
    VARIABLES,
    VarSpec,
    enrich_model_description,
    exposed_output_names,
    variable_specs,
)

STATE_FORMAT = "hsvcs.fmu.state"
STATE_VERSION = 6  # 4: damping_ratio (issue 18); 5: aero_theory (issue 19); 6: held alpha
#: the older version still read: its held condition has no alpha (SlaveCore.set_state)
STATE_VERSION_UPGRADED = 5
STATE_VERSIONS_READ = (STATE_VERSION, STATE_VERSION_UPGRADED)
BUILD_INFO = "hsvcs_fmu.json"
#: a held flight condition: mach, q_inf [Pa], a_inf [m/s], alpha [rad] (0: classical theory)
Held = tuple[float, float, float, float]
#: a step whose new modal state has an entry |x| >= X_MAX (or NaN) is rejected
X_MAX = 1e154


class Status(IntEnum):
    """FMI 2.0 status codes (fmi2Status)."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4


LogFn = Callable[[str, Status], None]


class MessageLog:
    """A :data:`LogFn` that keeps the messages as (status, text): :class:`SlaveCore`
    without an FMI host (scripts, tests)."""

    def __init__(self) -> None:
        self.messages: list[tuple[Status, str]] = []

    def __call__(self, msg: str, status: Status) -> None:
        self.messages.append((status, msg))

    def take(self) -> list[tuple[Status, str]]:
        """The messages since the last call, oldest first."""
        m, self.messages = self.messages, []
        return m


# -- build info, configuration and parameters --------------------------------------------


def read_build_info(resources: str | Path) -> dict[str, Any]:
    """Build settings written by hsvcs build-fmu to resources/hsvcs_fmu.json; raises
    ValueError if the file is missing or inconsistent."""
    path = Path(resources) / BUILD_INFO
    try:
        info = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(
            f"the FMU's build info {path} cannot be read ({e}); rebuild the FMU with "
            f"hsvcs build-fmu"
        ) from None
    n = info.get("n_exposed") if isinstance(info, dict) else None
    if not isinstance(info, dict) or not isinstance(info.get("version"), str):
        raise ValueError(
            f"the FMU's build info {path} is inconsistent: no 'version'; rebuild "
            f"the FMU with hsvcs build-fmu"
        )
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= limits.N_MODES_MAX:
        raise ValueError(
            f"the FMU's build info {path} is inconsistent: n_exposed = {n!r} "
            f"(expected an integer in [1, {limits.N_MODES_MAX}]); rebuild the FMU"
        )
    return info


def resolve_config(value: str, resources: str | Path | None) -> Any:
    """The configuration named by the ``config`` parameter (None: the default): a file
    path, or the name of a shipped configuration (:func:`hsvcs.model.config.resolve_config_name`).
    Shipped names are looked up in this instance's resources/ first: a module imported by
    an earlier FMU of the same process may live in a folder that is gone."""
    v = (value or "").strip()
    if not v:
        return None
    if resources is not None and not Path(v).expanduser().is_file():
        own = Path(resources) / "_hsvcs_fmu" / "data" / (v if v.endswith(".toml") else f"{v}.toml")
        if own.is_file():
            return own
    try:
        return resolve_config_name(v)
    except ConfigError:
        raise ConfigError(
            f"parameter 'config' = {value!r} is neither a file nor a shipped "
            f"configuration (shipped: {', '.join(shipped_configs())})"
        ) from None


PROFILES = ("edge", "uniform")

#: allowed values of the String parameters (other than config)
STRING_VALUES: dict[str, tuple[str, ...]] = {
    "temperature_profile": PROFILES,
    "heating": HEATING_MODES,
    "aero_theory": THEORIES,
}

#: parameters of the FMU itself, not of the model (not passed to load_model): FMU_OPTIONS,
#: defined with the variable table (hsvcs.fmu.variables)


def check_parameters(
    params: Mapping[str, Any], overridden: set[str], specs: Mapping[str, VarSpec] = SPEC_BY_NAME
) -> dict[str, Any]:
    """Validate the overridden parameters; return them by load_model keyword (SI), plus
    the :data:`FMU_OPTIONS` under their own names."""
    out: dict[str, Any] = {}
    for name in PARAMETER_NAMES:
        if name == "config" or name not in overridden:
            continue
        s, val = specs[name], params[name]
        what = f"parameter '{name}'"
        if s.kind == "String":
            val, allowed = str(val).strip(), STRING_VALUES[name]
            if val not in allowed:
                raise ConfigError(
                    f"{what} = {params[name]!r} is not allowed: allowed "
                    f"{' or '.join(repr(p) for p in allowed)}"
                )
        elif s.kind == "Integer":
            if isinstance(val, bool) or not isinstance(val, int) or not s.range.contains(val):
                raise limits.RangeError(
                    s.range.message(what, val)
                    if isinstance(val, int)
                    else f"{what} = {val!r} is not an integer"
                )
        else:
            val = s.range.check(what, val)
        out[OVERRIDE_KEYS.get(name, name)] = val
    return out


def load_for_fmu(
    params: Mapping[str, Any],
    overridden: set[str],
    specs: Mapping[str, VarSpec],
    resources: str | Path | None,
) -> tuple[ReducedModel, dict[str, Any]]:
    """The reduced model the FMU parameters describe and the FMU options
    (:data:`FMU_OPTIONS`, all of them); raises ConfigError naming the parameters."""
    checked = check_parameters(params, overridden, specs)
    options = {k: checked.pop(k, specs[k].start) for k in FMU_OPTIONS}
    path = resolve_config(str(params["config"]), resources)
    try:
        return load_model(path, **checked), options
    except Exception as e:  # ConfigError too: say which parameters
        where = f"parameter 'config' = {params['config']!r}" + "".join(
            f", '{k}' = {v!r}" for k, v in checked.items()
        )
        raise ConfigError(f"cannot load the model ({where}): {e}") from e


# -- the loaded model ------------------------------------------------------------------


class LoadedModel:
    """A configuration ready to step: the reduced model, its stepper, the validity
    monitor, the temperature field's model (``heat``: the aerodynamic mode's
    :class:`AerodynamicHeating`, None when prescribed) and the exposed outputs
    ``y = (OUT0 + sum_j s_j OUTj) [x; u]`` by name."""

    def __init__(
        self,
        model: ReducedModel,
        out_names: list[str],
        inputs: list[VarSpec],
        options: Mapping[str, Any],
        runtime: compiled.RuntimeLibrary | None = None,
    ) -> None:
        """``options``: the :data:`FMU_OPTIONS` by name (:func:`load_for_fmu`); ``runtime``:
        the compiled runtime library, used for what it supports (:attr:`compiled`)."""
        self.model, self.ss, self.n = model, model.affine, model.n
        self.ns = 2 * self.n
        self.profile = ProfileTemperatures.of(model.config)
        self.heat = (
            AerodynamicHeating(model, options["thermal_step"])
            if options["heating"] == "aerodynamic"
            else None
        )
        tb = model.buckling_t_ref
        s_ref = self.ss.scalars(MACH_START, Q_START, A_85KFT)
        if self.heat is None:
            self._thermal = self.ss.ABT[None]
            self.stepper = HeldInputStepper(
                self.ss, s_ref, t_checks=(0.0, 0.9 * tb) if tb else (0.0,)
            )
        else:  # the field's KT_j; buckling is checked on the field, not on delta_T
            self._thermal = self.heat.pieces
            self.stepper = HeldInputStepper(self.ss, s_ref, thermal_pieces=self.heat.pieces)
            tb = None
        self.monitor = ValidityMonitor(
            inputs, model.config.airfoil.thickness_ratio, tb, model.theory
        )
        self.local = model.theory == "local"
        cd_row = {name: i for i, name in enumerate(model_output_names(self.n))}
        m, nc = self.ss.n_scalars, self.ns + len(INPUT_NAMES)
        out = np.zeros((1 + m, len(out_names), nc))
        for r, name in enumerate(out_names):
            if name in cd_row:
                out[0, r] = self.ss.CD0[cd_row[name]]
                out[1:, r] = self.ss.CDj[:, cd_row[name]]
            elif name.startswith("q_modal["):
                k = int(name[8:-1])
                if k <= self.n:
                    out[0, r, k - 1] = 1.0
            # Q[k] with k > n stays 0
        self._out = np.ascontiguousarray(out.reshape(1 + m, -1))
        self._out_shape = (len(out_names), nc)
        # one-entry caches: the last condition's values
        self._s: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self._om: tuple[tuple[float, ...], np.ndarray] | None = None
        self._margin: tuple[tuple[Any, tuple[float, ...]], float] | None = None
        # the compiled stepper (hsvcs.fmu.compiled) where the C runtime does what this run
        # needs; else None and why. The aerodynamic mode's field then lives in the C
        # instance (heat_in_c): self.heat is its Python copy, brought up to date by
        # pull_heat() where the Python code needs it (state, margin, the Python path).
        self.compiled: compiled.CompiledStepper | None = None
        self.compiled_why = "no compiled runtime"
        self.heat_in_c = False
        if runtime is not None:  # both theories (local: the C edge flow at the input alpha)
            try:
                cs = compiled.CompiledStepper(runtime, model, len(out_names) // 2 - 1, X_MAX)
                if self.heat is not None:
                    cs.set_thermal(self.heat.coupling, self.heat.interval)
                self.compiled, self.heat_in_c = cs, self.heat is not None
                if self.local:  # the C edge flow's verdict (computed once per condition)
                    self.monitor.edge_check = cs.edge_error
            except ValueError as e:
                self.compiled_why = str(e)

    def pull_heat(self) -> None:
        """Make the Python copy of the field the C instance's (aerodynamic mode, compiled)."""
        if self.heat_in_c:
            field, elapsed, _ = self.compiled.field()  # type: ignore[union-attr]
            if not (np.array_equal(field, self.heat.field) and elapsed == self.heat.elapsed):  # type: ignore[union-attr]
                self.heat.commit(field, elapsed)  # type: ignore[union-attr]

    def push_heat(self) -> None:
        """Make the C instance's field the Python copy's (after a restore or a Python step)."""
        if self.heat_in_c:
            self.compiled.set_field(self.heat.field, self.heat.elapsed)  # type: ignore[union-attr]

    def scalars(self, cond: tuple[float, float, float], alpha: float = 0.0) -> tuple[float, ...]:
        """Piston scalars of (mach, q_inf, a_inf) (cached for a held condition); local
        piston theory: of the edge flow at incidence ``alpha`` [rad] too."""
        key = (*cond, alpha) if self.local else cond
        if self._s is None or self._s[0] != key:
            self._s = (key, tuple(self.ss.scalars(*cond, alpha)))
        return self._s[1]

    def output_matrix(self, s: tuple[float, ...]) -> np.ndarray:
        """The exposed outputs' map of [x; u] at scalars s."""
        if self._om is None or self._om[0] != s:
            w = np.array((1.0, *s))
            self._om = (s, np.dot(w, self._out).reshape(self._out_shape))
        return self._om[1]

    def stability_margin(self, T: float | tuple[float, ...], s: tuple[float, ...]) -> float:
        """-max Re eig(A) [1/s] at (T, s): T the temperature rise [K], or the coefficients
        c_j of the computed field (aerodynamic mode)."""
        if self._margin is None or self._margin[0] != (T, s):
            ss = self.ss
            c = np.atleast_1d(np.asarray(T, dtype=float))
            with np.errstate(over="ignore", invalid="ignore"):
                A = (
                    ss.AB0
                    + np.tensordot(c, self._thermal, 1)
                    + np.tensordot(np.array(s), ss.ABj, 1)
                )[:, : self.ns]
            # inputs so large that A overflows: no margin (NaN), as for invalid inputs
            m = float(-np.linalg.eigvals(A).real.max()) if np.isfinite(A).all() else math.nan
            self._margin = ((T, s), m)
        return self._margin[1]


# -- the coordinator -------------------------------------------------------------------


class SlaveCore:
    """State and behaviour of one FMU instance (module docstring)."""

    def __init__(
        self,
        log: LogFn,
        n_exposed: int = N_EXPOSED,
        resources: str | Path | None = None,
        runtime: str | Path | None = None,
    ) -> None:
        """``runtime``: the compiled runtime library (:mod:`hsvcs.fmu.compiled`; default
        ``resources/libhsvcs_runtime.so``, none without resources)."""
        self._log, self.resources = log, resources
        if runtime is None and resources is not None:
            runtime = Path(resources) / compiled.LIBRARY
        self.runtime, why = compiled.load_runtime(runtime)
        # said once per instance (in the log) when the library of an FMU is missing or does
        # not load (not when HSVCS_FMU_RUNTIME asks for the Python path)
        missing = runtime is not None and self.runtime is None and not compiled.forced()
        self._runtime_note: str | None = why if missing else None
        self.n_exposed = int(n_exposed)
        self.specs = variable_specs(self.n_exposed)
        self.spec_by_name = {s.name: s for s in self.specs}
        self.input_specs = [s for s in self.specs if s.causality == "input"]
        self.input_names = [s.name for s in self.input_specs]
        assert tuple(self.input_names[: len(INPUT_NAMES)]) == INPUT_NAMES
        self.input_index = {n: i for i, n in enumerate(self.input_names)}
        self._cond_idx = [self.input_index[k] for k in ("mach", "q_inf", "a_inf")]
        self._i_T = self.input_index["delta_T"]
        self._i_alpha = self.input_index["alpha"]
        self.inp: list[float] = [float(s.start) for s in self.input_specs]
        self.params: dict[str, Any] = {
            s.name: s.start for s in self.specs if s.causality == "parameter"
        }
        self.overridden: set[str] = set()
        self.out_names = exposed_output_names(self.n_exposed)
        self.output_index = {n: i for i, n in enumerate(self.out_names)}
        self.time = 0.0
        self.initialized = False  # initialization mode ended: the parameters are fixed
        self.loaded: LoadedModel | None = None
        self.init_error: str | None = None
        self._dirty = True  # parameters changed since the model was loaded
        self._checked = False  # the current inputs are checked
        self._z = np.zeros(len(INPUT_NAMES))  # [x; u] of the current state and inputs
        self._xbuf = np.zeros(0)
        self._cond: tuple[float, float, float] = (math.nan, math.nan, math.nan)
        self._key: Held = (math.nan, math.nan, math.nan, math.nan)  # the held comparison's
        self._s: tuple[float, ...] = ()
        self._warn_due = True  # the current inputs' warnings are not yet checked
        self._wbits: tuple[Mapping[str, bool] | None, int] = (None, 0)  # _warn_bits' cache
        #: the condition of the last step: (mach, q_inf, a_inf, alpha), alpha 0 under
        #: classical piston theory (it does not enter A; local: the edge flow's incidence)
        self.held: Held | None = None
        self.held_t: float | None = None  # and its delta_T
        self._y: Sequence[float] = [0.0] * len(self.out_names)
        self._y_valid = False
        #: the shim's fast-path block (:mod:`hsvcs.fmu.fastpath`; :meth:`attach_fast`)
        self.fast: fastpath.FastBlock | None = None
        self._fast_sync: Any = None  # its sync callback (kept alive here)
        self._fast_error: str | None = None  # why the last sync failed
        self._fast_fail = False  # the test hook fastpath.FAIL_SYNC

    def log(self, msg: str, status: Status) -> None:
        self._log(msg, status)

    # -- variables ------------------------------------------------------------------
    def set_input(self, name: str, value: float) -> None:
        self.inp[self.input_index[name]] = float(value)
        self.inputs_changed()

    def set_inputs(self, index: Sequence[int], values: Sequence[float]) -> None:
        """Set the inputs at positions ``index`` of :attr:`input_names` (the adapter's
        fast path: a host sets the same inputs every step)."""
        inp = self.inp
        for i, v in zip(index, values, strict=True):
            inp[i] = v
        self._checked = self._y_valid = False

    def inputs_changed(self) -> None:
        """The parameters or inputs changed behind the setters: check them again."""
        self._checked = self._y_valid = False

    def set_param(self, name: str, value: Any) -> Status:
        """Set a (fixed) parameter: allowed until the end of initialization mode."""
        if self.initialized:
            self.log(
                f"parameter '{name}' is fixed (variability fixed): it can only be set "
                f"before fmi2ExitInitializationMode (call fmi2Reset first)",
                Status.ERROR,
            )
            return Status.ERROR
        self.params[name] = value
        self.overridden.add(name)
        self._dirty, self._checked, self._y_valid = True, False, False
        return Status.OK

    @property
    def x(self) -> np.ndarray:
        """The modal state [q; q_dot] (a view)."""
        return self._z[: -len(INPUT_NAMES)]

    @x.setter
    def x(self, value: np.ndarray) -> None:
        self._z[: -len(INPUT_NAMES)] = value
        self._y_valid = False

    def _accept(self, L: LoadedModel) -> bool:
        """Check the current inputs once after they changed (False: invalid) and put them
        into [x; u], with their flight condition and piston scalars."""
        if self._checked:
            return True
        inp = self.inp
        if not L.monitor.valid(inp):
            return False
        self._take_inputs(L)
        # the compiled stepper forms its own system: the scalars when a Python path needs them
        self._s = () if L.compiled is not None else L.scalars(self._cond, inp[self._i_alpha])
        self._checked = self._warn_due = True
        return True

    def _take_inputs(self, L: LoadedModel) -> None:
        """Put the (checked) inputs into [x; u], with their flight condition and the held
        key (the condition, and alpha under local theory: 0 for classical)."""
        inp, ci = self.inp, self._cond_idx
        self._z[-len(INPUT_NAMES) :] = inp[: len(INPUT_NAMES)]
        self._cond = (inp[ci[0]], inp[ci[1]], inp[ci[2]])
        self._key = (*self._cond, inp[self._i_alpha] if L.local else 0.0)

    def outputs(self) -> Sequence[float]:
        """The exposed Real outputs (``out_names``) at the current state and inputs; the
        last valid ones while the inputs are invalid."""
        if not self._y_valid:
            L = self._ready() if self._dirty else self.loaded
            if L is not None and self._accept(L):
                c = L.compiled
                if c is not None and c.outputs(self.inp):
                    self._y = c.y
                else:
                    self._y = np.dot(L.output_matrix(self._scalars(L)), self._z).tolist()
            self._y_valid = True
        return self._y

    def stability_margin(self) -> float:
        """-max Re eig(A) [1/s] at the current inputs (and field), NaN while they are invalid:
        on the compiled path by the C runtime (the native FMU's code and warning), else
        :meth:`LoadedModel.stability_margin` (numpy: the reference)."""
        L = self._ready()
        if L is None or not self._accept(L):
            return math.nan
        if L.compiled is not None:
            margin, msg = L.compiled.margin(self.inp)
            if msg:
                self.log(msg, Status.WARNING)
            return margin
        L.pull_heat()
        T = self.inp[self._i_T] if L.heat is None else L.heat.coefficients
        return L.stability_margin(T, self._scalars(L))

    def _scalars(self, L: LoadedModel) -> tuple[float, ...]:
        """The piston scalars of the accepted inputs (formed here on the compiled path)."""
        if not self._s:
            self._s = L.scalars(self._cond, self.inp[self._i_alpha])
        return self._s

    def buckled(self) -> bool:
        L = self.loaded
        if L is not None and L.heat is not None:
            L.pull_heat()
            return L.heat.buckled()
        tb = None if L is None else L.model.buckling_t_ref
        return tb is not None and self.inp[self._i_T] >= tb

    def thermal_outputs(self) -> tuple[float, float, float, float]:
        """The wall temperatures of :data:`THERMAL_OUTPUT_NAMES` [K] (NaN before the model
        is loaded): of delta_T and the profile, or of the computed field."""
        L = self._ready() if self._dirty else self.loaded
        if L is None:
            return (math.nan,) * 4
        if L.heat_in_c:
            return L.compiled.field()[2]  # type: ignore[union-attr]
        if L.heat is not None:
            return L.heat.outputs()
        return L.profile.outputs(self.inp[self._i_T])

    # -- initialization -------------------------------------------------------------
    def _ready(self) -> LoadedModel | None:
        """The loaded model, (re)loading it if the parameters changed (None: failed)."""
        if self._dirty:
            self._dirty, self.loaded, self.init_error = False, None, None
            try:
                model, options = load_for_fmu(
                    self.params, self.overridden, self.spec_by_name, self.resources
                )
                self.loaded = LoadedModel(
                    model, self.out_names, self.input_specs, options, self.runtime
                )
            except Exception as e:
                self.init_error = str(e)
                return None
            self._z = np.zeros(self.loaded.ns + len(INPUT_NAMES))
            self._xbuf = np.zeros(self.loaded.ns)
            if self.loaded.compiled is not None:
                self.loaded.compiled.bind(self._z)
            elif self._runtime_note is not None:
                self.log(compiled.describe(self._runtime_note), Status.OK)
                self._runtime_note = None
            if self.loaded.n > self.n_exposed:
                self.log(
                    f"the model has {self.loaded.n} modes > {self.n_exposed}: Q[k] and "
                    f"q_modal[k] are exposed for k <= {self.n_exposed} only; all modes "
                    f"enter the other outputs.",
                    Status.WARNING,
                )
        return self.loaded

    def initialize(self) -> Status:
        """End of initialization mode: load the model, check the start inputs."""
        self.initialized = True
        L = self._ready()
        if L is None:
            self.log(
                f"{self.init_error}. Call fmi2Reset and set valid parameters (docs/fmu.md).",
                Status.ERROR,
            )
            return Status.ERROR
        errors = L.monitor.errors(self.inp) if not L.monitor.valid(self.inp) else []
        if not errors and L.heat is not None:
            why = L.heat.check(self.inp[self._cond_idx[0]], self.inp[self._i_alpha])
            errors = [why] if why else []
        if errors:
            self.log("invalid start values: " + "; ".join(errors), Status.ERROR)
            return Status.ERROR
        warned = L.monitor.update(self.inp, self._warn)
        if L.heat is not None:
            warned = L.heat.update_warnings(self.inp[self._i_T], self.time, self._warn) or warned
        return Status.WARNING if warned else Status.OK

    def _warn(self, msg: str) -> None:
        self.log(msg, Status.WARNING)

    # -- stepping -------------------------------------------------------------------
    def _reject(self, t: float, h: float, why: str) -> Status:
        self.log(
            f"{why}; doStep(t={t!r}, h={h!r}) returns fmi2Error, the state is kept at "
            f"t={self.time!r}.",
            Status.ERROR,
        )
        return Status.ERROR

    def step(self, t: float, h: float) -> Status:
        """One communication step [t, t + h] [s] with the inputs held."""
        L: LoadedModel | None = None
        warned_before: dict[str, bool] | None = None
        if self.fast is not None and self.fast.pending:
            return self._fast_finish(t, h)
        try:
            if not 0.0 < h < math.inf:
                return self._reject(
                    t,
                    h,
                    f"communication step size h = {h!r} s is not allowed (must be finite and > 0)",
                )
            L = self._ready() if self._dirty else self.loaded
            if L is None:
                return self._reject(t, h, f"the model is not initialized ({self.init_error})")
            if not self._accept(L):
                return self._reject(t, h, "; ".join(L.monitor.errors(self.inp)))
            heat, field, elapsed = L.heat, None, 0.0
            if heat is None:
                T: float | tuple[float, ...] = self.inp[self._i_T]
            elif L.heat_in_c:
                T = ()  # the C step advances the field (below)
            else:  # the field of the last update; the next one, if due, at these inputs
                why, T, field, elapsed = self._heat_advance(heat, h)
                if why is not None:
                    return self._reject(t, h, why)
            warned_before = L.monitor.warned  # update() replaces it, never mutates it
            cs = L.compiled
            # the compiled path checks the warnings in C, after its step (below)
            warned = cs is None and self._warn_due and L.monitor.update(self.inp, self._warn)
            key = self._key
            held = key == self.held
            rc = -1 if cs is None else cs.step(self.inp, h, held)
            if rc == 0:  # the compiled step wrote x into self._z, its outputs into y
                x = None  # its warnings: _compiled_warnings (below)
            elif rc in (compiled.HEAT, compiled.EDGE):  # no field update / edge flow: kept
                return self._reject(t, h, cs.why())  # type: ignore[union-attr]
            elif rc == compiled.OVERFLOW:
                x = self._xbuf
                x[0] = math.nan
            else:  # the Python stepper: the reference, and where the C step matrix failed
                if cs is not None:
                    warned = self._warn_due and L.monitor.update(self.inp, self._warn)
                if heat is not None and L.heat_in_c:  # from the C instance's field
                    L.pull_heat()
                    why, T, field, elapsed = self._heat_advance(heat, h)
                    if why is not None:
                        L.monitor.restore(warned_before)
                        return self._reject(t, h, why)
                x = L.stepper.step(
                    self._z,
                    h,
                    T,
                    self._scalars(L),
                    held,
                    out=self._xbuf,
                    held_t=held and T == self.held_t,
                )
            if x is not None and not max(x.max(), -x.min()) < X_MAX:  # NaN fails too
                L.monitor.restore(warned_before)  # a rejected step changes nothing
                return self._reject(
                    t,
                    h,
                    "the modal state is overflowing (|x| > 1e154: the "
                    "response of an unstable system has grown without bound)",
                )
        except StepMatrixOverflow:
            if L is not None and warned_before is not None:
                L.monitor.restore(warned_before)
            assert L is not None
            return self._reject(
                t, h, f"{self._overflow_cause(L, h)} makes the step matrix overflow"
            )
        except Exception as e:  # never let an exception reach pythonfmu
            if L is not None and warned_before is not None:
                L.monitor.restore(warned_before)
            return self._reject(t, h, f"internal error {type(e).__name__}: {e}")
        if x is None:
            # the C buffer itself (indexable; rewritten only by a successful call)
            self._y, self._y_valid = L.compiled.y, True  # type: ignore[union-attr]
        else:
            self._z[: L.ns] = x
            self._y_valid = False
        self._warn_due = False
        self.held, self.time = key, t + h
        self.held_t = T if heat is None else None  # type: ignore[assignment]
        if x is None:  # the compiled step: its warnings, then the shim may serve the next
            warned = self._compiled_warnings(L, L.compiled.warn.value)  # type: ignore[union-attr]
            if self.fast is not None:
                self._fast_arm(L)
        elif heat is not None:
            if field is None:
                heat.elapsed = elapsed
            else:
                heat.commit(field, elapsed)
            L.push_heat()
            warned = heat.update_warnings(self.inp[self._i_T], self.time, self._warn) or warned
        return Status.WARNING if warned else Status.OK

    def _heat_advance(
        self, heat: AerodynamicHeating, h: float
    ) -> tuple[str | None, tuple[float, ...], np.ndarray | None, float]:
        """The Python path's field over a step h [s] at the accepted inputs: (why the step
        is refused or None, the coefficients of the field that steps x, the new field if
        an update is due, the time elapsed since the update after the step)."""
        alpha = self.inp[self._i_alpha]
        why = heat.check(self._cond[0], alpha)
        if why is not None:
            return why, (), None, 0.0
        try:
            field, elapsed = heat.advance(h, *self._cond, alpha)
        except limits.InputError as e:
            return f"the temperature field cannot be advanced: {e}", (), None, 0.0
        return None, heat.coefficients, field, elapsed

    def _compiled_warnings(self, L: LoadedModel, warn: int) -> bool:
        """After a compiled step whose warning bits (hsvrt_step's) are ``warn``: the
        monitor's and the computed field's episodes and messages, only where what holds
        changed (True: a warning was logged)."""
        warned = False
        if warn & ((1 << len(WARNING_KINDS)) - 1) != self._warn_bits(L.monitor.warned):
            warned = L.monitor.update(self.inp, self._warn)
        heat = L.heat
        if heat is not None and L.heat_in_c and warn >> len(WARNING_KINDS) != _heat_bits(heat):
            L.pull_heat()  # the warnings' messages and episodes: the Python code's
            warned = heat.update_warnings(self.inp[self._i_T], self.time, self._warn) or warned
        return warned

    def _known_bits(self, L: LoadedModel) -> int:
        """The warning bits of the episodes this instance holds, as hsvrt_step's."""
        bits = self._warn_bits(L.monitor.warned)
        if L.heat is not None and L.heat_in_c:
            bits |= _heat_bits(L.heat) << len(WARNING_KINDS)
        return bits

    # -- the shim's fast path (hsvcs.fmu.fastpath) --------------------------------------
    def attach_fast(
        self,
        binary: str | Path,
        input_vrs: Mapping[int, int],
        output_vrs: Mapping[int, int],
        other_vrs: Mapping[int, str] | None = None,
    ) -> bool:
        """Take the fast-path block of the shim ``binary`` being instantiated (call from the
        slave's constructor), with the value references of :attr:`input_names` and
        :attr:`out_names` (vr -> position) and, served in C too, of ``other_vrs`` (vr ->
        name: stability_margin, the :data:`THERMAL_OUTPUT_NAMES`); False (and no fast
        path) if there is none, or the compiled runtime is not used
        (:data:`compiled.FORCE_ENV`)."""
        if self.runtime is None or len(self.inp) > fastpath.NIN:
            return False
        codes = {"stability_margin": fastpath.MARGIN}
        codes.update({n: fastpath.WALL - k for k, n in enumerate(THERMAL_OUTPUT_NAMES)})
        other = {vr: codes[n] for vr, n in (other_vrs or {}).items() if n in codes}
        if any(not 0 <= vr < fastpath.NVR for vr in (*input_vrs, *output_vrs, *other)):
            return False
        b = fastpath.attach(binary)
        if b is None:
            return False
        for i in range(fastpath.NVR):
            b.in_slot[i] = b.out_slot[i] = -1
        for vr, i in input_vrs.items():
            b.in_slot[vr] = i
        for vr, i in output_vrs.items():
            b.out_slot[vr] = i
        for vr, code in other.items():
            b.out_slot[vr] = code
        b.nin = len(self.inp)
        b.i_mach, b.i_q, b.i_a = self._cond_idx
        b.i_T = self._i_T
        self._fast_fail = fastpath.fail_sync()
        self._fast_sync = fastpath.SYNC(self._fast_pull)
        b.sync = ctypes.cast(self._fast_sync, ctypes.c_void_p).value
        self.fast = b
        return True

    def _fast_arm(self, L: LoadedModel) -> None:
        """After a compiled step: publish the state the shim needs and let it serve."""
        b, cs = self.fast, L.compiled
        assert b is not None and cs is not None
        n = len(self.inp)
        b.inp[:n] = self.inp
        b.time, b.held_t = self.time, self.inp[self._i_T]
        b.held[:] = self._key
        b.i_alpha = self._i_alpha if L.local else -1  # classical: held[3] = 0
        b.has_held = b.checked = b.y_valid = 1
        b.known, b.served, b.pending = self._known_bits(L), 0, 0
        b.nout = b.ycap = len(cs.y)  # y: the compiled stepper's buffer of its outputs
        b.rt, b.z, b.y, b.step = cs.handle, self._z.ctypes.data, cs._yp, cs.step_address
        # stability_margin and the computed field's wall temperatures: the slave's C calls
        b.margin = cs.margin_address
        b.walls = cs.walls_address if L.heat_in_c else None
        b.armed = 1

    def _fast_pull(self) -> int:
        """The shim's sync callback: take over the state its C path changed (the inputs,
        the time, the held condition, whether the inputs are checked and y current); 0, or 1
        if that failed (the shim then refuses every call until fmi2Reset: the C path has
        already moved x and the field, so no state can be claimed kept)."""
        try:
            b, L = self.fast, self.loaded
            assert b is not None and L is not None and L.compiled is not None
            if self._fast_fail:
                raise RuntimeError(f"{fastpath.ENV}={fastpath.FAIL_SYNC} (a test hook)")
            inp = self.inp
            inp[:] = b.inp[: len(inp)]
            self.time = b.time
            self.held = (b.held[0], b.held[1], b.held[2], b.held[3]) if b.has_held else None
            self.held_t = b.held_t if L.heat is None else None
            self._warn_due = False
            self._checked = bool(b.checked)
            if self._checked:
                self._take_inputs(L)
                self._s = ()
            self._y_valid = bool(b.y_valid)
            if self._y_valid:
                self._y = L.compiled.y
        except BaseException as e:  # never into the shim: it refuses every call from here
            self._fast_error = f"{type(e).__name__}: {e}"
            self.fast = None  # never armed again (a new slave after fmi2Reset)
            return 1
        return 0

    def _fast_finish(self, t: float, h: float) -> Status:
        """fmi2DoStep forwarded by the shim after it stepped (``pending``: the warnings
        changed): the step's warnings. (A failed sync never gets here: the shim refuses.)"""
        b, L = self.fast, self.loaded
        assert b is not None
        b.pending = 0
        if L is None:  # unreachable: the block is armed only after a compiled step
            self.log(
                f"internal error of the fast path at doStep(t={t!r}, h={h!r}): no model",
                Status.ERROR,
            )
            return Status.ERROR
        warned = self._compiled_warnings(L, b.warn)
        self._fast_arm(L)
        return Status.WARNING if warned else Status.OK

    def _warn_bits(self, warned: Mapping[str, bool]) -> int:
        """The episodes ``warned`` (the monitor's, replaced on every change) as the compiled
        step's bits (k: WARNING_KINDS[k]), cached for the last map."""
        if warned is not self._wbits[0]:
            bits = sum(1 << k for k, kind in enumerate(WARNING_KINDS) if warned[kind])
            self._wbits = (warned, bits)
        return self._wbits[1]

    def _overflow_cause(self, L: LoadedModel, h: float) -> str:
        """Which of h and the inputs made the step matrix overflow (an error path only):
        h if the step at the start inputs overflows too; else each input that overflows
        it alone (the others at their start values, h at most the default step); else
        all the inputs away from their start values together, with h."""
        h_ref = min(h, DEFAULT_EXPERIMENT.step_size)
        start = {s.name: float(s.start) for s in self.input_specs}
        names = (
            ("delta_T", "mach", "q_inf", "a_inf") if L.heat is None else ("mach", "q_inf", "a_inf")
        )
        L.pull_heat()
        field = None if L.heat is None else L.heat.coefficients

        def overflows(step: float, values: Mapping[str, float]) -> bool:
            cond = (values["mach"], values["q_inf"], values["a_inf"])
            try:
                L.stepper.exact(
                    step,
                    values["delta_T"] if field is None else field,
                    L.ss.scalars(*cond, values["alpha"]),
                )
            except (StepMatrixOverflow, ArithmeticError, ValueError):
                return True
            return False

        def said(name: str) -> str:
            unit = self.spec_by_name[name].unit
            return f"input '{name}' = {self.inp[self.input_index[name]]!r}" + (
                f" {unit}" if unit else ""
            )

        step_h = f"communication step size h = {h!r} s"
        if overflows(h, start):
            return step_h
        actual = {n: self.inp[self.input_index[n]] for n in start}
        alone = [
            n for n in names if actual[n] != start[n] and overflows(h_ref, {**start, n: actual[n]})
        ]
        if not alone:
            alone = [n for n in names if actual[n] != start[n]]
            return ", ".join([*map(said, alone), step_h]) + " together"
        return ", ".join(map(said, alone))

    # -- FMU state ------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """The full FMU state (a JSON-able copy)."""
        self._ready()  # in initialization mode the model may not be loaded yet
        if self.loaded is not None:
            self.loaded.pull_heat()
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "time": self.time,
            "x": self.x.tolist(),
            "inputs": dict(zip(self.input_names, self.inp, strict=False)),
            "held": None if self.held is None else list(self.held),
            "held_delta_T": self.held_t,
            "params": dict(self.params),
            "overridden": sorted(self.overridden),
            "initialized": self.initialized,
            "warned": {} if self.loaded is None else dict(self.loaded.monitor.warned),
            "heating": None
            if self.loaded is None or self.loaded.heat is None
            else self.loaded.heat.state(),
        }

    def set_state(self, s: Mapping[str, Any]) -> None:
        """Restore a state of :meth:`get_state` (possibly another instance's); raises
        ValueError (the adapter keeps the previous state) if it does not fit."""
        if s.get("format") != STATE_FORMAT or s.get("version") not in STATE_VERSIONS_READ:
            raise ValueError(
                f"not an HSVControlSurface FMU state of this version ({STATE_VERSION}, or "
                f"{STATE_VERSION_UPGRADED})" + (f" ({s['error']})" if "error" in s else "")
            )
        check_state(s, self.spec_by_name)  # all of it before anything changes
        params, over = dict(s["params"]), set(s["overridden"])
        if params != self.params or over != self.overridden:
            self.params, self.overridden, self._dirty = params, over, True
        self.initialized = bool(s.get("initialized", True))
        L = self._ready()
        x = np.array(s["x"], dtype=float)
        if L is None or x.shape != (L.ns,):
            raise ValueError(f"the FMU state does not fit the model ({self.init_error or x.size})")
        for k, v in s["inputs"].items():
            self.inp[self.input_index[k]] = float(v)
        self._z[: L.ns] = x
        self.time = float(s["time"])
        held = s["held"]
        if held is not None and len(held) == 3:  # version 5: alpha of that step unknown
            # classical: 0, the same steps bit for bit; local: a moving step comes next
            held = None if L.local else [*held, 0.0]
        self.held = None if held is None else tuple(float(v) for v in held)  # type: ignore[assignment]
        held_t = s.get("held_delta_T")
        self.held_t = None if held_t is None else float(held_t)
        if L.heat is not None:
            if not isinstance(s.get("heating"), Mapping):
                raise ValueError("the FMU state has no temperature field (heating = 'aerodynamic')")
            L.heat.restore(s["heating"])
            L.push_heat()
        L.monitor.restore(s["warned"])
        self.inputs_changed()


def _heat_bits(heat: AerodynamicHeating) -> int:
    """The computed field's warning episodes as hsvrt_step's bits above the monitor's."""
    return sum(1 << k for k, on in enumerate(heat.warned.values()) if on)


STATE_KEYS = frozenset(
    ("format", "version", "time", "x", "inputs", "held", "held_delta_T", "params")
    + ("overridden", "initialized", "warned", "heating")
)
MAX_STATE_BYTES = 1 << 24  # a state is a few kB (the field: a few hundred numbers)


def _number(what: str, v: Any, finite: bool = True) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"the FMU state's {what} = {v!r} is not a number")
    if finite and not math.isfinite(v):
        raise ValueError(f"the FMU state's {what} = {v!r} is not finite")
    return float(v)


def _numbers(what: str, v: Any, max_len: int) -> None:
    if not isinstance(v, list) or len(v) > max_len:
        raise ValueError(f"the FMU state's {what} is not a list of at most {max_len} numbers")
    for i, e in enumerate(v):
        _number(f"{what}[{i}]", e)


def _flags(what: str, v: Any, kinds: Collection[str]) -> None:
    if not isinstance(v, dict) or not set(v) <= set(kinds):
        raise ValueError(f"the FMU state's {what} is not a map of {', '.join(kinds)} to booleans")
    for k, e in v.items():
        if not isinstance(e, bool):
            raise ValueError(f"the FMU state's {what}[{k!r}] = {e!r} is not a boolean")


def check_state(s: Mapping[str, Any], specs: Mapping[str, VarSpec]) -> None:
    """Check a decoded FMU state field by field, as the native FMU's deserializer does
    (the keys, every number finite, the sizes, the parameters' values and kinds, the
    held condition within the inputs' ranges); raises ValueError naming the field. The
    sizes that depend on the model (x, the field) are checked when it is loaded."""
    if set(s) != STATE_KEYS:
        raise ValueError(
            f"the FMU state's keys {sorted(s)} are not those of format {STATE_FORMAT!r} "
            f"version {STATE_VERSION}"
        )
    _number("time", s["time"])
    _numbers("x", s["x"], 2 * limits.N_MODES_MAX)
    inputs = [n for n, v in specs.items() if v.causality == "input"]
    if not isinstance(s["inputs"], dict) or set(s["inputs"]) != set(inputs):
        raise ValueError(f"the FMU state's inputs are not the FMU's ({', '.join(inputs)})")
    for k, v in s["inputs"].items():
        _number(f"input {k!r}", v, finite=False)  # as by fmi2SetReal: checked at the next step
    if not isinstance(s["initialized"], bool):
        raise ValueError(f"the FMU state's initialized = {s['initialized']!r} is not a boolean")
    over = s["overridden"]
    if (
        not isinstance(over, list)
        or not all(isinstance(k, str) for k in over)
        or len(set(over)) != len(over)
        or not set(over) <= set(PARAMETER_NAMES)
    ):
        raise ValueError(f"the FMU state's overridden = {over!r} are not parameter names")
    params = s["params"]
    if not isinstance(params, dict) or set(params) != set(PARAMETER_NAMES):
        raise ValueError("the FMU state's params are not the FMU's parameters")
    if not isinstance(params["config"], str):
        raise ValueError(f"the FMU state's parameter 'config' = {params['config']!r} is not text")
    try:
        check_parameters(params, set(over) | set(PARAMETER_NAMES), specs)
    except ValueError as e:
        raise ValueError(f"the FMU state's {e}") from None
    if s["held"] is not None:
        held = s["held"]
        names = ("mach", "q_inf", "a_inf", "alpha")[: 3 if s["version"] == 5 else 4]
        if not isinstance(held, list) or len(held) != len(names):
            raise ValueError(f"the FMU state's held = {held!r} is not ({', '.join(names)})")
        for name, v in zip(names, held, strict=True):
            if not specs[name].range.contains(_number(f"held {name!r}", v)):
                raise ValueError("the FMU state's held " + specs[name].range.message(repr(name), v))
    if s["held_delta_T"] is not None:
        t = _number("held_delta_T", s["held_delta_T"])
        if not specs["delta_T"].range.contains(t):
            raise ValueError("the FMU state's " + specs["delta_T"].range.message("held_delta_T", t))
    _flags("warned", s["warned"], WARNING_KINDS)
    heat = s["heating"]
    if heat is not None:
        if not isinstance(heat, dict) or set(heat) != {"field", "elapsed", "warned"}:
            raise ValueError("the FMU state's heating is not (field, elapsed, warned)")
        _numbers("heating field", heat["field"], 1 << 16)
        if _number("heating elapsed", heat["elapsed"]) < 0.0:
            raise ValueError(f"the FMU state's heating elapsed = {heat['elapsed']!r} s is < 0")
        _flags("heating warned", heat["warned"], HEATING_WARNINGS)


def state_to_bytes(state: Mapping[str, Any]) -> bytes:
    """Serialize an FMU state (JSON; floats round-trip exactly)."""
    return json.dumps(state, allow_nan=True, separators=(",", ":")).encode("utf-8")


def state_from_bytes(data: bytes) -> dict[str, Any]:
    """Inverse of :func:`state_to_bytes`; raises ValueError on foreign data (the fields
    are checked by :func:`check_state` when the state is set)."""
    if len(data) > MAX_STATE_BYTES:
        raise ValueError(f"{len(data)} bytes are too many for an FMU state")
    state = json.loads(bytes(data).decode("utf-8"))
    if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
        raise ValueError("not a serialized HSVControlSurface FMU state")
    return state
