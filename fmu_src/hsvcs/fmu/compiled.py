"""The pythonfmu FMU's compiled runtime (issue 21; docs/fmu.md, "Compiled runtime").

``libhsvcs_runtime.so``, built with the FMU into its resources/ by hsvcs build-fmu
(:func:`hsvcs.native.build.build_runtime`), is the native FMU's held-input stepper
(``hsvcs/native/c/hsvcs_model.c`` with ``runtime_api.c``) over a configuration handed in
at run time. This module loads it by path with ctypes and fills its tables from the
:class:`hsvcs.model.system.ReducedModel` the slave already built (:func:`config_arrays`:
the one packing of those tables, also used by the native FMU's generator), and
:class:`CompiledStepper` steps one FMU instance: one ctypes call per step into
preallocated buffers, which writes the new modal state into the slave's own ``[x; u]``
buffer and the exposed outputs after the step.

The Python stepper (:class:`hsvcs.fmu.stepper.HeldInputStepper`) stays the reference and
the fallback: the slave (:class:`hsvcs.fmu.slave.SlaveCore`) takes the compiled path only
for what the C code supports (n <= ``hsvrt_nmax()`` modes; both heating modes), and the
Python path when the library is missing or does not load (it says so once in its log),
or when :data:`FORCE_ENV` = ``python``. Both aerodynamic theories run in C: with
``aero_theory = 'local'`` the C edge flow (``native/c/edgeflow.c``) at the input alpha
weights the same tables, as in the native FMU (``hsvrt_set_local``).

The FMU state stays the slave's (x, the inputs, the held condition, the time): a step
is a pure function of them on either path, so a restored state continues bit for bit.

This module does not import hsvcs.native (a layer above): it only loads a file.
"""

from __future__ import annotations

import ctypes
import os
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..model.system import ReducedModel

__all__ = [
    "ABI",
    "FORCE_ENV",
    "LIBRARY",
    "CompiledStepper",
    "CompiledThermal",
    "RuntimeLibrary",
    "config_arrays",
    "thermal_tables",
    "describe",
    "forced",
    "load_runtime",
]

#: the C API version this module speaks (runtime_api.c, HSVRT_ABI)
ABI = 3
#: the library's file name in the FMU's resources/
LIBRARY = "libhsvcs_runtime.so"
#: environment variable: ``python`` makes every FMU instance use the Python stepper
FORCE_ENV = "HSVCS_FMU_RUNTIME"
#: hsvrt_step's results besides 0 (runtime_api.c)
OVERFLOW = 1000  # the new state is not below the bound (or NaN): nothing written
BAD_CALL = 1001  # h, an input or the state not finite / outside the ranges
HEAT = 1002  # aerodynamic mode: the field cannot be advanced (CompiledStepper.why)
EDGE = 1003  # local piston theory: no edge flow at the inputs (detached, subsonic, vacuum; .why)
MARGIN_MSG = 1004  # hsvrt_margin: NaN at the instance's first failure, with its message

_P = ctypes.c_void_p


def config_arrays(model: ReducedModel) -> tuple[tuple[str, np.ndarray], ...]:
    """The tables of ``model`` as the native C model reads them (hsvcs_model.h,
    ``HsvConfig``), in this order, each C-contiguous float64: K, KT1 (n x n) [1/s^2],
    [1/(s^2 K)]; the aerodynamic damping, stiffness (3 x (n+2) x n) and forcing
    (3 x (n+2) x 2) stacked over the powers p = 0, 1, 2 of the thickness slope; the
    inertial coupling (n x 2), the tip row (n) and the structural damping's diagonal
    2 zeta_k |omega_k| (n) [1/s]."""
    ops, n = model.ops, int(model.n)
    arrays = (
        ("K", ops.K),
        ("KT1", ops.KT1),
        ("damping", ops.aero.damping),
        ("stiffness", ops.aero.stiffness),
        ("forcing", ops.aero.forcing),
        ("inertial", ops.inertial),
        ("tip", ops.tip),
        ("cs", model.structural_damping.diagonal()),
    )
    shapes = {
        "K": (n, n),
        "KT1": (n, n),
        "damping": (3, n + 2, n),
        "stiffness": (3, n + 2, n),
        "forcing": (3, n + 2, 2),
        "inertial": (n, 2),
        "tip": (n,),
        "cs": (n,),
    }
    out = []
    for name, a in arrays:
        a = np.ascontiguousarray(a, dtype=float)
        if a.shape != shapes[name]:
            raise ValueError(f"table {name!r} has shape {a.shape}, expected {shapes[name]}")
        out.append((name, a))
    return tuple(out)


