"""Build the vehicle-level co-simulation as an SSP 1.0 package (System Structure and
Parameterization): SystemStructure.ssd + resources/*.fmu.

    python examples/ssp/build_ssp.py [--out out/ssp] [--heating prescribed|aerodynamic]
                                     [--surface python|native] [--loop open|closed]

``--loop open`` (default): VehicleTrajectory.fmu plays a prescribed ascent into the
nine inputs of the control surface (OUT/ascent.ssp). ``--loop closed``: RigidVehicle.fmu
(rigid vehicle + pitch-attitude controller), SurfaceActuator.fmu (servo) and the surface,
with the surface's lift and pivot_moment fed back to the vehicle and the actuator
(OUT/loop.ssp; docs/vehicle_loop.md). ``--surface python`` is HSVControlSurface.fmu
(pythonfmu), ``native`` HSVControlSurfaceNative.fmu (generated C); the closed loop's
surface also carries the configuration ``square_rigid`` (square_rigid.toml here, for
run_ssp.py's rigid-surface case). ``--heating aerodynamic`` binds the surface's
``heating`` parameter (an inline SSP parameter set): the surface then computes its
temperature from the flight and ignores the vehicle's delta_T.
"""

from __future__ import annotations

import argparse
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from hsvcs.analysis.manoeuvre import SIGNALS

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = Path("out") / "ssp"
RIGID_CONFIG = HERE / "square_rigid.toml"  # the square plate with 100 x its Young's modulus

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SURFACE_OUTPUTS = (
    "tip_displacement",
    "lift",
    "pivot_moment",
    "stability_margin",
    "T_wall_max",
    "T_leading_edge",
    "delta_T_equivalent",
)
HEATING = ("prescribed", "aerodynamic")
SURFACES = {"python": "HSVControlSurface.fmu", "native": "HSVControlSurfaceNative.fmu"}
LOOPS = ("open", "closed")
VEHICLE_OUTPUTS = ("delta_cmd", "theta", "theta_cmd", "pitch_rate", "gamma", "alpha_vehicle")
ACTUATOR_OUTPUTS = ("delta", "delta_dot", "delta_ddot", "delta_ref", "servo_torque")
#: closed loop: (from component, connector, to component, connector)
LOOP_CONNECTIONS = (
    *(("vehicle", s, "surface", s) for s in SIGNALS),
    ("surface", "lift", "vehicle", "lift"),
    ("surface", "pivot_moment", "vehicle", "pivot_moment"),
    ("surface", "pivot_moment", "actuator", "hinge_moment"),
    ("vehicle", "delta_cmd", "actuator", "delta_cmd"),
    *(("actuator", s, "vehicle", s) for s in ACTUATOR_OUTPUTS[:3]),
)


def native_heating_modes() -> tuple[str, ...]:
    """The heating modes the native surface FMU implements (hsvcs.native.spec)."""
    from hsvcs.native.spec import HEATING_NATIVE

    modes = HEATING_NATIVE
    return (modes,) if isinstance(modes, str) else tuple(modes)


def components(loop: str, surface: str) -> dict[str, tuple[str, list[tuple[str, str]]]]:
    """name -> (FMU file, [(connector, kind)]) of the package's components."""
    surf = SURFACES[surface]
    surface_conns = [(s, "input") for s in SIGNALS] + [(s, "output") for s in SURFACE_OUTPUTS]
    if loop == "open":
        return {
            "vehicle": ("VehicleTrajectory.fmu", [(s, "output") for s in SIGNALS]),
            "surface": (surf, surface_conns),
        }
    vehicle = [(s, "output") for s in (*SIGNALS, *VEHICLE_OUTPUTS)]
    vehicle += [(s, "input") for s in ("lift", "pivot_moment", *ACTUATOR_OUTPUTS[:3])]
    actuator = [("delta_cmd", "input"), ("hinge_moment", "input")]
    actuator += [(s, "output") for s in ACTUATOR_OUTPUTS]
    return {
        "vehicle": ("RigidVehicle.fmu", vehicle),
        "actuator": ("SurfaceActuator.fmu", actuator),
        "surface": (surf, surface_conns),
    }


def connections(loop: str) -> tuple[tuple[str, str, str, str], ...]:
    if loop == "open":
        return tuple(("vehicle", s, "surface", s) for s in SIGNALS)
    return LOOP_CONNECTIONS


