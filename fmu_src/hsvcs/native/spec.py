"""The one place where the native FMU takes the FMU's interface and its message
texts from the pythonfmu runtime.

Imported: ``variable_specs`` / ``VarSpec`` (names, units, ranges, causalities,
dependencies, start values), ``enrich_model_description`` (UnitDefinitions,
TypeDefinitions, attributes, ModelStructure), ``DEFAULT_EXPERIMENT``,
``PARAMETER_NAMES``, the validity thresholds, the allowed temperature
profiles and heating modes, the wall-temperature outputs and their profile
numbers (:class:`hsvcs.fmu.heating.ProfileTemperatures`), the warning kinds and
the T-grid settings of the stepper (:func:`grid_settings`). Nothing else in
:mod:`hsvcs.native` imports the pythonfmu runtime.

Messages (:func:`messages`) are not copied: they are *generated* from the very
Python objects that write the pythonfmu FMU's messages, by running them on
symbolic values that print as markers:

- input errors: :meth:`hsvcs.fmu.monitor.ValidityMonitor.errors` (that is
  :meth:`hsvcs.model.limits.Range.message`) per input, out of range and not finite;
- warnings: :meth:`ValidityMonitor.update` (``WARNING_TEXTS``, the texts of
  :func:`hsvcs.model.limits.validity_issues` and the "reported once" suffix), with
  ``mach``, ``alpha``, ``delta_T``, the thickness ratio and the buckling
  temperature symbolic (``mach * thickness_ratio`` becomes a C expression);
- step errors, initialization errors, invalid start values, the overflow and
  the "more modes than exposed" warning: :class:`hsvcs.fmu.slave.SlaveCore` driven
  through its public methods with a logger that records;
- parameter errors: :func:`hsvcs.fmu.slave.check_parameters` (ranges directly; the
  String parameters ``temperature_profile`` and ``heating`` through SlaveCore).

Each marker becomes a printf conversion (``!r`` -> ``%s`` of a Python repr
computed in C by ``fmu_repr``, ``:g`` -> ``%g``, ``:.6g`` -> ``%.6g``), and the
arguments are kept in order with the format, so a change of wording (or of the
order of the values) in the Python runtime changes the native FMU's messages
at the next build. The few messages only the native FMU has (parameters fixed
at build time, embedded configurations, heating = 'aerodynamic', FMI misuse)
are written here.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ..fmu.heating import ProfileTemperatures
from ..fmu.variables import (
    DEFAULT_EXPERIMENT,
    HEATING_MODES,
    PARAMETER_NAMES,
    THERMAL_OUTPUT_NAMES,
    VarSpec,
    enrich_model_description,
    variable_specs,
)
from ..model.config import THEORIES
from ..model.limits import MACH_ALPHA_MAX, MACH_MIN, MACH_THICKNESS_MAX

__all__ = [
    "DEFAULT_EXPERIMENT",
    "MACH_ALPHA_MAX",
    "MACH_MIN",
    "MACH_THICKNESS_MAX",
    "PARAMETER_NAMES",
    "HEATING_MODES",
    "HEATING_NATIVE",
    "AERO_NATIVE",
    "THEORIES",
    "THERMAL_OUTPUT_NAMES",
    "ProfileTemperatures",
    "VarSpec",
    "enrich_model_description",
    "variable_specs",
    "FIXED_PARAMETERS",
    "RUNTIME_PARAMETERS",
    "Message",
    "messages",
    "input_messages",
    "parameter_messages",
    "WARNING_KINDS",
    "PROFILES",
    "grid_settings",
]

#: parameters fixed at build time in the native FMU: those that need the Ritz assembly,
#: and damping_ratio (the structural damping 2 zeta omega baked with the modes)
FIXED_PARAMETERS: tuple[str, ...] = (
    "taper",
    "sweep",
    "plate_thickness",
    "pivot",
    "n_modes",
    "temperature_profile",
    "damping_ratio",
)
#: parameters that the native FMU applies at run time. ``heating`` and
#: ``thermal_step`` are options of the FMU, not of the model (hsvcs.fmu.slave.FMU_OPTIONS):
#: nothing of them is baked. Both are checked as check_parameters checks them; the
#: native FMU implements both heating modes (HEATING_NATIVE), thermal_step as the
#: pythonfmu FMU does.
RUNTIME_PARAMETERS: tuple[str, ...] = (
    "config",
    "piston_order",
    "heating",
    "thermal_step",
    "aero_theory",
)
assert set(FIXED_PARAMETERS) | set(RUNTIME_PARAMETERS) == set(PARAMETER_NAMES)
assert not set(FIXED_PARAMETERS) & set(RUNTIME_PARAMETERS)
#: the heating modes of the native FMU: all of the pythonfmu FMU's ('prescribed': the
#: profile scaled by the input delta_T; 'aerodynamic': the computed field, aeroheat.c)
HEATING_NATIVE: tuple[str, ...] = tuple(HEATING_MODES)
assert HEATING_NATIVE == ("prescribed", "aerodynamic"), HEATING_NATIVE  # hsvcs_model.c's order
#: the aerodynamic theories of the native FMU: all of the pythonfmu FMU's ('classical';
#: 'local': piston theory about the edge flow of edgeflow.c, issue 19)
AERO_NATIVE: tuple[str, ...] = tuple(THEORIES)
assert AERO_NATIVE == ("classical", "local"), AERO_NATIVE  # hsvcs_model.c's order

from ..fmu.monitor import WARNING_KINDS  # noqa: E402
from ..fmu.slave import PROFILES  # noqa: E402  (allowed temperature_profile values)


def grid_settings() -> dict[str, float]:
    """The T grid calibration of the pythonfmu FMU's stepper
    (:class:`hsvcs.fmu.stepper.HeldInputStepper` as :class:`hsvcs.fmu.slave.LoadedModel`
    builds it): interpolation tolerance, first spacing [K], number of halvings,
    the checked temperatures as fractions of the buckling temperature, the significant
    bits of a held condition's step length (:func:`hsvcs.fmu.stepper.step_key`), and the
    reference condition (the start values of mach, q_inf, a_inf)."""
    from ..fmu.slave import A_85KFT, MACH_START, Q_START, SlaveCore, Status
    from ..fmu.stepper import STEP_KEY_BITS

    core = SlaveCore(lambda m, s: None)
    assert core.initialize() == Status.OK and core.loaded is not None
    st, tb = core.loaded.stepper, core.loaded.model.buckling_t_ref
    assert tb and len(st.t_checks) == 2 and st.t_checks[0] == 0.0, st.t_checks
    assert list(st.s_ref) == list(core.loaded.ss.scalars(MACH_START, Q_START, A_85KFT))
    start = {s.name: s.start for s in variable_specs()}
    assert (start["mach"], start["q_inf"], start["a_inf"]) == (MACH_START, Q_START, A_85KFT)
    return {
        "tol": st.tol,
        "dt0": st.dt0,
        "max_halvings": st.max_halvings,
        "t_check_fraction": st.t_checks[1] / tb,
        "step_key_bits": STEP_KEY_BITS,
    }


# ------------------------------------------------------------- symbolic values

_OPEN, _CLOSE = "\x01", "\x02"
_MARK = re.compile("\x01([^\x01\x02|]*)\\|([^\x01\x02]*)\x02")


def _mark(tag: str, spec: str) -> str:
    return f"{_OPEN}{tag}|{spec}{_CLOSE}"


class _Sym(float):
    """A float that prints as a marker naming a C expression (``tag``)."""

    tag: str

    def __new__(cls, value: float, tag: str) -> _Sym:
        o = super().__new__(cls, value)
        o.tag = tag
        return o

    def __repr__(self) -> str:
        return _mark(self.tag, "r")

    __str__ = __repr__

    def __format__(self, spec: str) -> str:
        return _mark(self.tag, spec or "r")

    def __mul__(self, other: float) -> _Sym:
        return _Sym(
            float(self) * float(other),
            f"({self.tag}) * ({getattr(other, 'tag', repr(float(other)))})",
        )

    def __rmul__(self, other: float) -> _Sym:
        return _Sym(
            float(other) * float(self),
            f"({getattr(other, 'tag', repr(float(other)))}) * ({self.tag})",
        )

    def __abs__(self) -> _Sym:
        return _Sym(abs(float(self)), f"fabs({self.tag})")


class _SymInt(int):
    """An int that prints as a marker (its repr is a ``%d``)."""

    tag: str

    def __new__(cls, value: int, tag: str) -> _SymInt:
        o = super().__new__(cls, value)
        o.tag = tag
        return o

    def __repr__(self) -> str:
        return _mark(self.tag, "d")


class _SymStr(str):
    """A string whose repr is a marker (Python's quoted repr, made in C); its
    str() is a value that no check accepts."""

    tag: str

    def __new__(cls, tag: str) -> _SymStr:
        o = super().__new__(cls, "\x03")
        o.tag = tag
        return o

    def __repr__(self) -> str:
        return _mark(self.tag, "q")

    def __str__(self) -> str:
        return "\x03"


class _Probe(Exception):
    pass


class _Boom(_Sym):
    """A step size whose comparison raises: makes SlaveCore.step report an
    internal error with a symbolic reason, which shows its rejection suffix."""

    def __gt__(self, other: object) -> bool:
        raise _Probe(_mark("why", "s"))

    __lt__ = __ge__ = __le__ = __gt__


@dataclass(frozen=True)
class Message:
    """A printf format and its arguments in order: (C expression, kind), kind
    ``r`` (a double printed as Python's repr: ``%s`` of ``fmu_repr``), ``q``
    (a string printed as Python's repr), ``s`` (a string), ``d`` (an int) or a
    printf conversion of a double (``g``, ``.6g``)."""

    fmt: str
    args: tuple[tuple[str, str], ...]

    @property
    def tags(self) -> tuple[str, ...]:
        return tuple(t for t, _ in self.args)


def _to_c(text: str) -> Message:
    """Turn a text with markers into a printf format and its arguments."""
    out, args, pos = [], [], 0
    for m in _MARK.finditer(text):
        out.append(text[pos : m.start()].replace("%", "%%"))
        tag, spec = m.group(1), m.group(2)
        if spec in ("r", "q", "s"):
            out.append("%s")
        elif spec == "d":
            out.append("%d")
        elif re.fullmatch(r"(\.\d+)?[eEfgG]", spec):
            out.append("%" + spec)
        else:
            raise ValueError(f"format spec {spec!r} of {tag!r} has no C equivalent")
        args.append((tag, spec))
        pos = m.end()
    out.append(text[pos:].replace("%", "%%"))
    fmt = "".join(out)
    if _OPEN in fmt or _CLOSE in fmt or "\x03" in fmt:
        raise AssertionError(f"unconverted marker in {text!r}")
    return Message(fmt, tuple(args))


def _expect(msg: Message, tags: tuple[str, ...], what: str) -> Message:
    """The C code passes the arguments of ``what`` in this order: check it."""
    if msg.tags != tags:
        raise AssertionError(
            f"the pythonfmu FMU's {what} message now takes {msg.tags}, the native "
            f"FMU passes {tags}: update hsvcs_model.c ({msg.fmt!r})"
        )
    return msg


# -------------------------------------------------------------- the probes


def _input_specs() -> list[VarSpec]:
    return [s for s in variable_specs() if s.causality == "input"]


def _valid_inputs() -> list[float]:
    return [float(s.start) for s in _input_specs()]


def input_messages() -> list[tuple[Message | None, Message]]:
    """Per input (value-reference order): the message when the value ``v`` is
    outside its range (None: unbounded) and when it is not finite."""
    from ..fmu.monitor import ValidityMonitor

    specs = _input_specs()
    mon = ValidityMonitor(specs, 0.01, None)
    out = []
    for i, s in enumerate(specs):
        msgs: list[Message | None] = []
        outside = s.min - 1.0 if s.min is not None else None if s.max is None else s.max + 1.0
        for value in (outside, math.nan):
            if value is None:
                msgs.append(None)
                continue
            inp: list[float] = _valid_inputs()
            inp[i] = _Sym(value, "v")
            errs = mon.errors(inp)
            assert len(errs) == 1, errs
            msgs.append(_expect(_to_c(errs[0]), ("v",), f"input '{s.name}'"))
        nonfinite = msgs[1]
        assert nonfinite is not None
        out.append((msgs[0], nonfinite))
    return out


#: the symbolic variables of the warnings, as the C code names them
WARNING_VARS = ("mach", "alpha", "delta_T", "tau_w", "t_buckling")


def _warning(kind: str) -> Message:
    from ..fmu.monitor import ValidityMonitor

    specs = _input_specs()
    idx = {s.name: i for i, s in enumerate(specs)}
    mach, tau, alpha, T = {
        "mach_low": (1.5, 0.1, 0.0, 0.0),
        "mach_thickness": (12.0, 0.1, 0.0, 0.0),
        "mach_alpha": (12.0, 0.01, 0.1, 0.0),
        "buckled": (12.0, 0.01, 0.0, 200.0),
    }[kind]
    mon = ValidityMonitor(specs, tau, 100.0)
    mon.tau_w = _Sym(tau, "tau_w")
    mon.t_buckling = _Sym(100.0, "t_buckling")
    inp: list[float] = _valid_inputs()
    inp[idx["mach"]], inp[idx["alpha"]], inp[idx["delta_T"]] = (
        _Sym(mach, "mach"),
        _Sym(alpha, "alpha"),
        _Sym(T, "delta_T"),
    )
    logged: list[str] = []
    assert mon.update(inp, logged.append) and len(logged) == 1, (kind, logged)
    assert mon.warned[kind], kind
    msg = _to_c(logged[0])
    for tag, _ in msg.args:
        if not set(re.findall(r"[A-Za-z_]\w*", tag)) <= set(WARNING_VARS) | {"fabs"}:
            raise AssertionError(f"warning {kind!r} uses {tag!r}, not a variable of the native FMU")
    return msg


def _core_messages() -> dict[str, Message]:
    """The messages of hsvcs.fmu.slave.SlaveCore, from its public methods."""
    import numpy as np

    from ..fmu.slave import SlaveCore, Status

    log: list[tuple[str, Status]] = []

    def last(status: Status) -> str:
        msgs = [m for m, s in log if s == status]
        assert msgs, log
        return msgs[-1]

    # rejection suffix: an internal error with a symbolic reason
    core = SlaveCore(lambda m, s: log.append((m, s)))
    assert core.initialize() == Status.OK, log
    core.time = _Sym(0.0, "time")
    t = _Sym(0.0, "t")
    assert core.step(t, _Boom(1e-3, "h")) == Status.ERROR
    text = last(Status.ERROR)
    suffix = text[text.index(_mark("why", "s")) + len(_mark("why", "s")) :]
    reject = _to_c(_mark("why", "s") + suffix)

    def why(text: str) -> str:
        """The reason of a rejection (its text before the suffix)."""
        assert text.endswith(suffix), (text, suffix)
        return text[: -len(suffix)]

    out = {"reject": _expect(reject, ("why", "t", "h", "time"), "rejected step")}
    assert core.step(t, _Sym(-1.0, "h")) == Status.ERROR
    out["bad_h"] = _expect(_to_c(why(last(Status.ERROR))), ("h",), "step size")
    core.x = np.full(core.x.shape, 1e200)
    with np.errstate(over="ignore", invalid="ignore"):
        assert core.step(t, _Sym(1e-3, "h")) == Status.ERROR
    out["overflow"] = _expect(_to_c(why(last(Status.ERROR))), (), "overflow")

    # initialization errors: a bad temperature_profile (no model needed)
    bad = SlaveCore(lambda m, s: log.append((m, s)))
    bad.set_param("temperature_profile", _SymStr("profile"))
    assert bad.initialize() == Status.ERROR
    err = bad.init_error
    assert err and _mark("profile", "q") in err, err
    out["profile"] = _expect(_to_c(err), ("profile",), "temperature_profile")
    out["init_failed"] = _expect(
        _to_c(last(Status.ERROR).replace(err, _mark("init_error", "s"))),
        ("init_error",),
        "initialization",
    )
    bad.time = _Sym(0.0, "time")
    assert bad.step(t, _Sym(1e-3, "h")) == Status.ERROR
    out["not_init"] = _expect(
        _to_c(why(last(Status.ERROR)).replace(err, _mark("init_error", "s"))),
        ("init_error",),
        "not initialized",
    )

    # a bad heating (check_parameters' STRING_VALUES message, as for the profile)
    bad_h = SlaveCore(lambda m, s: log.append((m, s)))
    bad_h.set_param("heating", _SymStr("heating"))
    assert bad_h.initialize() == Status.ERROR
    err_h = bad_h.init_error
    assert err_h and _mark("heating", "q") in err_h, err_h
    out["heating"] = _expect(_to_c(err_h), ("heating",), "heating")

    # a bad aero_theory (the same STRING_VALUES message)
    bad_a = SlaveCore(lambda m, s: log.append((m, s)))
    bad_a.set_param("aero_theory", _SymStr("aero"))
    assert bad_a.initialize() == Status.ERROR
    err_a = bad_a.init_error
    assert err_a and _mark("aero", "q") in err_a, err_a
    out["aero"] = _expect(_to_c(err_a), ("aero",), "aero_theory")

    # invalid start values (two of them: the separator), the modes warning
    start = SlaveCore(lambda m, s: log.append((m, s)), n_exposed=3)
    start.set_input("mach", 0.5)
    start.set_input("q_inf", -1.0)
    assert start.initialize() == Status.ERROR
    text = last(Status.ERROR)
    assert start.loaded is not None
    e1, e2 = start.loaded.monitor.errors(start.inp)
    i1 = text.index(e1)
    i2 = text.index(e2, i1 + len(e1))
    assert text.endswith(e2)
    out["start_values"] = _expect(
        _to_c(text[:i1] + _mark("errors", "s")), ("errors",), "invalid start values"
    )
    out["join"] = Message(text[i1 + len(e1) : i2].replace("%", "%%"), ())
    n = start.loaded.n
    modes = last(Status.WARNING)
    assert (
        n != 3
        and len(re.findall(rf"\b{n}\b", modes)) == 1
        and len(re.findall(r"\b3\b", modes)) == 2
    ), modes
    modes = re.sub(rf"\b{n}\b", _mark("n", "d"), modes)
    out["modes"] = _expect(
        _to_c(re.sub(r"\b3\b", _mark("n_exposed", "d"), modes)),
        ("n", "n_exposed", "n_exposed"),
        "modes",
    )
    return out


def parameter_messages() -> dict[str, tuple[Message | None, Message | None]]:
    """Per number parameter: the messages of :func:`hsvcs.fmu.slave.check_parameters`
    for a value ``v`` outside its range and (Real only) not finite."""
    from ..fmu.slave import check_parameters

    out: dict[str, tuple[Message | None, Message | None]] = {}
    for s in variable_specs():
        if s.causality != "parameter" or s.kind not in ("Real", "Integer"):
            continue
        msgs: list[Message | None] = []
        if s.kind == "Integer":
            assert s.max is not None
            values: tuple = (_SymInt(int(s.max) + 1, "v"),)
        else:
            # a value whose repr is unique in the text stands for v
            outside = (
                s.min - 12345.678
                if s.min is not None
                else None
                if s.max is None
                else s.max + 12345.678
            )
            values = (outside, math.nan)
        for value in values:
            if value is None:
                msgs.append(None)
                continue
            try:
                check_parameters({s.name: value}, {s.name})
            except ValueError as e:
                text = str(e)
            else:
                raise AssertionError(f"check_parameters accepted {s.name} = {value!r}")
            if s.kind == "Real":
                r = repr(float(value))
                assert text.count(r) == 1, (text, r)
                text = text.replace(r, _mark("v", "r"))
            msgs.append(_expect(_to_c(text), ("v",), f"parameter '{s.name}'"))
        out[s.name] = (msgs[0], msgs[1] if len(msgs) > 1 else None)
        # (Integer: no NaN; Real without bounds: only "not a finite number")
    return out


def heating_messages() -> dict[str, Message]:
    """The aerodynamic mode's messages (hsvcs.fmu.heating, hsvcs.model.edgeflow) as the
    native FMU prints them: the refused detached shock (arguments mach, alpha, the face,
    the deflection and its maximum in degrees), the expansion to vacuum of a field update,
    and the two warnings."""
    from ..fmu.heating import DETACHED_INPUTS, HEATING_WARNINGS, ONCE
    from ..model.edgeflow import DETACHED_MESSAGE, VACUUM_MESSAGE

    mach, alpha = _Sym(12.0, "mach"), _Sym(0.0, "alpha")
    why = DETACHED_MESSAGE.format(
        face=_mark("face", "s"),
        deflection_deg=_Sym(1.0, "turn_deg"),
        mach=mach,
        max_deg=_Sym(1.0, "dmax_deg"),
    )
    vacuum = VACUUM_MESSAGE.format(nu_deg=_Sym(1.0, "nu_deg"), max_deg=_Sym(1.0, "max_deg"))
    t = {k: _Sym(1.0, k) for k in ("delta_T", "t_max", "t_eq", "time")}
    return {
        "heat_detached": _expect(
            _to_c(DETACHED_INPUTS.format(mach=mach, alpha=alpha, why=why)),
            ("mach", "alpha", "face", "turn_deg", "mach", "dmax_deg"),
            "detached shock",
        ),
        # hsvcs.fmu.slave.SlaveCore.step's prefix of a field update that raises
        "heat_vacuum": _expect(
            _to_c("the temperature field cannot be advanced: " + vacuum),
            ("nu_deg", "max_deg"),
            "expansion to vacuum",
        ),
        "heat_subsonic": _expect(
            _to_c("the temperature field cannot be advanced: " + _subsonic()),
            SUBSONIC_TAGS,
            "subsonic edge flow",
        ),
        "heat_warn_delta_t": _expect(
            _to_c(HEATING_WARNINGS["delta_T_ignored"].format(**t) + ONCE),
            ("delta_T",),
            "delta_T_ignored",
        ),
        "heat_warn_buckled": _expect(
            _to_c(HEATING_WARNINGS["field_buckled"].format(**t) + ONCE),
            ("t_max", "t_eq", "time"),
            "field_buckled",
        ),
    }


def _subsonic() -> str:
    """hsvcs.model.edgeflow.SUBSONIC_MESSAGE with the C arguments' markers (the order of
    :data:`SUBSONIC_TAGS`): the face, its edge Mach, its deflection in degrees, the sign of
    alpha in it, thickness_ratio, alpha, mach and the sonic deflection in degrees."""
    from ..model.edgeflow import SUBSONIC_MESSAGE

    return SUBSONIC_MESSAGE.format(
        face=_mark("face", "s"),
        mach_e=_Sym(1.0, "mach_e"),
        deflection_deg=_Sym(1.0, "turn_deg"),
        sign=_mark("sign", "s"),
        thickness_ratio=_Sym(0.1, "tau"),
        alpha=_Sym(0.0, "alpha"),
        mach=_Sym(12.0, "mach"),
        sonic_deg=_Sym(1.0, "sonic_deg"),
    )


#: the arguments hsvcs_model.c's subsonic_message passes, in this order
SUBSONIC_TAGS = ("face", "mach_e", "turn_deg", "sign", "tau", "alpha", "mach", "sonic_deg")


def local_messages() -> dict[str, Message]:
    """aero_theory = 'local' (hsvcs.fmu.monitor.ValidityMonitor with theory 'local'): the
    refused detached shock (the message of hsvcs.model.edgeflow.detachment: the face, the
    deflection, mach and the maximum deflection in degrees), the expansion to vacuum
    (nu and its maximum in degrees) and the near-sonic warning (mach, alpha, then the
    issue's edge Mach, face, mach and alpha)."""
    from ..fmu.heating import ONCE
    from ..fmu.monitor import LOCAL_WARNING_TEXT
    from ..model.aero import LOCAL_MACH_LOW_MESSAGE, LOCAL_MACH_MIN
    from ..model.edgeflow import DETACHED_MESSAGE, VACUUM_MESSAGE

    mach, alpha = _Sym(12.0, "mach"), _Sym(0.0, "alpha")
    issue = LOCAL_MACH_LOW_MESSAGE.format(
        mach_e=_Sym(1.0, "mach_e"),
        mach_min=LOCAL_MACH_MIN,
        face=_mark("face", "s"),
        mach=mach,
        alpha=alpha,
    )
    warn = LOCAL_WARNING_TEXT.format(mach=mach, alpha=alpha, issue=issue) + ONCE
    return {
        "local_detached": _expect(
            _to_c(
                DETACHED_MESSAGE.format(
                    face=_mark("face", "s"),
                    deflection_deg=_Sym(1.0, "turn_deg"),
                    mach=mach,
                    max_deg=_Sym(1.0, "dmax_deg"),
                )
            ),
            ("face", "turn_deg", "mach", "dmax_deg"),
            "local detached shock",
        ),
        "local_vacuum": _expect(
            _to_c(VACUUM_MESSAGE.format(nu_deg=_Sym(1.0, "nu_deg"), max_deg=_Sym(1.0, "max_deg"))),
            ("nu_deg", "max_deg"),
            "local expansion to vacuum",
        ),
        "local_subsonic": _expect(_to_c(_subsonic()), SUBSONIC_TAGS, "local subsonic edge flow"),
        "local_warn_mach_low": _expect(
            _to_c(warn),
            ("mach", "alpha", "mach_e", "face", "mach", "alpha"),
            "local near-sonic warning",
        ),
    }


def messages() -> dict[str, Message]:
    """All printf formats of the native FMU's messages by name (see the module
    docstring); the arguments' order is checked against what hsvcs_model.c passes."""
    out = _core_messages()
    for kind in WARNING_KINDS:
        out[f"warn_{kind}"] = _warning(kind)
    # native only (the pythonfmu FMU can change these at run time)
    out["fixed"] = Message(
        "parameter '%s' = %s differs from the value %s baked into this native FMU for "
        "config %s: taper, sweep, plate_thickness, pivot, n_modes and temperature_profile "
        "need the Ritz assembly, damping_ratio is baked with the modes ([damping] zeta), "
        "and they are fixed when the FMU is built; to use another value, "
        "write a configuration TOML with it and rebuild: python build_fmu.py --native "
        "--config FILE",
        (("name", "s"), ("v", "s"), ("baked", "s"), ("config", "q")),
    )
    out.update(heating_messages())
    out.update(local_messages())
    out["bad_config"] = Message(
        "parameter 'config' = %s is not one of the configurations embedded in this "
        "native FMU (%s); a configuration file needs the Ritz assembly: rebuild with "
        "python build_fmu.py --native --config FILE",
        (("config", "q"), ("list", "s")),
    )
    return out