@dataclass(frozen=True)
class ThermalTables:
    """The aerodynamic mode's thermal model as the C code reads it (aeroheat.h,
    ``HsvThermal``): the sizes, the scalars and the tables by name, in that struct's
    order (:func:`thermal_tables`)."""

    n_cells: int
    nkt: int
    scalars: tuple[tuple[str, float], ...]
    arrays: tuple[tuple[str, np.ndarray], ...]


def thermal_tables(coupling: Any) -> ThermalTables:
    """The thermal model of a :class:`hsvcs.model.coupling.ThermalCoupling` (the one
    :class:`hsvcs.fmu.heating.AerodynamicHeating` builds) packed for the C code: the
    scalars chord [m], tau_w, Re_tr, T_0 [K], k h / dx^2 [W/(m^2 K)], rho c h
    [J/(m^2 K)], 2 eps sigma [W/(m^2 K^4)], the exponents m of the laminar and turbulent
    regimes, their weight factors 1/(m dx) [1/m] and the profile norm; the tables: the
    cell edges' powers x^m (2 x (n_cells + 1)) [m^m], the Legendre projection (nkt x
    n_cells), the modal KT_j (nkt x n x n) [1/s^2 per K] and the profile weights
    (n_cells). The one packing: the native FMU's generator bakes the same
    (hsvcs.native.generator.thermal_data_c), the compiled runtime takes it at run time."""
    th = coupling.thermal
    g = th._grid
    xe = th.edges_eta * th.chord
    powers = np.stack([xe**mi for mi in g.m])  # as hsvcs.model.heating._Grid.of
    m0, m1 = (float(v) for v in g.m)
    w0, w1 = (float(v) for v in np.asarray(g.weight_factor).ravel())
    scalars = (
        ("chord", float(th.chord)),
        ("thickness_ratio", float(th.thickness_ratio)),
        ("transition_reynolds", float(th.transition_reynolds)),
        ("t0", float(th.initial_temperature)),
        ("kh_dx2", float(g.kh_dx2)),
        ("heat_capacity", float(g.heat_capacity)),
        ("radiation", float(g.radiation)),
        ("m_laminar", m0),
        ("m_turbulent", m1),
        ("weight_laminar", w0),
        ("weight_turbulent", w1),
        ("profile_norm", float(coupling.profile_norm)),
    )
    arrays = tuple(
        (name, np.ascontiguousarray(a, dtype=float))
        for name, a in (
            ("powers", powers),
            ("projection", coupling.projection),
            ("modal_kt", coupling.modal_kt),
            ("profile_weights", coupling.profile_weights),
        )
    )
    return ThermalTables(int(th.n_cells), int(coupling.degree) + 1, scalars, arrays)