def system_structure(
    stop_time: float = 20.0,
    heating: str = "prescribed",
    loop: str = "open",
    surface: str = "python",
) -> bytes:
    """SystemStructure.ssd: the components, their connections and (for ``heating =
    'aerodynamic'``) the surface's parameter binding."""
    root = Element(
        "ssd:SystemStructureDescription",
        {
            "xmlns:ssd": SSD,
            "xmlns:ssc": SSC,
            "xmlns:ssv": SSV,
            "version": "1.0",
            "name": "HypersonicVehicleAscent" if loop == "open" else "HypersonicVehicleLoop",
        },
    )
    name = "AscentWithControlSurface" if loop == "open" else "PitchLoopWithControlSurface"
    system = SubElement(root, "ssd:System", name=name)
    elements = SubElement(system, "ssd:Elements")
    for cname, (fmu, conns) in components(loop, surface).items():
        comp = SubElement(
            elements,
            "ssd:Component",
            name=cname,
            source=f"resources/{fmu}",
            type="application/x-fmu-sharedlibrary",
        )
        connectors = SubElement(comp, "ssd:Connectors")
        for conn, kind in conns:
            c = SubElement(connectors, "ssd:Connector", name=conn, kind=kind)
            SubElement(c, "ssc:Real")
        if cname == "surface" and heating != "prescribed":
            binding = SubElement(SubElement(comp, "ssd:ParameterBindings"), "ssd:ParameterBinding")
            pset = SubElement(
                SubElement(binding, "ssd:ParameterValues"),
                "ssv:ParameterSet",
                version="1.0",
                name="surface_heating",
            )
            par = SubElement(SubElement(pset, "ssv:Parameters"), "ssv:Parameter", name="heating")
            SubElement(par, "ssv:String", value=heating)
    conns_el = SubElement(system, "ssd:Connections")
    for a, ac, b, bc in connections(loop):
        SubElement(
            conns_el,
            "ssd:Connection",
            startElement=a,
            startConnector=ac,
            endElement=b,
            endConnector=bc,
        )
    SubElement(root, "ssd:DefaultExperiment", startTime="0", stopTime=f"{stop_time:g}")
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root)


def check_options(heating: str, surface: str, loop: str) -> None:
    """Raise ValueError for a combination that cannot be built, naming it."""
    for what, value, allowed in (
        ("--heating", heating, HEATING),
        ("--surface", surface, tuple(SURFACES)),
        ("--loop", loop, LOOPS),
    ):
        if value not in allowed:
            raise ValueError(f"{what} {value!r} is not one of {', '.join(allowed)}")
    if surface == "native" and heating not in native_heating_modes():
        raise ValueError(
            f"--surface native --heating {heating}: the native surface FMU implements "
            f"heating = {' or '.join(native_heating_modes())} only; use --surface python "
            f"for computed (aerodynamic) heating"
        )


def build_surface(dest: Path, surface: str, loop: str) -> Path:
    """The surface FMU at ``dest`` (closed loop: with the square_rigid configuration)."""
    from hsvcs.build import build, build_native_fmu

    if surface == "native":
        return build_native_fmu(dest, ["square", RIGID_CONFIG] if loop == "closed" else None)
    return build(dest, [RIGID_CONFIG] if loop == "closed" else ())


def build(
    out: str | Path = DEFAULT_OUT,
    heating: str = "prescribed",
    surface: str = "python",
    loop: str = "open",
) -> Path:
    """Build the FMUs and the SSP package into ``out``; returns the .ssp path
    (``ascent.ssp`` open, ``loop.ssp`` closed)."""
    from hsvcs.build import build_actuator, build_rigid_vehicle, build_vehicle

    check_options(heating, surface, loop)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    builders = {
        "VehicleTrajectory.fmu": build_vehicle,
        "RigidVehicle.fmu": build_rigid_vehicle,
        "SurfaceActuator.fmu": build_actuator,
    }
    files = {}
    for fmu, _ in components(loop, surface).values():
        if fmu in builders:
            files[fmu] = builders[fmu](out / fmu)
        else:
            files[fmu] = build_surface(out / fmu, surface, loop)
    ssp = out / ("ascent.ssp" if loop == "open" else "loop.ssp")
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(
            "SystemStructure.ssd",
            system_structure(heating=heating, loop=loop, surface=surface),
        )
        for fmu, path in files.items():
            z.write(path, f"resources/{fmu}")
    return ssp


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--out", default=str(DEFAULT_OUT), help=f"output folder (default {DEFAULT_OUT})"
    )
    ap.add_argument(
        "--heating",
        choices=HEATING,
        default="prescribed",
        help="the surface's heating parameter (default prescribed: the vehicle's delta_T)",
    )
    ap.add_argument(
        "--surface",
        choices=tuple(SURFACES),
        default="python",
        help="python: HSVControlSurface.fmu (default); native: HSVControlSurfaceNative.fmu",
    )
    ap.add_argument(
        "--loop",
        choices=LOOPS,
        default="open",
        help="open: the prescribed ascent (default); closed: vehicle, actuator and surface",
    )
    args = ap.parse_args(argv)
    try:
        check_options(args.heating, args.surface, args.loop)
    except ValueError as e:
        ap.error(str(e))
    print(f"wrote {build(args.out, args.heating, args.surface, args.loop)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
