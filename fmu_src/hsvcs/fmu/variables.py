"""The FMU's variable table and modelDescription: the one source of both FMUs' interfaces.

- :func:`variable_specs` lists every variable (name, causality, type, unit,
  start, allowed range, description, output dependencies) in value-reference
  order; the pythonfmu FMU, the native FMU and the README table are generated
  from it;
- :func:`enrich_model_description` turns pythonfmu's bare modelDescription into
  one at the level of the Modelica Association's Reference FMUs
  (UnitDefinitions, TypeDefinitions, min/max, ModelStructure with dependencies
  and InitialUnknowns);
- :func:`exposed_output_names` is the layout of the Real outputs.

The ranges are those of :mod:`hsvcs.model.limits`. Independent of pythonfmu and FMI
libraries.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from ..model import limits
from ..model.config import DAMPING_RATIO, THEORIES, Discretization
from ..model.limits import MACH_ALPHA_MAX, MACH_MIN, MACH_THICKNESS_MAX, Range
from ..model.system import output_names as model_output_names


@dataclass(frozen=True)
class Experiment:
    """A DefaultExperiment: start and stop time and communication step [s]."""

    start_time: float
    stop_time: float
    step_size: float


# ---------------------------------------------------------------------------
# Constants
# ---------------------------------------------------------------------------

#: modes exposed as Q[k], q_modal[k] when no build info is present: the number of
#: modes of the default configuration (hsvcs build-fmu writes the built model's n)
N_EXPOSED: int = int(Discretization().n_modes) or Discretization().terms ** 2

PARAMETER_NAMES: tuple[str, ...] = (
    "config",
    "taper",
    "sweep",
    "plate_thickness",
    "pivot",
    "n_modes",
    "piston_order",
    "temperature_profile",
    "heating",
    "thermal_step",
    "damping_ratio",
    "aero_theory",
)
#: the parameters that are options of the FMU, how it runs the model, not the model's
FMU_OPTIONS: tuple[str, ...] = ("heating", "thermal_step")
#: the model's parameters, those a design overrides (all but ``config`` and the FMU options)
MODEL_OVERRIDES: tuple[str, ...] = tuple(
    n for n in PARAMETER_NAMES if n != "config" and n not in FMU_OPTIONS
)

#: values of the ``heating`` parameter: the prescribed profile scaled by the input
#: delta_T (default), or the field computed from the flight (docs/model.md §13)
HEATING_MODES: tuple[str, ...] = ("prescribed", "aerodynamic")

#: the wall-temperature outputs, in this order (docs/fmu.md, "Aerodynamic heating")
THERMAL_OUTPUT_NAMES: tuple[str, ...] = (
    "T_wall_max",
    "T_wall_mean",
    "T_leading_edge",
    "delta_T_equivalent",
)

#: default interval [s] between updates of the computed temperature field
THERMAL_STEP_START = 0.01

# ISO 2533 standard atmosphere at 85,000 ft = 25908 m, from ambiance 1.3.1
# (ambiance.Atmosphere(25908.0)); hard-coded because the FMU runs with numpy
# and scipy only. tests/test_fmu_infra.py checks them against ambiance.
P_85KFT = 2219.246438652357  # Pa
A_85KFT = 298.9950086736704  # m/s
GAMMA = 1.4
MACH_START = 12.0
Q_START = 0.5 * GAMMA * P_85KFT * MACH_START**2  # Pa, = 223700.04 Pa

#: the FMU's DefaultExperiment (HSVControlSurface.default_experiment)
DEFAULT_EXPERIMENT = Experiment(start_time=0.0, stop_time=20.0, step_size=1e-3)


# ---------------------------------------------------------------------------
# Units and types (FMI 2.0 §2.2.2/2.2.3)
# ---------------------------------------------------------------------------

#: unit name -> SI base-unit exponents; None: no BaseUnit element. The modal
#: quantities of mass-normalized modes carry kg^(1/2), which the integer
#: exponents of an FMI 2.0 BaseUnit cannot express; FMI 2.0 allows a Unit
#: without BaseUnit (the name is then the whole definition).
UNITS: dict[str, dict[str, int] | None] = {
    "1": {},
    "m": {"m": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "K": {"K": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "1/s": {"s": -1},
    "s": {"s": 1},
    "m.kg0.5": None,  # q_modal[k]: m kg^(1/2)
    "N/kg0.5": None,  # Q[k]: N / kg^(1/2) = m kg^(1/2) / s^2
}

#: unit name -> display units (name, factor, offset): display = factor * value + offset
DISPLAY_UNITS: dict[str, list[tuple[str, float, float]]] = {
    "rad": [("deg", 180.0 / math.pi, 0.0)],
    "rad/s": [("deg/s", 180.0 / math.pi, 0.0)],
    "rad/s2": [("deg/s2", 180.0 / math.pi, 0.0)],
    # absolute conversions; delta_T is relativeQuantity="true", so tools drop
    # the offset and 1 K of delta_T displays as 1.8 degF
    "K": [("degF", 1.8, -459.67), ("degC", 1.0, -273.15)],
    "m": [("mm", 1000.0, 0.0)],
    "Pa": [("kPa", 1e-3, 0.0)],
}


@dataclass(frozen=True)
class SimpleType:
    """FMI 2.0 SimpleType of type Real."""

    quantity: str
    unit: str
    display_unit: str | None = None
    relative_quantity: bool = False


TYPES: dict[str, SimpleType] = {
    "Angle": SimpleType("Angle", "rad", "deg"),
    "AngularVelocity": SimpleType("AngularVelocity", "rad/s", "deg/s"),
    "AngularAcceleration": SimpleType("AngularAcceleration", "rad/s2", "deg/s2"),
    "Velocity": SimpleType("Velocity", "m/s"),
    "Acceleration": SimpleType("Acceleration", "m/s2"),
    "MachNumber": SimpleType("MachNumber", "1"),
    "Pressure": SimpleType("Pressure", "Pa"),
    "TemperatureDifference": SimpleType("ThermodynamicTemperature", "K", "degF", True),
    "Temperature": SimpleType("ThermodynamicTemperature", "K", "degF"),
    "Time": SimpleType("Time", "s"),
    "Length": SimpleType("Length", "m"),
    "Force": SimpleType("Force", "N"),
    "Torque": SimpleType("Torque", "N.m"),
    # mass-normalized cold modes (phi_k^T M phi_l = delta_kl, M in kg): the mode
    # shapes carry kg^(-1/2), so q_modal is in m kg^(1/2) and the generalized
    # force Q_k = phi_k^T (QI + QA) in N / kg^(1/2)
    "ModalCoordinate": SimpleType("ModalCoordinate", "m.kg0.5"),
    "GeneralizedForce": SimpleType("GeneralizedForce", "N/kg0.5"),
    "GrowthRate": SimpleType("GrowthRate", "1/s"),
    "Ratio": SimpleType("Ratio", "1"),
}

# ---------------------------------------------------------------------------
# Variable table
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class VarSpec:
    """One FMU variable. ``depends_on``: inputs an output depends on directly
    (``()`` = none, written as ``dependencies=""``); ``initial_depends_on``:
    the same for ModelStructure/InitialUnknowns (inputs and parameters)."""

    name: str
    kind: str  # "Real" | "Integer" | "Boolean" | "String"
    causality: str  # "input" | "output" | "parameter"
    description: str
    start: Any = None
    type: str | None = None  # key of TYPES (Real only)
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False  # the bound value itself is rejected (a_inf > 0)
    max_exclusive: bool = False  # likewise for max (|sweep| < 60 deg)
    depends_on: tuple[str, ...] = ()
    initial_depends_on: tuple[str, ...] = ()
    why: str = ""  # reason of the range, appended to range errors

    @property
    def variability(self) -> str:
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.kind == "Real" else "discrete"

    @property
    def unit(self) -> str | None:
        return TYPES[self.type].unit if self.type else None

    @property
    def range(self) -> Range:
        """The allowed range (:class:`hsvcs.model.limits.Range`) of a number variable."""
        return Range(
            self.min, self.max, self.min_exclusive, self.max_exclusive, self.unit or "", self.why
        )

    def range_text(self) -> str:
        return self.range.text()


def _bounds(r: Range) -> dict[str, Any]:
    """VarSpec keyword arguments of a :class:`Range` (min, max, exclusivity, reason)."""
    return {
        "min": r.lo,
        "max": r.hi,
        "min_exclusive": r.lo_open,
        "max_exclusive": r.hi_open,
        "why": r.why,
    }


# structural dependencies (docs/model.md §6, §8): the pressure field depends on alpha,
# alpha_dot, h_dot (not on the accelerations) through 4q/(MU) and U = M a_inf;
# the generalized forces QI + QA also on the accelerations; delta_T enters only
# the stiffness, i.e. the state equation.
_LOAD_DEPS = ("alpha", "alpha_dot", "h_dot", "mach", "q_inf", "a_inf")
_Q_DEPS = ("alpha", "alpha_dot", "alpha_ddot", "h_dot", "h_ddot", "mach", "q_inf", "a_inf")
_MARGIN_DEPS = ("mach", "q_inf", "a_inf", "delta_T")


def variable_specs(n: int = N_EXPOSED) -> list[VarSpec]:
    """The FMU variables in value-reference order (vr = position, from 0)."""
    P = PARAMETER_NAMES
    v: list[VarSpec] = [
        VarSpec(
            "alpha",
            "Real",
            "input",
            "Rigid pitch angle of the surface, nose up positive",
            0.0,
            "Angle",
            **_bounds(limits.ALPHA),
        ),
        VarSpec(
            "alpha_dot", "Real", "input", "Rigid pitch rate d(alpha)/dt", 0.0, "AngularVelocity"
        ),
        VarSpec(
            "alpha_ddot",
            "Real",
            "input",
            "Rigid pitch acceleration d2(alpha)/dt2",
            0.0,
            "AngularAcceleration",
        ),
        VarSpec("h_dot", "Real", "input", "Rigid plunge velocity, down positive", 0.0, "Velocity"),
        VarSpec(
            "h_ddot",
            "Real",
            "input",
            "Rigid plunge acceleration, down positive",
            0.0,
            "Acceleration",
        ),
        VarSpec(
            "mach",
            "Real",
            "input",
            f"Free-stream Mach number (error below 1; warning below {MACH_MIN:g}, where piston "
            f"theory is not valid, and where mach * thickness_ratio > {MACH_THICKNESS_MAX:g} or "
            f"abs(mach * alpha) > {MACH_ALPHA_MAX:g}, where it loses accuracy)",
            MACH_START,
            "MachNumber",
            **_bounds(limits.MACH_INPUT),
        ),
        VarSpec(
            "q_inf",
            "Real",
            "input",
            "Free-stream dynamic pressure rho U^2/2 (start: Mach 12 at 85,000 ft)",
            Q_START,
            "Pressure",
            **_bounds(limits.Q_INF),
        ),
        VarSpec(
            "delta_T",
            "Real",
            "input",
            "Reference temperature rise T_ref of the heating profile (quasi-static); "
            "at or above the buckling temperature the output buckled is true; "
            "ignored when heating = 'aerodynamic'",
            0.0,
            "TemperatureDifference",
        ),
        VarSpec(
            "a_inf",
            "Real",
            "input",
            "Free-stream speed of sound (start: standard atmosphere at 85,000 ft), must be > 0",
            A_85KFT,
            "Velocity",
            **_bounds(limits.A_INF),
        ),
        VarSpec(
            "tip_displacement",
            "Real",
            "output",
            "Elastic deflection w at the tip mid-chord point, up positive",
            type="Length",
            depends_on=(),
            initial_depends_on=(),
        ),
    ]
    v += [
        VarSpec(
            f"Q[{k}]",
            "Real",
            "output",
            f"Generalized force on mass-normalized cold mode {k} (modes in ascending cold "
            f"frequency): the right-hand side of q_{k}'' + ... = Q_{k}, i.e. phi_{k}^T (QI + QA) "
            f"with phi_{k}^T M phi_{k} = 1; Q[{k}] / phi_{k}(P) [N] is the force on the mode "
            f"scaled to 1 m at a point P (docs/fmu.md, 'Modes and generalized forces'); "
            f"0 if n_modes < {k}",
            type="GeneralizedForce",
            depends_on=_Q_DEPS,
            initial_depends_on=_Q_DEPS + P,
        )
        for k in range(1, n + 1)
    ]
    v += [
        VarSpec(
            "lift",
            "Real",
            "output",
            "Lift: integral of the net upward piston-theory pressure (rigid and elastic motion)",
            type="Force",
            depends_on=_LOAD_DEPS,
            initial_depends_on=_LOAD_DEPS + P,
        ),
        VarSpec(
            "pivot_moment",
            "Real",
            "output",
            "Moment of the pressure field about the pivot line y = y_p, nose up positive",
            type="Torque",
            depends_on=_LOAD_DEPS,
            initial_depends_on=_LOAD_DEPS + P,
        ),
    ]
    v += [
        VarSpec(
            f"q_modal[{k}]",
            "Real",
            "output",
            f"Coordinate of mass-normalized cold mode {k}: w(x, y) = sum_k phi_k(x, y) q_k; "
            f"phi_{k}(P) q_modal[{k}] [m] is the deflection of mode {k} at a point P; "
            f"0 if n_modes < {k}",
            type="ModalCoordinate",
            depends_on=(),
            initial_depends_on=(),
        )
        for k in range(1, n + 1)
    ]
    v += [
        VarSpec(
            "stability_margin",
            "Real",
            "output",
            "Minus the largest real part of the eigenvalues of the frozen system at the current "
            "inputs; negative: fluttering or diverging",
            type="GrowthRate",
            depends_on=_MARGIN_DEPS,
            initial_depends_on=_MARGIN_DEPS + P,
        ),
        VarSpec(
            "buckled",
            "Boolean",
            "output",
            "True when delta_T (heating = 'aerodynamic': the computed temperature field) is "
            "at or above the thermal buckling temperature (the linear model is not "
            "meaningful there)",
            depends_on=("delta_T",),
            initial_depends_on=("delta_T",) + P,
        ),
        VarSpec(
            "config",
            "String",
            "parameter",
            "Model configuration TOML: empty = square plate shipped in the FMU; the name of a "
            "shipped config (resources/_hsvcs_fmu/data/<name>.toml) or a file path",
            "",
        ),
        VarSpec(
            "taper",
            "Real",
            "parameter",
            "Override (used only if set): taper ratio c_tip/c_r, allowed "
            f"{limits.TAPER.text()} ({limits.TAPER.lo:g} excluded); start = shipped default",
            1.0,
            "Ratio",
            **_bounds(limits.TAPER),
        ),
        VarSpec(
            "sweep",
            "Real",
            "parameter",
            "Override (used only if set): sweep angle of the reference chord line, "
            "tip aft positive",
            0.0,
            "Angle",
            -limits.SWEEP_MAX,
            limits.SWEEP_MAX,
            min_exclusive=True,
            max_exclusive=True,
        ),
        VarSpec(
            "plate_thickness",
            "Real",
            "parameter",
            "Override (used only if set): plate thickness h_p (below half the smallest "
            "in-plane dimension)",
            0.07,
            "Length",
            limits.PLATE_THICKNESS_MIN,
            None,
            min_exclusive=True,
        ),
        VarSpec(
            "pivot",
            "Real",
            "parameter",
            "Override (used only if set): chordwise position y_p of the pivot line from the "
            "root leading edge",
            1.575,
            "Length",
        ),
        VarSpec(
            "n_modes",
            "Integer",
            "parameter",
            f"Override (used only if set): number of retained modes (0 = full Ritz basis); "
            f"at most terms^2 of the configuration (25 for the shipped ones); "
            f"Q[k], q_modal[k] exposed for k <= {n}, "
            f"all modes enter the other outputs",
            n,
            min=0,
            max=limits.N_MODES_MAX,
        ),
        VarSpec(
            "piston_order",
            "Integer",
            "parameter",
            "Override (used only if set): piston-theory order 1, 2 or 3",
            2,
            min=limits.PISTON_ORDERS[0],
            max=limits.PISTON_ORDERS[1],
        ),
        VarSpec(
            "temperature_profile",
            "String",
            "parameter",
            "Override (used only if set): chordwise temperature profile, 'edge' or 'uniform'",
            "edge",
        ),
    ]
    # wall temperatures (docs/model.md §13): from delta_T and the profile (prescribed),
    # from the computed field, a state (aerodynamic)
    field = " (prescribed: of T_0 + delta_T tau(eta); aerodynamic: of the computed field)"
    v += [
        VarSpec(
            name,
            "Real",
            "output",
            text,
            type=kind,
            depends_on=("delta_T",),
            initial_depends_on=("delta_T",) + P,
        )
        for name, kind, text in (
            ("T_wall_max", "Temperature", "Largest wall temperature over the chord" + field),
            ("T_wall_mean", "Temperature", "Chordwise mean wall temperature" + field),
            ("T_leading_edge", "Temperature", "Wall temperature at the leading edge" + field),
            (
                "delta_T_equivalent",
                "TemperatureDifference",
                "The delta_T of the prescribed profile closest to the field: the projection "
                "of its rise above the stress-free temperature T_0 on tau(eta) (prescribed: "
                "delta_T itself)",
            ),
        )
    ]
    v += [
        VarSpec(
            "heating",
            "String",
            "parameter",
            "Temperature field: 'prescribed' = the profile scaled by the input delta_T; "
            "'aerodynamic' = computed from the flight (Mach, q_inf, a_inf, alpha: "
            "shock-expansion edge flow, Eckert heating, radiation, chordwise conduction), "
            "starting uniform at the stress-free temperature; delta_T is then ignored",
            HEATING_MODES[0],
        ),
        VarSpec(
            "thermal_step",
            "Real",
            "parameter",
            "Interval of simulated time between updates of the computed temperature "
            "field (heating = 'aerodynamic'; at least one communication step): the "
            "structure sees the field of the last update",
            THERMAL_STEP_START,
            "Time",
            **_bounds(limits.THERMAL_STEP),
        ),
        VarSpec(
            "damping_ratio",
            "Real",
            "parameter",
            "Override (used only if set): structural modal damping ratio zeta of every "
            "retained mode (NASTRAN's g = 2 zeta; [damping] zeta of the configuration, "
            "whose per-mode list it replaces by this one value); allowed "
            f"{DAMPING_RATIO.text()}, 0 = none (as the thesis); start = shipped default",
            0.0,
            "Ratio",
            **_bounds(DAMPING_RATIO),
        ),
        VarSpec(
            "aero_theory",
            "String",
            "parameter",
            "Override (used only if set): aerodynamic theory, 'classical' (piston theory about "
            "the free stream, of piston_order; the thesis) or 'local' (first-order piston "
            "theory about each face's shock-expansion flow at the input alpha, with the exact "
            "steady loads); a configuration that does not say [aerodynamics] theory takes "
            "'local'; start = shipped default",
            THEORIES[0],
        ),
    ]
    return v


VARIABLES: list[VarSpec] = variable_specs()
SPEC_BY_NAME: dict[str, VarSpec] = {s.name: s for s in VARIABLES}


# ---------------------------------------------------------------------------
# modelDescription.xml
# ---------------------------------------------------------------------------


def _fmt(x: float) -> str:
    """Shortest round-trip representation of a float for XML."""
    return repr(float(x))


def enrich_model_description(root: Element, specs: Sequence[VarSpec] = VARIABLES) -> Element:
    """Complete pythonfmu's modelDescription ``root`` in place and return it.

    Adds UnitDefinitions, TypeDefinitions, units/min/max/declaredType on the
    variables, the capability flags and a complete ModelStructure.
    """
    spec = {s.name: s for s in specs}
    cs = root.find("CoSimulation")
    if cs is None:
        raise ValueError("the modelDescription has no CoSimulation element")
    for k, val in (
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canInterpolateInputs", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
    ):
        cs.set(k, val)

    # element order of fmiModelDescription (FMI 2.0 XSD): CoSimulation,
    # UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment, ...
    for old in root.findall("UnitDefinitions") + root.findall("TypeDefinitions"):
        root.remove(old)
    pos = list(root).index(cs) + 1
    used_units = {TYPES[s.type].unit for s in specs if s.type}
    units = Element("UnitDefinitions")
    for name, exps in UNITS.items():
        if name not in used_units:
            continue
        u = SubElement(units, "Unit", name=name)
        if exps is not None:
            SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
        for dname, factor, offset in DISPLAY_UNITS.get(name, []):
            attrs = {"name": dname, "factor": _fmt(factor)}
            if offset:
                attrs["offset"] = _fmt(offset)
            SubElement(u, "DisplayUnit", attrs)
    types = Element("TypeDefinitions")
    for tname in sorted({s.type for s in specs if s.type}):
        t = TYPES[tname]
        st = SubElement(types, "SimpleType", name=tname)
        attrs = {"quantity": t.quantity, "unit": t.unit}
        if t.display_unit:
            attrs["displayUnit"] = t.display_unit
        if t.relative_quantity:
            attrs["relativeQuantity"] = "true"
        SubElement(st, "Real", attrs)
    root.insert(pos, units)
    root.insert(pos + 1, types)

    mv = root.find("ModelVariables")
    if mv is None:
        raise ValueError("the modelDescription has no ModelVariables element")
    index: dict[str, int] = {}
    for i, sv in enumerate(mv.findall("ScalarVariable"), start=1):
        name = sv.get("name", "")
        index[name] = i
        s = spec.get(name)
        elem = sv.find(s.kind) if s is not None else None
        if s is None or elem is None:
            continue
        sv.set("description", s.description)
        sv.set("causality", s.causality)
        sv.set("variability", s.variability)
        if s.causality == "parameter":
            sv.set("initial", "exact")
        if s.kind == "Real":
            if s.type:
                t = TYPES[s.type]
                elem.set("declaredType", s.type)
                elem.set("unit", t.unit)
                if t.display_unit:
                    elem.set("displayUnit", t.display_unit)
                if t.relative_quantity:
                    elem.set("relativeQuantity", "true")
            if s.min is not None:
                elem.set("min", _fmt(s.min))
            if s.max is not None:
                elem.set("max", _fmt(s.max))
            if elem.get("start") is not None and s.start is not None:
                elem.set("start", _fmt(s.start))  # pythonfmu writes only 16 digits
        elif s.kind == "Integer":
            if s.min is not None:
                elem.set("min", str(int(s.min)))
            if s.max is not None:
                elem.set("max", str(int(s.max)))

    for old in root.findall("ModelStructure"):
        root.remove(old)
    ms = SubElement(root, "ModelStructure")
    outs = [s for s in specs if s.causality == "output"]

    def deps(names: Sequence[str]) -> str:
        return " ".join(str(j) for j in sorted(index[n] for n in names))

    o = SubElement(ms, "Outputs")
    for s in outs:
        SubElement(o, "Unknown", index=str(index[s.name]), dependencies=deps(s.depends_on))
    iu = SubElement(ms, "InitialUnknowns")
    for s in sorted(outs, key=lambda s: index[s.name]):
        SubElement(iu, "Unknown", index=str(index[s.name]), dependencies=deps(s.initial_depends_on))
    return root


#: FMU parameter name -> keyword of load_model (hsvcs.model.system calls the profile "profile"
#: and the damping ratio "zeta", [damping] zeta)
OVERRIDE_KEYS: dict[str, str] = {
    "temperature_profile": "profile",
    "damping_ratio": "zeta",
    "aero_theory": "theory",
}


def exposed_output_names(n: int = N_EXPOSED) -> list[str]:
    """Layout of the exposed Real outputs (without stability_margin): the model's
    outputs (:func:`hsvcs.model.system.output_names`) followed by q_modal[1..n]."""
    return [*model_output_names(n), *(f"q_modal[{k}]" for k in range(1, n + 1))]