class RuntimeLibrary:
    """The loaded library (its functions typed once) and its compile-time sizes."""

    def __init__(self, path: Path) -> None:
        lib = ctypes.CDLL(str(path))
        lib.hsvrt_abi.restype = ctypes.c_int
        abi = int(lib.hsvrt_abi())
        if abi != ABI:
            raise OSError(f"{path} speaks the runtime C API version {abi}, not {ABI}")
        for name in ("hsvrt_nmax", "hsvrt_nin", "hsvrt_nout"):
            getattr(lib, name).restype = ctypes.c_int
        lib.hsvrt_tables_len.restype = ctypes.c_size_t
        lib.hsvrt_tables_len.argtypes = [ctypes.c_int]
        lib.hsvrt_new.restype = _P
        lib.hsvrt_new.argtypes = [
            ctypes.c_int,
            ctypes.c_int,
            ctypes.c_double,
            ctypes.c_int,
            ctypes.c_double,
            ctypes.c_double,
            _P,
            ctypes.c_size_t,
            ctypes.c_double,
        ]
        lib.hsvrt_free.restype = None
        lib.hsvrt_free.argtypes = [_P]
        lib.hsvrt_step.restype = ctypes.c_int
        lib.hsvrt_step.argtypes = [_P, _P, _P, ctypes.c_int, ctypes.c_double, _P, _P]
        lib.hsvrt_outputs.restype = ctypes.c_int
        lib.hsvrt_outputs.argtypes = [_P, _P, _P, _P]
        lib.hsvrt_set_thermal.restype = ctypes.c_int
        lib.hsvrt_set_thermal.argtypes = [
            _P,
            ctypes.c_int,
            ctypes.c_int,
            _P,
            _P,
            ctypes.c_size_t,
            ctypes.c_double,
        ]
        lib.hsvrt_why.restype = ctypes.c_char_p
        lib.hsvrt_why.argtypes = [_P]
        lib.hsvrt_get_field.restype = ctypes.c_int
        lib.hsvrt_get_field.argtypes = [_P, _P, ctypes.c_int, _P, _P]
        lib.hsvrt_set_field.restype = ctypes.c_int
        lib.hsvrt_set_field.argtypes = [_P, _P, ctypes.c_int, ctypes.c_double]
        lib.hsvrt_set_local.restype = ctypes.c_int
        lib.hsvrt_set_local.argtypes = [_P, ctypes.c_int]
        lib.hsvrt_edge_ok.restype = ctypes.c_int
        lib.hsvrt_edge_ok.argtypes = [_P, _P]
        lib.hsvrt_margin.restype = ctypes.c_int
        lib.hsvrt_margin.argtypes = [_P, _P, _P, ctypes.c_char_p, ctypes.c_size_t]
        lib.hsvrt_walls.restype = ctypes.c_int
        lib.hsvrt_walls.argtypes = [_P, _P]
        self.lib, self.path = lib, path
        self.nmax, self.nin, self.nout = lib.hsvrt_nmax(), lib.hsvrt_nin(), lib.hsvrt_nout()


_LOADED: dict[str, RuntimeLibrary] = {}


def forced() -> bool:
    """True if :data:`FORCE_ENV` asks for the Python stepper."""
    return os.environ.get(FORCE_ENV, "").strip().lower() == "python"


def load_runtime(path: str | Path | None) -> tuple[RuntimeLibrary | None, str]:
    """The library at ``path`` (loaded once per process and path) and "", or None and why
    not (no path, :data:`FORCE_ENV`, a missing file, a library that does not load or
    speaks another API version)."""
    if forced():
        return None, f"{FORCE_ENV}=python is set"
    if path is None:
        return None, "no compiled runtime was given"
    p = Path(path)
    key = os.path.realpath(p)
    if key in _LOADED:
        return _LOADED[key], ""
    if not p.is_file():
        return None, f"{p} is missing (no C compiler when the FMU was built?)"
    try:
        lib = RuntimeLibrary(p)
    except (OSError, AttributeError) as e:
        return None, f"{p} does not load ({e})"
    _LOADED[key] = lib
    return lib, ""


