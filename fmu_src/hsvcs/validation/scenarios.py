"""Reference scenarios of the FMU in the FMI cross-check format (issue 10).

A :class:`Scenario` is a co-simulation experiment of ``HSVControlSurface.fmu``:
the nine inputs as functions of time, the parameters, start, stop and the
communication step ``h``, and up to ten recorded outputs. Its reference
outputs are computed here *independently of the FMU*: directly from
:meth:`hsvcs.model.system.ReducedModel.state_space` and the exact solution of the
linear system with the inputs held over each step (never through
``hsvcs.fmu.slave`` or the steppers of ``hsvcs.analysis.response``).

What a conforming co-simulation host records, and so what the reference is
(checked for fmpy 0.3.32, libcosim through libcosimpy 0.0.6 and ecos through
ecospy 0.7.2): the host sets the inputs ``u_k = u(t_k)`` (linear interpolation
of ``_in.csv`` at ``t_k``; the files hold a sample at every communication
point, so this is the scenario's value), calls ``doStep(t_k, h)`` and then
reads the outputs, which it records at ``t_{k+1}``. The FMU holds ``u_k`` over
``[t_k, t_k + h]`` (zero-order hold) and its outputs feed the inputs through
(``D``), so the sample recorded at ``t_{k+1}`` is

    y(t_{k+1}) = C(c_k) x_{k+1} + D(c_k) u_k,   x_{k+1} = Phi_k x_k + Gamma_k u_k,

with the flight condition ``c_k = (mach, q_inf, a_inf, delta_T)(t_k)`` and
``[Phi_k Gamma_k] = [I 0] expm([[A, B], [0, 0]] h)`` at ``c_k``; the first
sample is ``y(t_0) = C(c_0) x_0 + D(c_0) u_0`` with ``x_0 = 0`` (inputs set
before the end of initialization). ``stability_margin`` recorded at
``t_{k+1}`` is ``-max Re eig A(c_k)``. The recorded output at ``t_{k+1}``
therefore sees the inputs of ``t_k``, not those of ``t_{k+1}``.

The matrix exponential and the recursion run in extended precision
(``numpy.longdouble``, 64-bit mantissa on x86-64: a Taylor series with scaling
and squaring); the same recursion in float64 with ``scipy.linalg.expm`` gives
the error estimate stated in each scenario's ReadMe (the float64 solution's
deviation, an upper bound of the extended-precision reference's own error by a
factor of about 2000). ``stability_margin`` is an eigenvalue in float64; its
error estimate is the first-order bound ``eps ||A_b||_F / s`` with ``A_b`` the
balanced ``A`` (as LAPACK balances) and ``s`` the eigenvalue's condition.

Files per scenario, shipped in ``hsvcs/data/scenarios/<name>/`` and inside
each FMU under ``extra/hsvcs/scenarios/<name>/`` (:func:`add_scenarios_to_fmu`):
``<name>_in.csv``, ``<name>_ref.csv``, ``<name>_ref.opt``, ``ReadMe.txt`` and
``scenario.json`` (parameters, outputs, tolerances, error estimates). The
cross-check tree names them ``<Model>_in.csv`` etc. with
``<Model> = HSVControlSurface_<name>``.

Any configuration (issue 20): a scenario is a template (:data:`TEMPLATES`) applied to
a :class:`Design` (a shipped name or a TOML file, plus FMU parameter overrides), which it
records as the FMU parameters it sets (scenario.json ``parameters``; ``config`` is the
configuration's name, the ``config`` value of an FMU that carries it) together with the
TOML file, the sha256 of the resolved configuration (:func:`config_sha256`) and the hsvcs
version. :func:`scenarios_for` gives a design's scenarios, ``hsvcs scenarios CONFIG...
--out DIR`` writes them. The square plate's (without overrides) keep their bare names
(``pitch_step``); another design's are ``<label>_<template>`` (e.g.
``my_design_pitch_step``).

The aerodynamic heating mode (``heating = 'aerodynamic'``, template ``aero_heating``) has
a reference of its own (:func:`aero_reference`): the chordwise field integrated by a
stiff method of lines (``scipy.integrate.solve_ivp``, Radau, rtol 1e-12) on the FMU's
cells with :meth:`hsvcs.model.heating.PlateThermal.rate` (the physics, not the FMU's
ROS2 step), sampled and held as the FMU updates it (every ``thermal_step``, at the
condition of the step that completes the interval); the structure by the exact
held-input step of :meth:`hsvcs.model.coupling.ThermalCoupling.model_at` (the field's
KT) as above. Its error estimate: the same computation at rtol 1e-10 in float64.

Regenerate with ``python -m hsvcs.validation.scenarios`` (writes the package data).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.manoeuvre import SIGNALS, ascent, thesis_fig15
from ..fmu.variables import A_85KFT, MACH_START, MODEL_OVERRIDES, Q_START, SPEC_BY_NAME
from ..model.config import DEFAULT_CONFIG

__all__ = [
    "Scenario",
    "SCENARIOS",
    "OUTPUTS",
    "DATA_DIR",
    "FMU_SCENARIO_DIR",
    "reference",
    "write_scenario",
    "write_all",
    "ScenarioFiles",
    "package_scenarios",
    "fmu_scenarios",
    "add_scenarios_to_fmu",
    "read_csv",
    "write_csv",
    "REL_TOL",
    "Design",
    "Template",
    "TEMPLATES",
    "SQUARE",
    "HEATING_ALL",
    "AERO_OUTPUTS",
    "OVERRIDABLE",
    "config_sha256",
    "parse_override",
    "scenarios_for",
    "write_design",
    "aero_reference",
    "held_fields",
    "FMU_INFO",
    "fmu_info",
]

DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "scenarios"
"""Scenario files shipped in the package (one folder per scenario)."""

FMU_SCENARIO_DIR = "extra/hsvcs/scenarios"
"""Folder inside an .fmu archive that :func:`add_scenarios_to_fmu` writes."""

REL_TOL = 1e-6
"""check-fmu tolerance: |y - y_ref| <= REL_TOL * max|y_ref| per signal."""

OUTPUTS: tuple[str, ...] = (
    "tip_displacement",
    "lift",
    "pivot_moment",
    "Q[1]",
    "Q[2]",
    "q_modal[1]",
    "q_modal[2]",
    "q_modal[3]",
    "stability_margin",
)
"""Recorded outputs (the cross-check rules allow at most 10)."""

# Mach 12 at 85,000 ft: the FMU's start values (ISO 2533, hsvcs.fmu.variables)
_A_85KFT = A_85KFT
_MACH = MACH_START
_Q_12 = Q_START


def _constant_flight(t: np.ndarray, t_ref: float) -> dict[str, np.ndarray]:
    one = np.ones_like(t)
    return {
        "mach": _MACH * one,
        "q_inf": _Q_12 * one,
        "a_inf": _A_85KFT * one,
        "delta_T": t_ref * one,
    }


def _pitch_step(t: np.ndarray) -> dict[str, np.ndarray]:
    """alpha = 0.02 rad from t = 0 (the FMU starts at rest), Mach 12, 85,000 ft, 50 K."""
    z = np.zeros_like(t)
    return {
        "alpha": 0.02 + z,
        "alpha_dot": z,
        "alpha_ddot": z,
        "h_dot": z,
        "h_ddot": z,
        **_constant_flight(t, 50.0),
    }


_FLUTTER_DT = 157.0  # K: 0.15 K below the square plate's flutter T_ref at Mach 12 (157.15 K)
_PULSE_S = 0.05  # s, duration of the pitch pulse
_PULSE_RAD = math.radians(0.1)


def _near_flutter(t: np.ndarray) -> dict[str, np.ndarray]:
    """A smooth pitch pulse alpha = A sin^2(pi t / tau) (0 <= t <= tau) with its exact
    derivatives, then free response, at Mach 12, 85,000 ft and T_ref = 157 K."""
    w = math.pi / _PULSE_S
    on = (t >= 0.0) & (t <= _PULSE_S)
    z = np.zeros_like(t)
    return {
        "alpha": np.where(on, _PULSE_RAD * np.sin(w * t) ** 2, 0.0),
        "alpha_dot": np.where(on, _PULSE_RAD * w * np.sin(2 * w * t), 0.0),
        "alpha_ddot": np.where(on, 2 * _PULSE_RAD * w * w * np.cos(2 * w * t), 0.0),
        "h_dot": z,
        "h_ddot": z,
        **_constant_flight(t, _FLUTTER_DT),
    }


def _manoeuvre(m) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
    return lambda t: m.inputs(t)


#: FMU parameters a design may override (``--set``): the model's, not the FMU options
#: ``heating`` and ``thermal_step``, which a scenario template sets
OVERRIDABLE: tuple[str, ...] = MODEL_OVERRIDES
_INTEGER_PARAMETERS = tuple(n for n in OVERRIDABLE if SPEC_BY_NAME[n].kind == "Integer")
_STRING_PARAMETERS = tuple(n for n in OVERRIDABLE if SPEC_BY_NAME[n].kind == "String")


def config_sha256(cfg) -> str:
    """sha256 of a resolved configuration (a :class:`hsvcs.model.config.SurfaceConfig`, with
    its overrides applied): of the canonical JSON (sorted keys, shortest float repr) of all
    its sections, without its ``name`` (a renamed copy is the same design)."""
    import dataclasses
    import hashlib

    data = dataclasses.asdict(cfg)
    data.pop("name", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _hsvcs_version() -> str:
    from .. import __version__

    return __version__


_MODELS: dict[tuple[str, str], Any] = {}


@dataclass(frozen=True)
class Design:
    """The configuration a scenario runs: ``name`` (the FMU's ``config`` value: a shipped
    name, or the stem of the TOML file an FMU was built with), ``file`` (that TOML,
    absolute; None for a shipped configuration) and FMU parameter ``overrides``."""

    name: str
    file: str | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, config: str | Path, overrides: Mapping[str, Any] | None = None) -> Design:
        """A shipped name or a TOML path, with ``overrides`` (checked: names, values)."""
        from ..model.config import ConfigError, shipped_configs

        text = str(config)
        path = Path(text).expanduser()
        if path.is_file():
            design = cls(path.stem, str(path.resolve()), dict(overrides or {}))
        else:
            name = text[:-5] if text.endswith(".toml") else text
            if name not in shipped_configs():
                raise ConfigError(
                    f"config {text!r} is neither a file nor a shipped configuration "
                    f"(shipped: {', '.join(shipped_configs())})"
                )
            design = cls(name, None, dict(overrides or {}))
        design.check()
        return design

    @property
    def is_shipped_square(self) -> bool:
        """The plate of the shipped scenarios: config 'square', no file, no overrides."""
        return self.name == "square" and self.file is None and not self.overrides

    def check(self) -> None:
        """Raise naming the parameter, its value and what is allowed, if an override is not an
        FMU parameter or out of its range."""
        from ..fmu.slave import check_parameters
        from ..fmu.variables import SPEC_BY_NAME
        from ..model.config import ConfigError

        bad = [k for k in self.overrides if k not in OVERRIDABLE]
        if bad:
            raise ConfigError(
                f"override {bad[0]!r} is not an FMU parameter a scenario can set: allowed "
                f"{', '.join(OVERRIDABLE)} (write a configuration TOML for anything else)"
            )
        params = {s.name: s.start for s in SPEC_BY_NAME.values() if s.causality == "parameter"}
        check_parameters({**params, **self.overrides}, set(self.overrides))

    def load_kwargs(self) -> dict[str, Any]:
        """The overrides as keywords of :func:`hsvcs.model.system.load_model`."""
        from ..fmu.variables import OVERRIDE_KEYS

        return {OVERRIDE_KEYS.get(k, k): v for k, v in self.overrides.items()}

    def source(self) -> str | Path:
        return self.file if self.file is not None else self.name

    def load_config(self):
        from ..model.config import load_config

        cfg = load_config(self.source())
        return cfg.with_overrides(**self.load_kwargs()) if self.overrides else cfg

    def sha256(self) -> str:
        return config_sha256(self.load_config())

    def model(self):
        """The reduced model (cached per file or name and overrides)."""
        key = (str(self.source()), json.dumps(dict(self.overrides), sort_keys=True))
        if key not in _MODELS:
            from ..model.system import load_model

            _MODELS.clear()  # one design at a time
            _MODELS[key] = load_model(self.source(), **self.load_kwargs())
        return _MODELS[key]

    @property
    def label(self) -> str:
        """Prefix of the scenario names: the name, plus 8 hex digits of the overrides."""
        if not self.overrides:
            return self.name
        import hashlib

        key = json.dumps(dict(self.overrides), sort_keys=True)
        return f"{self.name}_{hashlib.sha256(key.encode()).hexdigest()[:8]}"

    @property
    def title(self) -> str:
        """How the descriptions name it."""
        if self.is_shipped_square:
            return "Square plate"
        what = f"Configuration '{self.name}'" + (f" ({self.file})" if self.file else "")
        if self.overrides:
            what += " with " + ", ".join(f"{k} = {v!r}" for k, v in self.overrides.items())
        return what

    def parameters(self) -> dict[str, Any]:
        """The FMU parameters that select this design."""
        return {"config": self.name, **self.overrides}


def parse_override(text: str) -> tuple[str, Any]:
    """``key=value`` of ``--set``: the FMU parameter and its value (int, str or float)."""
    from ..model.config import ConfigError

    key, sep, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key:
        raise ConfigError(f"--set {text!r}: expected key=value, e.g. taper=0.5")
    if key not in OVERRIDABLE:
        raise ConfigError(
            f"--set {key!r} is not an FMU parameter a scenario can set: allowed "
            f"{', '.join(OVERRIDABLE)} (write a configuration TOML for anything else)"
        )
    if key in _STRING_PARAMETERS:
        return key, value
    try:
        return key, int(value) if key in _INTEGER_PARAMETERS else float(value)
    except ValueError:
        kind = "an integer" if key in _INTEGER_PARAMETERS else "a number"
        raise ConfigError(f"--set {key}={value!r}: the value must be {kind}") from None


@dataclass(frozen=True)
class Scenario:
    """A reference experiment: inputs u(t) (all nine FMU inputs, SI), parameters, times [s].

    ``parameters``: the FMU parameters it sets (config, overrides, heating options);
    ``config_file``: the TOML of a configuration that is not shipped (an FMU that accepts
    files may run it with ``config`` = that path); ``template``: the template's name."""

    name: str
    title: str
    description: str
    signals: Callable[[np.ndarray], Mapping[str, np.ndarray]] = field(repr=False)
    stop: float
    step: float
    start: float = 0.0
    parameters: Mapping[str, Any] = field(default_factory=lambda: {"config": "square"})
    outputs: tuple[str, ...] = OUTPUTS
    config_file: str | None = None
    template: str = ""
    rel_tol: float = REL_TOL

    @property
    def heating(self) -> str:
        return str(self.parameters.get("heating", "prescribed"))

    @property
    def design(self) -> Design:
        p = dict(self.parameters)
        name = str(p.pop("config", "") or DEFAULT_CONFIG)
        return Design(name, self.config_file, {k: v for k, v in p.items() if k in OVERRIDABLE})

    @property
    def n_steps(self) -> int:
        n = round((self.stop - self.start) / self.step)
        if not math.isclose(self.start + n * self.step, self.stop, rel_tol=1e-12, abs_tol=1e-12):
            raise ValueError(
                f"scenario {self.name!r}: stop - start = {self.stop - self.start!r} s "
                f"is not a multiple of step = {self.step!r} s"
            )
        return n

    def times(self) -> np.ndarray:
        """Communication points t_k = start + k h [s], as fmpy computes them."""
        return self.start + np.arange(self.n_steps + 1) * self.step

    def input_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, U): U[k, j] = input SIGNALS[j] at t_k, rounded through repr (as in _in.csv)."""
        t = self.times()
        s = self.signals(t)
        U = np.column_stack(
            [np.broadcast_to(np.asarray(s[k], dtype=float), t.shape) for k in SIGNALS]
        )
        return t, U


#: outputs of the aerodynamic-heating scenarios (10, the cross-check rules' limit)
AERO_OUTPUTS: tuple[str, ...] = (
    "T_wall_max",
    "T_wall_mean",
    "T_leading_edge",
    "delta_T_equivalent",
    "tip_displacement",
    "lift",
    "pivot_moment",
    "q_modal[1]",
    "q_modal[2]",
    "stability_margin",
)

_AERO_STEP = 1e-3  # s: communication step = thermal_step of the aerodynamic scenario
_AERO_STOP = 0.5  # s


def _aero_pitch(t: np.ndarray) -> dict[str, np.ndarray]:
    """alpha = 0.02 rad held, Mach 12, 85,000 ft; delta_T = 0 (ignored by the mode)."""
    z = np.zeros_like(t)
    return {
        "alpha": 0.02 + z,
        "alpha_dot": z,
        "alpha_ddot": z,
        "h_dot": z,
        "h_ddot": z,
        **_constant_flight(t, 0.0),
    }


def _near_flutter_t_ref(design: Design) -> float | None:
    """T_ref [K] of the near-flutter scenario: 0.15 K below the design's flutter T_ref at
    Mach 12, 85,000 ft (157 K for the square plate); None if it has no flutter there below
    1.5 x its buckling temperature."""
    if design.is_shipped_square:
        return _FLUTTER_DT
    from ..analysis.boundary import critical_t_ref
    from ..model.atmosphere import THESIS_ALTITUDE_M

    res = critical_t_ref(design.model(), _MACH, THESIS_ALTITUDE_M)
    if res.kind != "flutter" or res.t_ref_k is None or res.t_ref_k <= 1.0:
        return None
    return round(float(res.t_ref_k) - 0.15, 6)


def _near_flutter_at(t_ref: float) -> Callable[[np.ndarray], dict[str, np.ndarray]]:
    def signals(t: np.ndarray) -> dict[str, np.ndarray]:
        s = _near_flutter(t)
        s["delta_T"] = t_ref + np.zeros_like(t)
        return s

    return signals


@dataclass(frozen=True)
class Template:
    """A scenario for any design: ``make(design)`` gives its :class:`Scenario` (None: it does
    not apply to that design). ``cheap``: its reference takes a second or so (one
    condition), so build-fmu computes it for a design of the user's own; ``heating``: the
    mode it runs."""

    name: str
    make: Callable[[Design], Scenario | None] = field(repr=False)
    heating: str = "prescribed"
    cheap: bool = True


def _scenario(design: Design, template: str, **kw: Any) -> Scenario:
    name = template if design.is_shipped_square else f"{design.label}_{template}"
    params = {**design.parameters(), **kw.pop("options", {})}
    return Scenario(name, parameters=params, config_file=design.file, template=template, **kw)


def _t_fig15(d: Design) -> Scenario:
    return _scenario(
        d,
        "fig15",
        title="Thesis Fig. 15 manoeuvre",
        description=f"{d.title} at Mach 12, 85,000 ft for 20 s: pitch 2 deg sin(2 pi 0.5 t), "
        "plunge 0.5 m sin(2 pi 0.25 t) with exact derivatives, T_ref ramping 0 -> 166.67 K "
        "(300 degF)"
        + (
            "; the plate flutters from T_ref = 157.15 K (t = 18.86 s)."
            if d.is_shipped_square
            else "."
        ),
        signals=_manoeuvre(thesis_fig15()),
        stop=20.0,
        step=1e-2,
    )


def _t_pitch_step(d: Design) -> Scenario:
    return _scenario(
        d,
        "pitch_step",
        title="Pitch step response",
        description=f"{d.title} at rest, alpha = 0.02 rad from t = 0 (alpha_dot = 0), Mach 12, "
        "85,000 ft, T_ref = 50 K, 2 s.",
        signals=_pitch_step,
        stop=2.0,
        step=1e-3,
    )


def _t_ascent(d: Design) -> Scenario:
    return _scenario(
        d,
        "ascent",
        title="Moving-condition ascent",
        description=f"{d.title} climbing from 22 km at Mach 8 to 85,000 ft at Mach 12 in 20 s "
        "(q_inf and a_inf of the standard atmosphere), heating 0 -> 150 K, with the Fig. 15 "
        "pitch and plunge harmonics: mach, q_inf, a_inf and delta_T change every step.",
        signals=_manoeuvre(ascent()),
        stop=20.0,
        step=1e-2,
    )


def _t_lpt_ascent(d: Design) -> Scenario:
    return _scenario(
        d,
        "lpt_ascent",
        title="Moving-condition ascent, local piston theory",
        description=f"{d.title} with aero_theory = 'local' (piston theory about each face's "
        "shock-expansion flow at the input alpha, exact steady loads) on the ascent: 22 km at "
        "Mach 8 to 85,000 ft at Mach 12 in 20 s, heating 0 -> 150 K, the Fig. 15 pitch and "
        "plunge harmonics; mach, q_inf, a_inf, alpha and delta_T change every step.",
        signals=_manoeuvre(ascent()),
        stop=20.0,
        step=1e-2,
        options={"aero_theory": "local"},
    )


def _t_near_flutter(d: Design) -> Scenario | None:
    t_ref = _near_flutter_t_ref(d)
    if t_ref is None:
        return None
    detail = (
        "T_ref = 157 K (0.15 K below flutter: stability margin 0.037 1/s, 11.9 Hz)"
        if d.is_shipped_square
        else f"T_ref = {t_ref:.6g} K (0.15 K below its flutter T_ref there)"
    )
    return _scenario(
        d,
        "near_flutter",
        title="Heated plate near flutter",
        description=f"{d.title} at Mach 12, 85,000 ft, {detail}, excited by a 0.05 s pitch "
        "pulse of 0.1 deg (sin^2 with exact derivatives); the lightly damped response decays "
        "over 10 s, so errors in the model or its stepping persist and grow in relative terms.",
        signals=_near_flutter if d.is_shipped_square else _near_flutter_at(t_ref),
        stop=10.0,
        step=5e-3,
    )


def _t_aero_heating(d: Design) -> Scenario:
    return _scenario(
        d,
        "aero_heating",
        title="Aerodynamic heating of a pitched plate",
        description=f"{d.title} with heating = 'aerodynamic' (the chordwise field computed from "
        "the flight, starting uniform at the stress-free temperature), alpha = 0.02 rad from "
        f"t = 0, Mach 12, 85,000 ft, {_AERO_STOP:g} s; thermal_step = communication step = "
        f"{_AERO_STEP:g} s. The leading edge heats fastest; the field's KT acts on the "
        "structure.",
        signals=_aero_pitch,
        stop=_AERO_STOP,
        step=_AERO_STEP,
        outputs=AERO_OUTPUTS,
        options={"heating": "aerodynamic", "thermal_step": _AERO_STEP},
    )


TEMPLATES: dict[str, Template] = {
    t.name: t
    for t in (
        Template("fig15", _t_fig15, cheap=False),
        Template("pitch_step", _t_pitch_step),
        Template("ascent", _t_ascent, cheap=False),
        Template("near_flutter", _t_near_flutter),
        Template("aero_heating", _t_aero_heating, heating="aerodynamic"),
        Template("lpt_ascent", _t_lpt_ascent, cheap=False),
    )
}
"""The scenario templates; fig15 and ascent change the condition every step (their
references take ~12 s each), the others hold it."""


def scenarios_for(
    design: Design,
    heating: Iterable[str] = ("prescribed",),
    templates: Iterable[str] | None = None,
    cheap_only: bool = False,
    skipped: list[tuple[str, str]] | None = None,
) -> list[Scenario]:
    """The scenarios of ``design``: of the templates for the ``heating`` modes (all, or
    ``templates`` by name; only the cheap ones with ``cheap_only``) that apply to it (a
    prescribed one stays below the design's buckling T_ref; near_flutter needs flutter
    at Mach 12); ``skipped`` gets (template, why) of the others."""
    modes = set(heating)
    if templates is not None:
        names = list(templates)
        bad = [n for n in names if n not in TEMPLATES]
        if bad:
            raise ValueError(
                f"scenario {bad[0]!r} is not a template: allowed {', '.join(TEMPLATES)}"
            )
    else:
        names = [n for n, t in TEMPLATES.items() if t.heating in modes]
    out = []
    for n in names:
        t = TEMPLATES[n]
        if cheap_only and not t.cheap:
            continue
        s = t.make(design)
        why = f"{design.title} has no flutter at Mach 12, 85,000 ft" if s is None else None
        if s is not None and s.heating == "prescribed":
            tb = design.model().buckling_t_ref
            top = float(np.max(s.input_table()[1][:, SIGNALS.index("delta_T")]))
            if tb is not None and top >= tb:
                why = (
                    f"its T_ref reaches {top:.6g} K, at or above the buckling T_ref "
                    f"{tb:.6g} K of {design.title} (the linear model is not meaningful there)"
                )
        if why is None and s is not None:
            out.append(s)
        elif skipped is not None:
            skipped.append((n, why or ""))
    return out


SQUARE = Design("square")
HEATING_ALL: tuple[str, ...] = ("prescribed", "aerodynamic")
SCENARIOS: dict[str, Scenario] = {s.name: s for s in scenarios_for(SQUARE, HEATING_ALL)}
"""The shipped scenarios (the square plate's; package data, in every pythonfmu FMU)."""


# ---------------------------------------------------------------------------
# Reference solution
# ---------------------------------------------------------------------------


def model_for(parameters: Mapping[str, Any], config_file: str | Path | None = None):
    """The ReducedModel that an FMU with these parameters runs (config and overrides;
    ``config_file``: the TOML of a configuration that is not shipped, in place of the
    ``config`` name)."""
    p = dict(parameters)
    name = str(p.pop("config", "") or "") or DEFAULT_CONFIG
    for k in ("heating", "thermal_step"):
        p.pop(k, None)
    return Design(name, None if config_file is None else str(config_file), p).model()


def _expm_ld(M: np.ndarray) -> np.ndarray:
    """exp(M) in numpy.longdouble: Taylor series of degree 18 after scaling to ||M/2^s||_1 <= 1/4,
    then s squarings (truncation < 1e-22 relative; the rounding is that of longdouble)."""
    M = np.asarray(M, dtype=np.longdouble)
    norm = float(np.abs(M).sum(axis=0).max())
    s = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0 else 0
    X = M / np.longdouble(2.0) ** s
    n = M.shape[0]
    E = np.eye(n, dtype=np.longdouble)
    term = np.eye(n, dtype=np.longdouble)
    for j in range(1, 19):
        term = term @ X / np.longdouble(j)
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def _step_matrix(A: np.ndarray, B: np.ndarray, h: float, extended: bool) -> np.ndarray:
    """[Phi | Gamma] of the held-input step h [s]: top rows of expm([[A, B], [0, 0]] h).
    The input columns are scaled to unit 1-norm first (exact: Gamma is linear in B)."""
    ns, ni = B.shape
    sc = np.abs(B).sum(axis=0)
    sc[sc == 0.0] = 1.0
    M = np.zeros((ns + ni, ns + ni))
    M[:ns, :ns] = A * h
    M[:ns, ns:] = (B / sc) * h
    if extended:
        E = _expm_ld(M)[:ns]
        E[:, ns:] *= sc.astype(np.longdouble)
    else:
        import scipy.linalg

        E = scipy.linalg.expm(M)[:ns]
        E[:, ns:] *= sc
    return E


def _margin(A: np.ndarray) -> tuple[float, float]:
    """(-max Re eig A [1/s], first-order error bound eps ||A_b||_F / s of that eigenvalue [1/s],
    A_b the balanced A, s the eigenvalue's condition)."""
    import scipy.linalg

    Ab = scipy.linalg.matrix_balance(A, permute=False)[0]  # as LAPACK's geev balances
    w, vl, vr = scipy.linalg.eig(Ab, left=True, right=True)
    i = int(np.argmax(w.real))
    s = abs(np.vdot(vl[:, i], vr[:, i])) / (np.linalg.norm(vl[:, i]) * np.linalg.norm(vr[:, i]))
    return float(-w[i].real), float(np.finfo(float).eps * np.linalg.norm(Ab) / max(s, 1e-300))


def _output_rows(n: int, names: Sequence[str]) -> list[tuple[str, int]]:
    """Per output name: ('y', row of [C D]) or ('x', state index) or ('margin', -1)."""
    rows = []
    for nm in names:
        if nm == "tip_displacement":
            rows.append(("y", 0))
        elif nm == "lift":
            rows.append(("y", n + 1))
        elif nm == "pivot_moment":
            rows.append(("y", n + 2))
        elif nm.startswith("Q[") and nm.endswith("]"):
            k = int(nm[2:-1])
            rows.append(("y", k) if k <= n else ("zero", 0))
        elif nm.startswith("q_modal[") and nm.endswith("]"):
            k = int(nm[8:-1])
            rows.append(("x", k - 1) if k <= n else ("zero", 0))
        elif nm == "stability_margin":
            rows.append(("margin", -1))
        else:
            raise ValueError(
                f"output {nm!r} is not a reference output: allowed tip_displacement, "
                f"lift, pivot_moment, Q[k], q_modal[k], stability_margin"
            )
    return rows


@dataclass
class Reference:
    """Reference outputs on the communication points and their error estimates."""

    time: np.ndarray  # (N+1,) s
    values: dict[str, np.ndarray]  # name -> (N+1,)
    error: dict[str, float]  # name -> estimated max abs error (same unit)


def reference(
    scn: Scenario, model=None, extended: bool = True, n_steps: int | None = None
) -> Reference:
    """Exact held-input response of ``scn`` as a conforming host records it (module docstring).

    ``extended``: longdouble matrix exponential and recursion (else float64 with scipy's
    expm); the error estimate compares with the float64 solution when extended.
    ``n_steps``: only the first n steps (tests).
    """
    model = model_for(scn.parameters, scn.config_file) if model is None else model
    if scn.heating == "aerodynamic":
        return aero_reference(scn, model, extended, n_steps)
    t, U = scn.input_table()
    N = scn.n_steps if n_steps is None else min(int(n_steps), scn.n_steps)
    t, U = t[: N + 1], U[: N + 1]
    n = model.n
    rows = _output_rows(n, scn.outputs)
    ix = {k: i for i, k in enumerate(SIGNALS)}
    u = U[:, [ix[k] for k in SIGNALS[:5]]]
    # local piston theory: the edge flow follows the input alpha (the mean incidence)
    local = model.theory == "local"
    cols = ["mach", "q_inf", "a_inf", "delta_T", *(("alpha",) if local else ())]
    cond = U[:, [ix[k] for k in cols]]

    dts = [np.longdouble, float] if extended else [float]
    xs = {dt: np.zeros(2 * n, dtype=dt) for dt in dts}
    ys = {dt: np.zeros((N + 1, len(rows)), dtype=dt) for dt in dts}
    margin_err = 0.0
    key = None
    cache: dict[tuple, np.ndarray] = {}

    def record(k: int, CD: np.ndarray, marg: float, uk: np.ndarray) -> None:
        for dt in dts:
            z = np.concatenate([xs[dt], uk.astype(dt)])
            y = CD.astype(dt) @ z
            for j, (kind, r) in enumerate(rows):
                ys[dt][k, j] = (
                    y[r]
                    if kind == "y"
                    else xs[dt][r]
                    if kind == "x"
                    else marg
                    if kind == "margin"
                    else 0.0
                )

    for k in range(N + 1):
        ck = tuple(float(v) for v in cond[k])
        if ck != key:
            at = model.at_incidence(ck[4]) if local else model
            A, B, C, D = at.state_space(*ck[:4])
            CD = np.hstack([C, D])
            marg, me = _margin(A)
            margin_err = max(margin_err, me)
            key, cache = ck, {}
        # sample at t_k: the state x_k with the inputs that were held over the last step
        # (u_{k-1} under c_{k-1}); at t_0 the initial inputs u_0 under c_0
        if k == 0:
            record(0, CD, marg, u[0])
        if k == N:
            break
        h = float(t[k + 1] - t[k])
        for dt in dts:
            ext = dt is np.longdouble
            ck2 = (h, ext)
            if ck2 not in cache:
                cache[ck2] = _step_matrix(A, B, h, ext)
            E = cache[ck2]
            xs[dt] = E @ np.concatenate([xs[dt], u[k].astype(dt)])
        record(k + 1, CD, marg, u[k])

    main = ys[dts[0]].astype(float)
    values = {nm: main[:, j] for j, nm in enumerate(scn.outputs)}
    err: dict[str, float] = {}
    for j, (nm, (kind, _)) in enumerate(zip(scn.outputs, rows, strict=False)):
        if kind == "margin":
            err[nm] = margin_err
        elif extended:
            d = np.abs(ys[float][:, j] - ys[np.longdouble][:, j]).max()
            err[nm] = float(d)
        else:
            err[nm] = math.nan
    return Reference(t, values, err)


#: (rtol, atol [K]) of the reference field and of its error estimate
AERO_TOLERANCES: tuple[tuple[float, float], tuple[float, float]] = ((1e-12, 1e-9), (1e-10, 1e-7))
_THERMAL_KEYS = {
    "T_wall_max": "t_wall_max_k",
    "T_wall_mean": "t_wall_mean_k",
    "T_leading_edge": "t_leading_edge_k",
    "delta_T_equivalent": "t_ref_equivalent_k",
}


def held_fields(
    coupling, scn: Scenario, n_steps: int, rtol: float, atol: float
) -> list[np.ndarray]:
    """F[k] [K], k = 0..n_steps: the field an FMU in the aerodynamic mode holds at t_k.

    The FMU updates its field when the time elapsed since the last update reaches
    ``thermal_step`` (to 1e-12 relative), over that elapsed time, at the flight condition
    of the step that completes it. Here each update is the solution of the method of
    lines ``dT/dt = PlateThermal.rate(T, cond)`` by ``solve_ivp`` (Radau, the tridiagonal
    sparsity of the conduction for its Jacobian) at ``rtol``/``atol``; consecutive updates
    at the same condition are one integration sampled at the update times."""
    import scipy.integrate
    import scipy.sparse

    th = coupling.thermal
    t, U = scn.input_table()
    ix = {k: i for i, k in enumerate(SIGNALS)}
    cols = [ix["mach"], ix["q_inf"], ix["a_inf"], ix["alpha"]]
    interval = float(scn.parameters.get("thermal_step", 0.01))
    ups: list[tuple[int, float, tuple[float, ...]]] = []  # (step k, elapsed, condition)
    elapsed = 0.0
    for k in range(n_steps):
        elapsed += float(t[k + 1] - t[k])
        if elapsed >= interval * (1.0 - 1e-12):
            ups.append((k, elapsed, tuple(float(v) for v in U[k, cols])))
            elapsed = 0.0
    nc = th.n_cells
    sparsity = scipy.sparse.diags(
        [np.ones(nc - 1), np.ones(nc), np.ones(nc - 1)], [-1, 0, 1], format="csc"
    )
    new: dict[int, np.ndarray] = {}
    cur = th.initial_state()
    i = 0
    while i < len(ups):
        j = i
        while j + 1 < len(ups) and ups[j + 1][2] == ups[i][2]:
            j += 1
        cond = th.condition(*ups[i][2])
        ends = np.cumsum([u[1] for u in ups[i : j + 1]])
        sol = scipy.integrate.solve_ivp(
            lambda _t, y, c=cond: th.rate(y, c),
            (0.0, float(ends[-1])),
            cur,
            method="Radau",
            t_eval=ends,
            rtol=rtol,
            atol=atol,
            jac_sparsity=sparsity,
        )
        if not sol.success or sol.y.shape[1] != len(ends):
            raise RuntimeError(
                f"scenario {scn.name!r}: the field's integration failed: {sol.message}"
            )
        for m, u in enumerate(ups[i : j + 1]):
            new[u[0]] = sol.y[:, m].copy()
        cur = new[ups[j][0]]
        i = j + 1
    fields = [th.initial_state()]
    for k in range(n_steps):
        fields.append(new.get(k, fields[-1]))
    return fields


def _aero_run(
    scn: Scenario, coupling, fields: Sequence[np.ndarray], extended: bool
) -> tuple[dict[str, np.ndarray], float]:
    """Outputs at t_0..t_N of the structure driven by the held fields (the exact held-input
    step of model_at(F_k), longdouble if ``extended``) and the margin's error bound."""
    t, U = scn.input_table()
    N = len(fields) - 1
    ix = {k: i for i, k in enumerate(SIGNALS)}
    u = U[:, [ix[k] for k in SIGNALS[:5]]]
    cond = U[:, [ix["mach"], ix["q_inf"], ix["a_inf"], ix["alpha"]]]
    model = coupling.model
    local = model.theory == "local"  # the edge flow follows the input alpha, as in reference()
    n = model.n
    struct = [k for k in scn.outputs if k not in _THERMAL_KEYS]
    rows = _output_rows(n, struct)
    dt = np.longdouble if extended else float
    x = np.zeros(2 * n, dtype=dt)
    out = {k: np.zeros(N + 1) for k in scn.outputs}
    margin_err = 0.0

    def system(F: np.ndarray, c: np.ndarray):
        m = coupling.model_at(F)
        m = m.at_incidence(float(c[3])) if local else m
        return m.state_space(float(c[0]), float(c[1]), float(c[2]), 1.0)

    def record(k: int, CD: np.ndarray, A_after: np.ndarray, uk: np.ndarray) -> None:
        nonlocal margin_err
        y = CD.astype(dt) @ np.concatenate([x, uk.astype(dt)])
        for nm, (kind, r) in zip(struct, rows, strict=True):
            if kind == "y":
                out[nm][k] = float(y[r])
            elif kind == "x":
                out[nm][k] = float(x[r])
            elif kind == "margin":
                m, me = _margin(A_after)
                out[nm][k] = m
                margin_err = max(margin_err, me)
        th = coupling.outputs(fields[k])
        for nm, key in _THERMAL_KEYS.items():
            if nm in out:
                out[nm][k] = th[key]

    A, B, C, D = system(fields[0], cond[0])
    record(0, np.hstack([C, D]), A, u[0])
    for k in range(N):
        if k > 0:
            A, B, C, D = system(fields[k], cond[k])
        h = float(t[k + 1] - t[k])
        E = _step_matrix(A, B, h, extended)
        x = E @ np.concatenate([x, u[k].astype(dt)])
        A_after = A if fields[k + 1] is fields[k] else system(fields[k + 1], cond[k])[0]
        record(k + 1, np.hstack([C, D]), A_after, u[k])
    return out, margin_err


def aero_reference(
    scn: Scenario, model=None, extended: bool = True, n_steps: int | None = None
) -> Reference:
    """Reference of an aerodynamic-heating scenario (module docstring): the held fields of
    :func:`held_fields` at the tighter of :data:`AERO_TOLERANCES` driving the exact
    longdouble held-input step; its error estimate is the deviation of the same
    computation at the looser tolerance in float64 (``extended`` False: that one, with
    NaN errors). ``n_steps``: only the first n steps."""
    from ..model.coupling import ThermalCoupling

    model = model_for(scn.parameters, scn.config_file) if model is None else model
    coupling = ThermalCoupling.of(model)
    N = scn.n_steps if n_steps is None else min(int(n_steps), scn.n_steps)
    t = scn.times()[: N + 1]
    runs = (
        [(AERO_TOLERANCES[0], True), (AERO_TOLERANCES[1], False)]
        if extended
        else [(AERO_TOLERANCES[1], False)]
    )
    results = []
    for (rtol, atol), ext in runs:
        fields = held_fields(coupling, scn, N, rtol, atol)
        results.append(_aero_run(scn, coupling, fields, ext))
    values, margin_err = results[0]
    err: dict[str, float] = {}
    for k in scn.outputs:
        if not extended:
            err[k] = math.nan
            continue
        d = float(np.abs(values[k] - results[1][0][k]).max())
        err[k] = max(d, margin_err) if k == "stability_margin" else d
    return Reference(t, values, err)


# ---------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------


def _fmt(v: float) -> str:
    return repr(float(v))


def write_csv(path: Path, names: Sequence[str], columns: Sequence[np.ndarray]) -> Path:
    """CSV by the cross-check rules: quoted names in the first line, C float literals
    (shortest round-trip repr), time first, no trailing separators."""
    path = Path(path)
    cols = [np.asarray(c, dtype=float) for c in columns]
    with path.open("w", newline="\n") as fh:
        fh.write(",".join(f'"{n}"' for n in names) + "\n")
        for row in zip(*cols, strict=False):
            fh.write(",".join(_fmt(v) for v in row) + "\n")
    return path


def read_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """(names, data[rows, cols]) of a cross-check CSV (quoted or bare names)."""
    with Path(path).open() as fh:
        header = fh.readline().strip()
        names = [h.strip().strip('"') for h in header.split(",")]
        data = np.loadtxt(fh, delimiter=",", ndmin=2)
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: {data.shape[1]} columns, {len(names)} names")
    return names, data


def _opt_text(scn: Scenario) -> str:
    return (
        f"StartTime, {scn.start!r}\nStopTime, {scn.stop!r}\nStepSize, {scn.step!r}\n"
        f"RelTol, {scn.rel_tol!r}\n"
    )


_HELD_TEXT = (
    "Reference (_ref.csv): exact solution of the FMU's linear model (hsvcs.model.system."
    "ReducedModel.state_space) with the inputs held over each step, as a conforming host "
    "records it: the sample at t_{k+1} is taken after doStep(t_k, h) with the inputs "
    "u(t_k) still set, y(t_{k+1}) = C x(t_{k+1}) + D u(t_k) (the loads and Q[k] feed "
    "through from the inputs); the first sample is y(t_0) = D u(t_0). stability_margin at "
    "t_{k+1} is -max Re eig A at the condition of t_k. Computed independently of the FMU's "
    "code: a longdouble matrix exponential of [[A, B], [0, 0]] h per step."
)
_HELD_ERROR = (
    "(float64 recursion minus the longdouble reference, which bounds the reference's own "
    "error with a margin of about 2000; stability_margin, a float64 eigenvalue: first-order "
    "bound eps ||A_b||_F / s, A_b the balanced A and s the eigenvalue's condition; a tight "
    "solve_ivp agrees within 1e-9 of the peak on the first steps.)"
)
_AERO_TEXT = (
    "Reference (_ref.csv), heating = 'aerodynamic': the FMU holds a chordwise temperature "
    "field (hsvcs.model.heating.PlateThermal cells) that it updates every thermal_step at "
    "the condition of the step that completes the interval, and the structure sees KT of "
    "the field of the last update. Here each update is the method of lines dT/dt = "
    "PlateThermal.rate(T, condition) (the model's right-hand side: Eckert convection, "
    "radiation, conduction) integrated by scipy.integrate.solve_ivp (Radau, rtol "
    f"{AERO_TOLERANCES[0][0]:g}, atol {AERO_TOLERANCES[0][1]:g} K), not by the FMU's "
    "ROS2 step; the structure by the exact held-input step (longdouble matrix exponential) "
    "of ThermalCoupling.model_at(field).state_space, recorded as for the prescribed mode "
    "(y(t_{k+1}) = C x(t_{k+1}) + D u(t_k); stability_margin and the wall temperatures at "
    "t_{k+1} of the field after the step's update)."
)
_AERO_ERROR = (
    f"(the same computation at rtol {AERO_TOLERANCES[1][0]:g}, atol "
    f"{AERO_TOLERANCES[1][1]:g} K in float64 minus the reference: an upper bound of the "
    "reference's own error; stability_margin also the eigenvalue's first-order bound. The "
    "FMU's ROS2 step is second order: at this thermal_step its deviation from the exact "
    "field is below 1e-7 of the peak wall temperature.)"
)


def _readme(scn: Scenario, ref: Reference, model_name: str = "<Model>") -> str:
    peak = {k: float(np.abs(v).max()) for k, v in ref.values.items()}
    d = scn.design
    cfg = (
        " (config 'square' is the plate of the FMU's default config '': the cross-check runs "
        "with the FMU's default parameters give the same result)"
        if d.is_shipped_square and scn.heating == "prescribed"
        else ""
    )
    aero = scn.heating == "aerodynamic"
    lines = [
        f"{model_name}: {scn.title} (hsvcs reference scenario '{scn.name}')",
        "",
        scn.description,
        "",
        f"Communication step {scn.step:g} s from {scn.start:g} s to {scn.stop:g} s "
        f"({scn.n_steps} steps); parameters: "
        + (", ".join(f"{k} = {v!r}" for k, v in scn.parameters.items()) or "none")
        + cfg
        + ".",
        "",
        f"Depends on: configuration '{d.name}'"
        + (f" (file {d.file})" if d.file else " (shipped with hsvcs)")
        + (f" with the overrides {dict(d.overrides)!r}" if d.overrides else "")
        + f", sha256 {d.sha256()} of the resolved configuration (hsvcs.validation.scenarios."
        f"config_sha256); hsvcs {_hsvcs_version()}. A change of the configuration changes "
        "the reference: regenerate with hsvcs scenarios.",
        "",
        "Inputs (_in.csv): all nine inputs at every communication point, so linear "
        "interpolation at t_k returns the scenario's value u(t_k); the FMU holds the inputs "
        "set at t_k over [t_k, t_k + h].",
        "",
        _AERO_TEXT if aero else _HELD_TEXT,
        "",
        "Estimated error of the reference (max abs; fraction of the signal's peak):",
    ]
    for k in scn.outputs:
        e = ref.error[k]
        frac = e / peak[k] if peak[k] > 0 else 0.0
        lines.append(f"  {k:18s} {e:.2e}  ({frac:.1e} of peak {peak[k]:.6g})")
    lines += [
        _AERO_ERROR if aero else _HELD_ERROR,
        "",
        f"hsvcs check-fmu tolerance: |y - y_ref| <= {scn.rel_tol:g} x max|y_ref| per signal at "
        "every sample. The cross-check band of fmpy (10 % of the range) also applies to the "
        "tree of the FMI cross-check format.",
        "",
    ]
    return "\n".join(lines)


def write_scenario(
    scn: Scenario, out_dir: str | Path, model_name: str | None = None, ref: Reference | None = None
) -> Path:
    """Write <M>_in.csv, <M>_ref.csv, <M>_ref.opt, ReadMe.txt and scenario.json into out_dir
    (<M> = model_name, default the scenario's name)."""
    out = Path(out_dir)
    m = model_name or scn.name
    ref = reference(scn) if ref is None else ref
    bad = [k for k, v in ref.values.items() if not np.all(np.isfinite(v))]
    if bad:
        raise ValueError(
            f"scenario {scn.name!r}: the reference of {', '.join(bad)} is not finite (the "
            f"response of {scn.design.title} grows without bound)"
        )
    t, U = scn.input_table()
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / f"{m}_in.csv", ["time", *SIGNALS], [t, *U.T])
    write_csv(
        out / f"{m}_ref.csv",
        ["time", *scn.outputs],
        [ref.time, *(ref.values[k] for k in scn.outputs)],
    )
    (out / f"{m}_ref.opt").write_text(_opt_text(scn))
    (out / "ReadMe.txt").write_text(_readme(scn, ref, m))
    peak = {k: float(np.abs(v).max()) for k, v in ref.values.items()}
    d = scn.design
    meta = {
        "name": scn.name,
        "template": scn.template,
        "title": scn.title,
        "description": scn.description,
        "parameters": dict(scn.parameters),
        "heating": scn.heating,
        "config": {
            "name": d.name,
            "file": d.file,
            "overrides": dict(d.overrides),
            "sha256": d.sha256(),
        },
        "hsvcs_version": _hsvcs_version(),
        "start": scn.start,
        "stop": scn.stop,
        "step": scn.step,
        "outputs": list(scn.outputs),
        "rel_tol": scn.rel_tol,
        "peak": peak,
        "reference_error": ref.error,
    }
    (out / "scenario.json").write_text(json.dumps(meta, indent=1) + "\n")
    return out


