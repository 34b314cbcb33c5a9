"""Configuration: TOML loading, validation and the typed, immutable objects.

Every quantity is SI (lengths in m, angles in rad, temperatures as differences
in K).  A configuration file only lists what differs from the defaults of
docs/model.md §2 (thesis Table 1, the F-104-like surface); unknown keys are errors.

Bad values raise :class:`ConfigError` naming the key, the value and the
allowed range.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import numpy as np

from .limits import (
    N_MODES,
    PISTON_ORDER,
    PLATE_THICKNESS_MIN,
    SWEEP_MAX,
    TAPER,
    TERMS,
    InputError,
    Range,
    RangeError,
)

# Limits of :func:`validate` that do not depend on other values live in hsvcs.model.limits,
# which the FMU's parameter table also uses, so the two cannot drift apart.
from .limits import N_MODES_MAX as N_MODES_MAX  # re-exported (the FMU's parameter table)
from .limits import PISTON_ORDERS as PISTON_ORDERS
from .limits import TERMS_MAX as TERMS_MAX
from .units import K_TO_DEGF

THEORIES = ("classical", "local")
"""``aerodynamics.theory`` (the same as :data:`hsvcs.model.aero.THEORIES`)."""
THESIS_THEORY = "classical"
"""The thesis' aerodynamics (piston theory about the free stream): what the shipped thesis
configurations say and what :func:`thesis_defaults` takes; a configuration that does not say
``theory`` takes the :class:`Aerodynamics` default, "local" (issue 19)."""

DEFAULT_CONFIG = "square"
"""The shipped configuration that :func:`load_config` (None) loads: the default model of the
CLI, of both FMUs (``config = ""``) and of the builds, so that they are one file."""


class ConfigError(InputError):
    """A configuration value is missing, unknown, not a number or out of its allowed range."""


@dataclass(frozen=True)
class Material:
    """Isotropic plate material."""

    youngs_modulus: float = 79.1e9  # E [Pa]
    density: float = 550.0  # rho [kg/m^3]
    thermal_expansion: float = 12.8e-6 * K_TO_DEGF  # alpha_T [1/K] (12.8e-6 /degF)
    poisson_ratio: float = 0.333  # nu [-]


@dataclass(frozen=True)
class PlanformConfig:
    """Trapezoidal, swept planform (docs/model.md §2)."""

    span: float = 3.15  # a [m], root to tip along x
    root_chord: float = 3.15  # c_r [m]
    taper: float = 1.0  # r = c_tip / c_r
    sweep: float = 0.0  # Lambda [rad] of the chord line at sweep_reference, + = tip downstream
    sweep_reference: float = 0.25  # f_ref, chord fraction of the swept line
    plate_thickness: float = 0.07  # h_p [m]


@dataclass(frozen=True)
class Airfoil:
    """Symmetric double wedge and the pivot of the all-moving surface."""

    thickness_ratio: float = 0.0336  # tau_w [-]
    pivot: float | None = None  # y_p [m]; None = root mid-chord c_r / 2


@dataclass(frozen=True)
class Heating:
    """Chordwise temperature profile dT = T_ref * tau(eta) (docs/model.md §5).

    ``profile``: "edge" -> tau = amplitude * (2 eta - 1)^2 (zero at mid-chord),
    "uniform" -> tau = amplitude, "table" -> piecewise linear through
    (eta, tau) scaled by amplitude.
    """

    profile: str = "edge"
    amplitude: float = 1.35
    eta: tuple[float, ...] = ()
    tau: tuple[float, ...] = ()

    def describe(self) -> str:
        """The profile in words and symbols, e.g. ``tau = 1.35 (2 eta - 1)^2 (edge heated,
        zero at mid-chord)``, for reports and plot titles."""
        if self.profile == "edge":
            return f"tau = {self.amplitude:g} (2 eta - 1)^2 (edge heated, zero at mid-chord)"
        if self.profile == "uniform":
            return f"tau = {self.amplitude:g} (uniform)"
        pts = ", ".join(f"({e:g}, {t:g})" for e, t in zip(self.eta, self.tau, strict=True))
        return f"tau = {self.amplitude:g} x piecewise linear through (eta, tau) = {pts}"

    def tau_of_eta(self, eta: np.ndarray) -> np.ndarray:
        """Normalized temperature rise tau(eta) [-] at chord fractions eta."""
        eta = np.asarray(eta, dtype=float)
        if self.profile == "edge":
            return self.amplitude * (2.0 * eta - 1.0) ** 2
        if self.profile == "uniform":
            return np.full_like(eta, self.amplitude)
        return self.amplitude * np.interp(eta, self.eta, self.tau)


@dataclass(frozen=True)
class Thermal:
    """Thermal properties of the plate for computed (aerodynamic) heating (docs/model.md §13).

    The thesis gives only E, rho, nu and alpha_T; E and alpha_T are those of an
    aluminium alloy and rho = 550 kg/m^3 is the smeared density of a built-up
    surface (Table 2: 382 kg over 9.92 m^2 and 0.07 m). Defaults and sources:

    - ``specific_heat`` c [J/(kg K)]: 875, aluminium 2024-T3 at room temperature
      (ASM Aerospace Specification Metals / MatWeb data sheet, which also gives
      121 W/(m K), 2780 kg/m^3 and 23.2e-6 /K, the thesis' 12.8e-6 /degF);
    - ``conductivity`` k [W/(m K)]: 23.9, the chordwise conductivity of the smeared
      section, 121 W/(m K) x 550 / 2780 (the metal fraction conducts, the voids do not);
    - ``emissivity`` eps [-]: 0.8, a high-emittance coated hot structure (as in the
      coupled panel studies of Culler & McNamara, AIAA J. 48(8), 2010); bare aluminium
      is 0.1-0.3, anodised 0.83-0.86, so it assumes such a coating (docs/model.md §13);
    - ``initial_wall_temperature`` [K]: 293.15, the standard reference temperature
      of ISO 1 (20 degC), taken as the stress-free assembly temperature;
    - ``transition_reynolds`` [-]: 5e5, the classical critical flat-plate Reynolds
      number Re_x,c (Schlichting, *Boundary-Layer Theory*; Incropera & DeWitt §7.2).
    """

    specific_heat: float = 875.0
    conductivity: float = 23.9
    emissivity: float = 0.8
    initial_wall_temperature: float = 293.15
    transition_reynolds: float = 5.0e5


@dataclass(frozen=True)
class Discretization:
    """Ritz basis sizes, modal reduction and aerodynamic model."""

    terms: int = 5  # N, deflection polynomials per direction (N^2 terms)
    stress_terms: int = 5  # N_F, stress-function polynomials per direction
    # retained cold modes; 0 = keep the full Ritz basis; "auto" = the cold modes whose
    # frequencies change by less than AUTO_MODES_RTOL when the basis is refined (terms + 2,
    # docs/model.md, "Convergence"). The Python default (thesis Table 1) is 15; a TOML file
    # that does not set it gets "auto" (:func:`from_mapping`), the shipped thesis files 15.
    n_modes: int | str = 15
    piston_order: int = 2  # 1, 2 or 3
    gamma: float = 1.4  # ratio of specific heats


@dataclass(frozen=True)
class Aerodynamics:
    """Aerodynamic theory (docs/model.md §6 and "Local piston theory").

    ``theory = "local"`` (the default: a file or an object that does not say ``theory``):
    first-order piston theory about each face's shock-expansion edge state at the mean
    incidence, with the exact steady shock-expansion loads. ``theory = "classical"``:
    piston theory about the free stream, of ``discretization.piston_order`` (the thesis,
    :data:`THESIS_THEORY`; the shipped thesis configurations say so). Why local is the
    default: docs/configurations.md, ``[aerodynamics]``.
    """

    theory: str = "local"


@dataclass(frozen=True)
class Damping:
    """Structural damping: modal damping ratio ``zeta`` [-] of the cold modes (docs/model.md,
    "Structural damping"). One value for every retained mode, or one per mode (a list at
    least as long as the retained modes). It enters as ``C = diag(2 zeta_k omega_k)`` in the
    mass-normalized modal coordinates; NASTRAN's structural damping g is ``2 zeta``.

    The thesis has no structural damping: the shipped thesis configurations set 0.
    """

    zeta: float | tuple[float, ...] = 0.0

    def ratios(self, n: int) -> np.ndarray:
        """zeta_k [-] of the first ``n`` cold modes; RangeError when a list has fewer
        than ``n`` values."""
        z = self.zeta
        if isinstance(z, tuple):
            if len(z) < n:
                raise ConfigError(
                    f"damping.zeta has {len(z)} values but the model keeps {n} modes "
                    "(allowed: one value, or at least one per retained mode)"
                )
            return np.array(z[:n], dtype=float)
        return np.full(n, float(z))

    def describe(self) -> str:
        """``zeta = 0 (thesis: no structural damping)``, ``zeta = 0.01`` or the list."""
        z = self.zeta
        if isinstance(z, tuple):
            if len(set(z)) == 1:
                z = z[0]
            else:
                return "zeta = [" + ", ".join(f"{v:g}" for v in z) + "] per cold mode"
        if z == 0.0:
            return "zeta = 0 (as the thesis: no structural damping)"
        return f"zeta = {z:g} (g = 2 zeta = {2 * z:g})"


@dataclass(frozen=True)
class SurfaceConfig:
    """Complete, validated description of one control surface model."""

    name: str = "square"
    material: Material = field(default_factory=Material)
    planform: PlanformConfig = field(default_factory=PlanformConfig)
    airfoil: Airfoil = field(default_factory=Airfoil)
    heating: Heating = field(default_factory=Heating)
    discretization: Discretization = field(default_factory=Discretization)
    thermal: Thermal = field(default_factory=Thermal)
    damping: Damping = field(default_factory=Damping)
    aerodynamics: Aerodynamics = field(default_factory=Aerodynamics)

    @property
    def pivot(self) -> float:
        """Pivot line y_p [m] (default root mid-chord)."""
        p = self.airfoil.pivot
        return 0.5 * self.planform.root_chord if p is None else p

    def with_overrides(self, **overrides: Any) -> SurfaceConfig:
        """Return a validated copy with flat overrides, e.g. ``taper=0.75``.

        Accepted keys are the field names of the sections (``taper``,
        ``sweep``, ``plate_thickness``, ``pivot``, ``n_modes``, ``terms``,
        ``stress_terms``, ``piston_order``, ``profile``, ``amplitude``, ``zeta`` ...).
        """
        sections = {s: getattr(self, s) for s in _SECTIONS}
        changes: dict[str, dict[str, Any]] = {s: {} for s in _SECTIONS}
        for key, value in overrides.items():
            if value is None:
                continue
            if key == "zeta" and isinstance(value, list):
                value = tuple(value)
            for s, obj in sections.items():
                if key in {f.name for f in fields(obj)}:
                    changes[s][key] = value
                    break
            else:
                allowed = sorted(f.name for obj in sections.values() for f in fields(obj))
                raise ConfigError(f"unknown override '{key}'; allowed: {', '.join(allowed)}")
        new = replace(self, **{s: replace(sections[s], **c) for s, c in changes.items() if c})
        validate(new)
        return new


_SECTIONS = {
    "material": Material,
    "planform": PlanformConfig,
    "airfoil": Airfoil,
    "heating": Heating,
    "discretization": Discretization,
    "thermal": Thermal,
    "damping": Damping,
    "aerodynamics": Aerodynamics,
}

AUTO = "auto"
"""``n_modes = "auto"``: retained modes chosen by measurement (:data:`AUTO_MODES_RTOL`)."""
AUTO_MODES_RTOL = 0.005
"""n_modes = "auto" keeps the cold modes whose frequencies change by less than this
(relative) when the Ritz basis is refined to terms + 2."""


def _check(key: str, value: Any, ok: bool, allowed: str) -> None:
    if not ok:
        raise ConfigError(f"{key} = {value!r} is out of range (allowed: {allowed})")


_POSITIVE = Range(0.0, None, lo_open=True)

#: allowed range of every numeric key that does not depend on other keys
RANGES: dict[str, Range] = {
    "material.youngs_modulus": Range(0.0, None, lo_open=True, unit="Pa"),
    "material.density": Range(0.0, None, lo_open=True, unit="kg/m^3"),
    "material.thermal_expansion": Range(0.0, None, lo_open=True, unit="1/K"),
    "material.poisson_ratio": Range(0.0, 0.5, lo_open=True, hi_open=True),
    "planform.span": Range(0.0, None, lo_open=True, unit="m"),
    "planform.root_chord": Range(0.0, None, lo_open=True, unit="m"),
    "planform.taper": TAPER,
    "planform.sweep": Range(
        -SWEEP_MAX,
        SWEEP_MAX,
        lo_open=True,
        hi_open=True,
        unit="rad",
        why=f"|sweep| < {math.degrees(SWEEP_MAX):g} deg",
    ),
    "planform.sweep_reference": Range(0.0, 1.0),
    "planform.plate_thickness": Range(PLATE_THICKNESS_MIN, None, lo_open=True, unit="m"),
    "airfoil.thickness_ratio": Range(0.0, 0.5, hi_open=True),
    "airfoil.pivot": Range(unit="m"),
    "heating.amplitude": Range(),
    "discretization.terms": TERMS,
    "discretization.stress_terms": TERMS,
    "discretization.piston_order": PISTON_ORDER,
    "discretization.n_modes": N_MODES,
    "discretization.gamma": Range(1.0, None, lo_open=True),
    "thermal.specific_heat": Range(0.0, None, lo_open=True, unit="J/(kg K)"),
    "thermal.conductivity": Range(0.0, None, lo_open=True, unit="W/(m K)"),
    "thermal.emissivity": Range(0.0, 1.0),
    "thermal.initial_wall_temperature": Range(0.0, None, lo_open=True, unit="K"),
    "thermal.transition_reynolds": Range(0.0, None, lo_open=True),
}

DAMPING_RATIO = Range(0.0, 1.0, hi_open=True, why="modal damping ratio; g = 2 zeta")
"""damping.zeta, each value (the FMU parameter damping_ratio, the CLI's --damping-ratio)."""


def _range_check(key: str, value: Any) -> None:
    try:
        RANGES[key].check(key, value)
    except RangeError as exc:
        raise ConfigError(str(exc)) from None


def validate(cfg: SurfaceConfig) -> None:
    """Raise ConfigError (one line: key, value, allowed range) for the first bad value."""
    for section in _SECTIONS:
        obj = getattr(cfg, section)
        for f in fields(obj):
            key = f"{section}.{f.name}"
            v = getattr(obj, f.name)
            if key == "discretization.n_modes" and v == AUTO:
                continue
            if key in RANGES and not (key == "airfoil.pivot" and v is None):
                _range_check(key, v)
    p, h, d = cfg.planform, cfg.heating, cfg.discretization
    _check(
        "planform.plate_thickness",
        p.plate_thickness,
        p.plate_thickness < 0.5 * min(p.span, p.root_chord * p.taper),
        "< half the smallest in-plane dimension (thin plate)",
    )
    _check(
        "heating.profile",
        h.profile,
        h.profile in ("edge", "uniform", "table"),
        "'edge', 'uniform' or 'table'",
    )
    if h.profile == "table":
        eta = np.asarray(h.eta, dtype=float)
        tau = np.asarray(h.tau, dtype=float)
        _check(
            "heating.eta",
            list(h.eta),
            eta.ndim == 1 and eta.size >= 2,
            "at least two chord fractions",
        )
        _check(
            "heating.tau",
            list(h.tau),
            bool(tau.shape == eta.shape and np.all(np.isfinite(tau))),
            f"{eta.size} finite values (one per eta)",
        )
        _check("heating.eta", list(h.eta), bool(np.all(np.diff(eta) > 0)), "strictly increasing")
        _check("heating.eta", list(h.eta), bool(eta[0] >= 0 and eta[-1] <= 1), "values in [0, 1]")
    _check(
        "aerodynamics.theory",
        cfg.aerodynamics.theory,
        cfg.aerodynamics.theory in THEORIES,
        " or ".join(repr(t) for t in THEORIES),
    )
    if d.n_modes != AUTO:
        _check(
            "discretization.n_modes",
            d.n_modes,
            isinstance(d.n_modes, int) and d.n_modes <= d.terms**2,
            f"an integer in [0, terms^2 = {d.terms**2}] (0 = full Ritz basis) or 'auto'",
        )
    z = cfg.damping.zeta
    values = z if isinstance(z, tuple) else (z,)
    _check(
        "damping.zeta",
        list(values) if isinstance(z, tuple) else z,
        len(values) >= 1,
        "one value or a list",
    )
    for i, v in enumerate(values):
        try:
            DAMPING_RATIO.check("damping.zeta" + (f"[{i}]" if isinstance(z, tuple) else ""), v)
        except RangeError as exc:
            raise ConfigError(str(exc)) from None


def from_mapping(data: Mapping[str, Any], source: str = "<mapping>") -> SurfaceConfig:
    """Build and validate a SurfaceConfig from nested mappings (TOML layout)."""
    data = dict(data)
    name = data.pop("name", Path(source).stem if source != "<mapping>" else "custom")
    kwargs: dict[str, Any] = {}
    for section, cls in _SECTIONS.items():
        values = dict(data.pop(section, {}) or {})
        known = {f.name for f in fields(cls)}
        for key in values:
            if key not in known:
                raise ConfigError(
                    f"{source}: unknown key '{section}.{key}'; allowed: {', '.join(sorted(known))}"
                )
        if section == "discretization" and "n_modes" not in values:
            values["n_modes"] = AUTO  # a user's file: retained modes by measurement
        if section == "damping" and isinstance(values.get("zeta"), list):
            values["zeta"] = tuple(values["zeta"])
        if section == "heating":
            for k in ("eta", "tau"):
                if k in values:
                    items = values[k] if isinstance(values[k], list) else [values[k]]
                    try:
                        values[k] = tuple(Range().check(f"heating.{k}", v) for v in items)
                    except RangeError as exc:
                        raise ConfigError(f"{source}: {exc}") from None
        for key, v in values.items():
            if (
                isinstance(v, int)
                and not isinstance(v, bool)
                and isinstance(getattr(cls(), key), float)
            ):
                values[key] = float(v)
        kwargs[section] = cls(**values)
    if data:
        raise ConfigError(
            f"{source}: unknown key(s) {sorted(data)}; allowed sections: "
            f"{', '.join(_SECTIONS)} and 'name'"
        )
    cfg = SurfaceConfig(name=str(name), **kwargs)
    try:
        validate(cfg)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    return cfg


def _shipped_dir() -> Traversable:
    """The configurations shipped inside the package (``hsvcs/data/*.toml``)."""
    return resources.files(__name__.partition(".")[0]) / "data"


def shipped_configs() -> tuple[str, ...]:
    """Names of the configurations shipped with the package, e.g. ``"square"``."""
    return tuple(sorted(p.name[:-5] for p in _shipped_dir().iterdir() if p.name.endswith(".toml")))


def resolve_config_name(name_or_path: str | Path) -> Traversable:
    """The configuration file named by ``name_or_path``: an existing file, else the
    shipped configuration of that name (``"square"`` or ``"square.toml"``).

    Raises :class:`ConfigError` naming the value and the shipped names."""
    path = Path(name_or_path).expanduser()
    if path.is_file():
        return path
    text = str(name_or_path)
    name = text[:-5] if text.endswith(".toml") else text
    shipped = shipped_configs()
    if name in shipped:
        return _shipped_dir() / f"{name}.toml"
    raise ConfigError(
        f"config '{text}' is neither a file nor a shipped configuration "
        f"(shipped: {', '.join(shipped)})"
    )


def thesis_defaults() -> SurfaceConfig:
    """The thesis' Table 1 surface built in Python: the dataclass defaults with the thesis'
    classical theory (:data:`THESIS_THEORY`); field for field the shipped ``square.toml``."""
    return SurfaceConfig(aerodynamics=Aerodynamics(theory=THESIS_THEORY))


def load_config(name_or_path: str | Path | None = None) -> SurfaceConfig:
    """Load a TOML configuration: a file path or the name of a shipped one
    (:func:`shipped_configs`); ``None`` loads the shipped :data:`DEFAULT_CONFIG` (the
    square plate, classical piston theory as the thesis)."""
    if name_or_path is None:
        name_or_path = DEFAULT_CONFIG
    source = resolve_config_name(name_or_path)
    label = str(name_or_path) if isinstance(source, Path) else source.name
    try:
        data = tomllib.loads(source.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file '{label}' is not valid TOML: {exc}") from None
    return from_mapping(data, source=label)