class CompiledStepper:
    """One FMU instance's compiled stepper: the C runtime instance of ``model``, stepping
    the slave's ``[x; u]`` buffer in place (:meth:`bind`).

    ``n_exposed``: the exposed Q[k], q_modal[k] (must be the library's); ``x_max``: a step
    whose new state has an entry with ``|x| >= x_max`` (or NaN) is refused
    (:data:`OVERFLOW`). Raises ValueError if the library cannot step this model."""

    def __init__(
        self, rt: RuntimeLibrary, model: ReducedModel, n_exposed: int, x_max: float
    ) -> None:
        n = int(model.n)
        if not 1 <= n <= rt.nmax:
            raise ValueError(f"{n} modes: the compiled runtime steps 1 to {rt.nmax}")
        if rt.nout != 3 + 2 * int(n_exposed):
            raise ValueError(
                f"the compiled runtime exposes {(rt.nout - 3) // 2} modes, the FMU {n_exposed}"
            )
        tables = np.concatenate([a.ravel() for _, a in config_arrays(model)])
        if tables.size != rt.lib.hsvrt_tables_len(n):
            raise ValueError(f"{tables.size} table entries: the runtime expects another layout")
        tb = model.buckling_t_ref
        d = model.config.discretization
        handle = rt.lib.hsvrt_new(
            n,
            int(d.piston_order),
            float(d.gamma),
            int(tb is not None),
            float(tb or 0.0),
            float(model.config.airfoil.thickness_ratio),
            tables.ctypes.data,
            tables.size,
            float(x_max),
        )
        if not handle:
            raise ValueError("the compiled runtime refused the model's tables (not finite?)")
        self.rt, self.n, self.handle = rt, n, handle
        self._finalizer = weakref.finalize(self, rt.lib.hsvrt_free, handle)
        #: aero_theory = 'local': the C edge flow at the input alpha weights the same tables
        self.local = model.theory == "local"
        if self.local and rt.lib.hsvrt_set_local(handle, 1) != 0:
            raise ValueError(
                "the compiled runtime refused local piston theory (thickness_ratio = "
                f"{model.config.airfoil.thickness_ratio!r} is not in [0, 1))"
            )
        self._step_fn, self._out_fn = rt.lib.hsvrt_step, rt.lib.hsvrt_outputs
        self._edge_fn = rt.lib.hsvrt_edge_ok
        self.inp = (ctypes.c_double * rt.nin)()  # the inputs of the call (copied in)
        self.y = (ctypes.c_double * rt.nout)()  # the outputs after the last call
        #: after a step: the validity warnings that hold at its inputs, bit k for
        #: hsvcs.fmu.monitor.WARNING_KINDS[k] (the native FMU's checks, in C)
        self.warn = ctypes.c_int(0)
        self._ip, self._yp = ctypes.addressof(self.inp), ctypes.addressof(self.y)
        self._wp = ctypes.addressof(self.warn)
        self._zp = 0
        self._margin_fn = rt.lib.hsvrt_margin  # margin(): its result and message buffers
        self._mv = ctypes.c_double(0.0)
        self._mp = ctypes.addressof(self._mv)
        self._msg = ctypes.create_string_buffer(1024)

    def bind(self, z: np.ndarray) -> None:
        """Step ``z = [x; u]`` (float64, C-contiguous, 2 n + 5; kept by the caller) in place."""
        if z.dtype != np.float64 or not z.flags.c_contiguous or z.size < 2 * self.n:
            raise ValueError("the state buffer must be a contiguous float64 [x; u]")
        self._z = z  # keeps it alive
        self._zp = z.ctypes.data

    def step(self, inp: Sequence[float], h: float, held: bool) -> int:
        """One step h [s] at the inputs ``inp`` (value-reference order, checked by the
        caller); ``held``: the flight condition was also held over the previous step.
        0: x advanced, :attr:`y` the outputs there and :attr:`warn` the warnings that hold;
        else nothing changed: :data:`OVERFLOW`, :data:`BAD_CALL`, :data:`HEAT` or
        :data:`EDGE` (:meth:`why` says why) or the step matrix could not be formed."""
        self.inp[:] = inp
        return int(self._step_fn(self.handle, self._zp, self._ip, held, h, self._yp, self._wp))

    @property
    def step_address(self) -> int:
        """The address of the library's hsvrt_step (the shim's fast path calls it)."""
        return int(ctypes.cast(self._step_fn, ctypes.c_void_p).value or 0)

    def edge_ok(self, inp: Sequence[float]) -> bool:
        """Local piston theory: True if the edge flow forms at the inputs ``inp`` (in their
        ranges, checked by the caller), False at a detached shock, subsonic flow behind a
        shock or an expansion to vacuum (the C check of :meth:`step`, which then finds the
        edge flow cached; :meth:`why` its message). The classical theory: True."""
        self.inp[:] = inp
        return self._edge_fn(self.handle, self._ip) == 0

    def edge_error(self, inp: Sequence[float]) -> str | None:
        """:meth:`edge_ok` as None or the C message (the monitor's ``edge_check``)."""
        return None if self.edge_ok(inp) else self.why()

    def set_thermal(self, coupling: Any, interval: float) -> None:
        """Step the aerodynamic mode: the field of ``coupling`` (:func:`thermal_tables`)
        kept in the C instance, updated every ``interval`` [s] (thermal_step), uniform at
        T_0 to start. Raises ValueError if the C code does not take these tables."""
        tt = thermal_tables(coupling)
        sc = np.array([v for _, v in tt.scalars])
        tables = np.concatenate([a.ravel() for _, a in tt.arrays])
        rc = self.rt.lib.hsvrt_set_thermal(
            self.handle, tt.n_cells, tt.nkt, sc.ctypes.data, tables.ctypes.data, tables.size,
            float(interval),
        )  # fmt: skip
        if rc != 0:
            raise ValueError(
                f"the compiled runtime refused the thermal model ({tt.n_cells} cells, "
                f"{tt.nkt} coefficients)"
            )
        self.n_cells = tt.n_cells
        self._field = np.zeros(tt.n_cells)
        self._elapsed = ctypes.c_double(0.0)
        self._heat_out = (ctypes.c_double * 4)()

    def why(self) -> str:
        """The message of the last call that returned :data:`HEAT` or :data:`EDGE`."""
        return bytes(self.rt.lib.hsvrt_why(self.handle) or b"").decode("utf-8", "replace")

    def field(self) -> tuple[np.ndarray, float, tuple[float, float, float, float]]:
        """The C instance's field [K] (a copy), the time elapsed since its update [s] and
        its (T_wall_max, T_wall_mean, T_leading_edge, delta_T_equivalent) [K]."""
        rc = self.rt.lib.hsvrt_get_field(
            self.handle, self._field.ctypes.data, self.n_cells,
            ctypes.addressof(self._elapsed), ctypes.addressof(self._heat_out),
        )  # fmt: skip
        if rc != 0:
            raise ValueError("the compiled runtime has no temperature field")
        return self._field.copy(), self._elapsed.value, tuple(self._heat_out)

    def set_field(self, field: np.ndarray, elapsed: float) -> None:
        """Make ``field`` [K] and ``elapsed`` [s] the C instance's (ValueError if they do
        not fit: the instance is then unchanged)."""
        f = np.ascontiguousarray(field, dtype=float)
        if f.size != self.n_cells or self.rt.lib.hsvrt_set_field(
            self.handle, f.ctypes.data, self.n_cells, float(elapsed)
        ):
            raise ValueError(f"the temperature field of {f.size} cells does not fit")

    def outputs(self, inp: Sequence[float]) -> bool:
        """:attr:`y` at the bound state and the inputs ``inp``; False if they are invalid."""
        self.inp[:] = inp
        return self._out_fn(self.handle, self._zp, self._ip, self._yp) == 0

    def margin(self, inp: Sequence[float]) -> tuple[float, str]:
        """The stability margin -max Re eig(A) [1/s] at the inputs ``inp`` (checked by the
        caller) and the instance's field (aerodynamic mode), by the native FMU's C code
        (``hsvrt_margin``: cached under its full key, QR iteration), and "" or the warning
        of the instance's first failure (NaN: A not finite, or no convergence; the
        message is given once). NaN and "" at inputs the C checks refuse."""
        self.inp[:] = inp
        rc = self._margin_fn(self.handle, self._ip, self._mp, self._msg, len(self._msg))
        text = self._msg.value.decode("utf-8", "replace") if rc == MARGIN_MSG else ""
        return self._mv.value, text

    @property
    def margin_address(self) -> int:
        """The address of the library's hsvrt_margin (the shim's fast path calls it)."""
        return int(ctypes.cast(self._margin_fn, ctypes.c_void_p).value or 0)

    @property
    def walls_address(self) -> int:
        """The address of the library's hsvrt_walls (the shim's fast path calls it)."""
        return int(ctypes.cast(self.rt.lib.hsvrt_walls, ctypes.c_void_p).value or 0)


