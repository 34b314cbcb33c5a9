"""Build the vehicle-level co-simulation: VehicleTrajectory.fmu -> HSVControlSurface.fmu
as an SSP 1.0 package (System Structure and Parameterization).

    python examples/ssp/build_ssp.py [--out out/ssp] [--heating aerodynamic]

Writes OUT/VehicleTrajectory.fmu, OUT/HSVControlSurface.fmu and OUT/ascent.ssp
(SystemStructure.ssd + resources/*.fmu). The nine vehicle outputs drive the
nine control-surface inputs of the same names. ``--heating aerodynamic`` binds the
surface's ``heating`` parameter (an inline SSP parameter set): the surface then
computes its temperature from the flight and ignores the vehicle's delta_T.
"""

from __future__ import annotations

import argparse
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from hsvcs.analysis.manoeuvre import SIGNALS
from hsvcs.build import build as build_surface_fmu
from hsvcs.build import build_vehicle

DEFAULT_OUT = Path("out") / "ssp"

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


def system_structure(
    step_size: float = 1e-3, stop_time: float = 20.0, heating: str = "prescribed"
) -> bytes:
    """SystemStructure.ssd: two components and nine connections (and, for
    ``heating = 'aerodynamic'``, the surface's parameter binding)."""
    root = Element(
        "ssd:SystemStructureDescription",
        {
            "xmlns:ssd": SSD,
            "xmlns:ssc": SSC,
            "xmlns:ssv": SSV,
            "version": "1.0",
            "name": "HypersonicVehicleAscent",
        },
    )
    system = SubElement(root, "ssd:System", name="AscentWithControlSurface")
    elements = SubElement(system, "ssd:Elements")
    for name, fmu, conns in (
        ("vehicle", "VehicleTrajectory.fmu", [(s, "output") for s in SIGNALS]),
        (
            "surface",
            "HSVControlSurface.fmu",
            [(s, "input") for s in SIGNALS] + [(s, "output") for s in SURFACE_OUTPUTS],
        ),
    ):
        comp = SubElement(
            elements,
            "ssd:Component",
            name=name,
            source=f"resources/{fmu}",
            type="application/x-fmu-sharedlibrary",
        )
        connectors = SubElement(comp, "ssd:Connectors")
        for cname, kind in conns:
            c = SubElement(connectors, "ssd:Connector", name=cname, kind=kind)
            SubElement(c, "ssc:Real")
        if name == "surface" and heating != "prescribed":
            binding = SubElement(SubElement(comp, "ssd:ParameterBindings"), "ssd:ParameterBinding")
            pset = SubElement(
                SubElement(binding, "ssd:ParameterValues"),
                "ssv:ParameterSet",
                version="1.0",
                name="surface_heating",
            )
            par = SubElement(SubElement(pset, "ssv:Parameters"), "ssv:Parameter", name="heating")
            SubElement(par, "ssv:String", value=heating)
    connections = SubElement(system, "ssd:Connections")
    for s in SIGNALS:
        SubElement(
            connections,
            "ssd:Connection",
            startElement="vehicle",
            startConnector=s,
            endElement="surface",
            endConnector=s,
        )
    SubElement(root, "ssd:DefaultExperiment", startTime="0", stopTime=f"{stop_time:g}")
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root)


def build(out: str | Path = DEFAULT_OUT, heating: str = "prescribed") -> Path:
    """Build both FMUs and the SSP package; returns the .ssp path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    vehicle = build_vehicle(out / "VehicleTrajectory.fmu")
    surface = build_surface_fmu(out / "HSVControlSurface.fmu")
    ssp = out / "ascent.ssp"
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", system_structure(heating=heating))
        z.write(vehicle, "resources/VehicleTrajectory.fmu")
        z.write(surface, "resources/HSVControlSurface.fmu")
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
    args = ap.parse_args(argv)
    print(f"wrote {build(args.out, args.heating)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