def write_design(
    design: Design,
    out_root: str | Path,
    heating: Iterable[str] = ("prescribed",),
    templates: Iterable[str] | None = None,
    cheap_only: bool = False,
    log: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write the scenarios of ``design`` (:func:`scenarios_for`) into ``out_root/<name>/``."""
    import time

    out = []
    skipped: list[tuple[str, str]] = []
    scns = scenarios_for(design, heating, templates, cheap_only, skipped)
    if log is not None:
        for n, why in skipped:
            log(f"skipped {n} for {design.name}: {why}")
    for scn in scns:
        t0 = time.perf_counter()
        p = write_scenario(scn, Path(out_root) / scn.name)
        out.append(p)
        if log is not None:
            size = sum(f.stat().st_size for f in p.iterdir())
            log(f"wrote {p} ({size / 1e3:.0f} kB) in {time.perf_counter() - t0:.1f} s")
    return out


def write_all(out_root: str | Path = DATA_DIR, names: Iterable[str] | None = None) -> list[Path]:
    """Regenerate the shipped scenario files (default: into the package data)."""
    return [write_scenario(SCENARIOS[n], Path(out_root) / n) for n in (names or SCENARIOS)]


# ---------------------------------------------------------------------------
# Finding the files (package, FMU)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ScenarioFiles:
    """One scenario's files on disk: ``folder/<stem>_in.csv`` etc. and scenario.json."""

    folder: Path
    stem: str

    @property
    def meta(self) -> dict[str, Any]:
        return json.loads((self.folder / "scenario.json").read_text())

    @property
    def name(self) -> str:
        return self.meta["name"]

    def path(self, suffix: str) -> Path:
        """suffix: '_in.csv', '_ref.csv', '_ref.opt'."""
        return self.folder / f"{self.stem}{suffix}"

    def copy_as(self, dest: str | Path, model_name: str) -> Path:
        """Copy into dest as <model_name>_in.csv, _ref.csv, _ref.opt and ReadMe.txt."""
        d = Path(dest)
        d.mkdir(parents=True, exist_ok=True)
        for suf in ("_in.csv", "_ref.csv", "_ref.opt"):
            shutil.copyfile(self.path(suf), d / f"{model_name}{suf}")
        text = (
            (self.folder / "ReadMe.txt").read_text().replace(self.stem + ":", model_name + ":", 1)
        )
        (d / "ReadMe.txt").write_text(text)
        return d


def _scan(root: Path) -> dict[str, ScenarioFiles]:
    out = {}
    for meta in sorted(root.glob("*/scenario.json")):
        name = json.loads(meta.read_text())["name"]
        out[name] = ScenarioFiles(meta.parent, name)
    return out


def package_scenarios() -> dict[str, ScenarioFiles]:
    """The scenarios shipped in the package, by name."""
    return _scan(DATA_DIR)


def fmu_scenarios(fmu: str | Path, dest: str | Path) -> dict[str, ScenarioFiles]:
    """Extract the scenarios an FMU carries (under FMU_SCENARIO_DIR) into dest; {} if none."""
    dest = Path(dest)
    with zipfile.ZipFile(fmu) as z:
        members = [
            m for m in z.namelist() if m.startswith(FMU_SCENARIO_DIR + "/") and not m.endswith("/")
        ]
        for m in members:
            target = dest / m[len(FMU_SCENARIO_DIR) + 1 :]
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(z.read(m))
    return _scan(dest) if members else {}


#: where hsvcs.build's copy of the package puts the scenario files inside an FMU (unused
#: at run time; :func:`add_scenarios_to_fmu` drops them, the copy under extra/ is the one)
EMBEDDED_SCENARIO_DIR = "resources/_hsvcs_fmu/data/scenarios"


FMU_INFO = "extra/hsvcs/fmu.json"
"""What an FMU built by hsvcs build-fmu carries and implements (:func:`fmu_info`)."""


def add_scenarios_to_fmu(
    fmu_path: str | Path,
    names: Iterable[str] | None = None,
    source: str | Path | Sequence[str | Path] = DATA_DIR,
    info: Mapping[str, Any] | None = None,
) -> list[str]:
    """Add scenario files to an existing .fmu (zip) under ``extra/hsvcs/scenarios/<name>/``
    (replacing any there, and dropping the unused copy in the embedded package,
    EMBEDDED_SCENARIO_DIR); returns the names added. ``source``: one folder of scenario
    folders or several (default the shipped ones); ``names``: only these (default all);
    ``info``: also write :data:`FMU_INFO` (else an existing one is kept)."""
    fmu_path = Path(fmu_path)
    roots = [source] if isinstance(source, (str, Path)) else list(source)
    found: dict[str, ScenarioFiles] = {}
    for r in roots:
        for n, f in _scan(Path(r)).items():
            if n in found:
                raise ValueError(f"two scenarios named {n!r} (in {found[n].folder} and {f.folder})")
            found[n] = f
    names = list(found) if names is None else list(names)
    missing = [n for n in names if n not in found]
    if missing:
        where = ", ".join(str(r) for r in roots)
        raise ValueError(f"scenario(s) {missing} not found in {where}: allowed {sorted(found)}")
    tmp = fmu_path.with_suffix(".fmu.tmp")
    drop = (FMU_SCENARIO_DIR + "/", EMBEDDED_SCENARIO_DIR + "/")
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename.startswith(drop) or (info is not None and item.filename == FMU_INFO):
                continue
            zout.writestr(item, zin.read(item.filename))
        for n in names:
            f = found[n]
            for p in sorted(f.folder.iterdir()):
                if p.is_file():
                    zout.write(p, f"{FMU_SCENARIO_DIR}/{n}/{p.name}")
        if info is not None:
            zout.writestr(FMU_INFO, json.dumps(dict(info), indent=1) + "\n")
    tmp.replace(fmu_path)
    return names


def fmu_info(fmu: str | Path) -> dict[str, Any]:
    """What an FMU carries and implements: ``kind`` ('pythonfmu' or 'native'), ``configs``
    (name -> sha256 of each configuration it carries, or None if unknown), ``config_files``
    (True if ``config`` may be a TOML path), ``heating`` (the modes it implements). Read
    from :data:`FMU_INFO`; for an FMU without it, inferred from its files."""
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        if FMU_INFO in names:
            info = json.loads(z.read(FMU_INFO))
            if isinstance(info, dict):
                return info
        md = z.read("modelDescription.xml").decode() if "modelDescription.xml" in names else ""
    from ..fmu.variables import HEATING_MODES

    if 'generationTool="hsvcs.native' in md:
        return {
            "kind": "native",
            "configs": None,
            "config_files": False,
            "heating": list(HEATING_MODES),
        }
    prefix = "resources/_hsvcs_fmu/data/"
    carried = sorted(
        m[len(prefix) : -5]
        for m in names
        if m.startswith(prefix) and m.count("/") == 3 and m.endswith(".toml")
    )
    return {
        "kind": "pythonfmu",
        "configs": dict.fromkeys(carried) if carried else None,
        "config_files": True,
        "heating": list(HEATING_MODES),
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Regenerate the reference scenario files.")
    ap.add_argument("names", nargs="*", help=f"scenarios (default all: {', '.join(SCENARIOS)})")
    ap.add_argument("--out", default=str(DATA_DIR), help="output root (default: package data)")
    args = ap.parse_args(argv)
    for n in args.names or SCENARIOS:
        if n not in SCENARIOS:
            raise SystemExit(f"unknown scenario {n!r}: allowed {', '.join(SCENARIOS)}")
    write_design(SQUARE, args.out, HEATING_ALL, args.names or None, log=print)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