def describe(why: str) -> str:
    """The one log line of an FMU instance that steps on the Python path."""
    return (
        f"compiled runtime not used ({why}): the held-input stepper runs in Python "
        "(same results to rounding; a moving-condition step costs several times more: README, "
        "which FMU)"
    )


#: a step row of :class:`CompiledThermal`: h [s], mach, q_inf [Pa], a_inf [m/s], alpha [rad]
STEP_COLUMNS = 5


class CompiledThermal:
    """The chordwise field of a :class:`hsvcs.model.coupling.ThermalCoupling` stepped by the
    library's thermal-only instance (``hsvrt_thermal_*``, runtime_api.c): the same ROS2
    step at the same condition as :meth:`hsvcs.model.heating.PlateThermal.step` after
    :meth:`~hsvcs.model.heating.PlateThermal.condition` (aeroheat.c, equal to rounding).

    Called as ``advance(field, steps)`` (steps: rows of :data:`STEP_COLUMNS`, one ROS2
    step each): the new field [K]. A call the C code refuses (a detached shock, an
    expansion to vacuum, a step that fails) is redone by ``fallback`` (same signature:
    the Python path), which raises the Python model's own error or returns its field.
    Raises ValueError if the library has no thermal-only instance or more cells than it
    takes (:attr:`cells_max`)."""

    def __init__(self, rt: RuntimeLibrary, coupling: Any, fallback: Any) -> None:
        lib = rt.lib
        try:
            lib.hsvrt_thermal_cells_max.restype = ctypes.c_int
            lib.hsvrt_thermal_new.restype = _P
            lib.hsvrt_thermal_new.argtypes = [
                ctypes.c_int, _P, ctypes.c_size_t, _P, ctypes.c_size_t
            ]  # fmt: skip
            lib.hsvrt_thermal_free.restype = None
            lib.hsvrt_thermal_free.argtypes = [_P]
            lib.hsvrt_thermal_steps.restype = ctypes.c_int
            lib.hsvrt_thermal_steps.argtypes = [_P, _P, ctypes.c_int, ctypes.c_int, _P, _P]
            lib.hsvrt_thermal_why.restype = ctypes.c_char_p
            lib.hsvrt_thermal_why.argtypes = [_P]
        except AttributeError as e:
            raise ValueError(f"{rt.path} has no thermal-only instance ({e})") from None
        self.cells_max = int(lib.hsvrt_thermal_cells_max())
        tt = thermal_tables(coupling)
        if not 2 <= tt.n_cells <= self.cells_max:
            raise ValueError(
                f"{tt.n_cells} cells: the compiled runtime steps 2 to {self.cells_max}"
            )
        sc = np.array([v for _, v in tt.scalars])
        powers = dict(tt.arrays)["powers"]
        handle = lib.hsvrt_thermal_new(
            tt.n_cells, sc.ctypes.data, sc.size, powers.ctypes.data, powers.size
        )
        if not handle:
            raise ValueError(
                "the compiled runtime refused the thermal model (a value not finite, or a "
                "scalar count other than its HSVRT_THERMAL_SCALARS)"
            )
        self.rt, self.handle, self.n_cells, self.fallback = rt, handle, tt.n_cells, fallback
        self._finalizer = weakref.finalize(self, lib.hsvrt_thermal_free, handle)
        self._done = ctypes.c_int(0)
        self._dp = ctypes.addressof(self._done)

    def __call__(self, field: np.ndarray, steps: np.ndarray) -> np.ndarray:
        out = np.array(field, dtype=float)  # a copy, stepped in place
        s = np.ascontiguousarray(steps, dtype=float)
        if s.ndim != 2 or s.shape[1] != STEP_COLUMNS or out.shape != (self.n_cells,):
            raise ValueError(
                f"steps {s.shape} and field {out.shape}: expected (k, {STEP_COLUMNS}) and "
                f"({self.n_cells},)"
            )
        if not s.shape[0]:
            return out
        fn = self.rt.lib.hsvrt_thermal_steps
        if fn(self.handle, out.ctypes.data, self.n_cells, s.shape[0], s.ctypes.data, self._dp):
            return np.asarray(self.fallback(field, steps), dtype=float)
        return out

    def why(self) -> str:
        """The message of the last call the C code refused."""
        return bytes(self.rt.lib.hsvrt_thermal_why(self.handle) or b"").decode("utf-8", "replace")
