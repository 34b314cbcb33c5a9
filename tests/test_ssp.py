"""Vehicle-level co-simulation: VehicleTrajectory -> HSVControlSurface as an SSP package,
run by a real master (libcosim).  Runs in a subprocess: the FMUs embed Python and
must not share this test process' interpreter state."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from tolerance import rounding

pytest.importorskip("libcosimpy")
STEP, STOP = 1e-3, 0.3


@pytest.fixture(scope="module")
def cosim(tmp_path_factory, ascent_cosim):
    out = tmp_path_factory.mktemp("ssp")
    return out, ascent_cosim(out, stop=STOP, step=STEP)


def test_package_layout(cosim):
    out, _ = cosim
    with zipfile.ZipFile(out / "ascent.ssp") as z:
        assert {
            "SystemStructure.ssd",
            "resources/VehicleTrajectory.fmu",
            "resources/HSVControlSurface.fmu",
        } <= set(z.namelist())


def test_both_fmus_carry_the_package_version(cosim, root):
    # the version of pyproject.toml (the one source), read from each modelDescription.xml
    import tomllib

    from fmpy import read_model_description

    out, _ = cosim
    version = tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"]
    for name in ("VehicleTrajectory", "HSVControlSurface"):
        md = read_model_description(str(out / f"{name}.fmu"), validate=False)
        assert md.version == version, name


def test_surface_inputs_equal_vehicle_outputs(cosim):
    _, d = cosim
    from hsvcs.analysis.manoeuvre import SIGNALS, ascent

    assert len(d["time"]) == round(STOP / STEP)
    first = dict(zip(SIGNALS, ascent().scalar_inputs(0.0), strict=True))
    for s in SIGNALS:
        v, c = d[f"vehicle.{s}"], d[f"surface.{s}"]
        # the master passes the outputs at each communication point to the next step
        np.testing.assert_array_equal(c[1:], v[:-1], err_msg=s)
        # the first step already sees the vehicle's initial outputs (not zeros)
        # (the vehicle FMU evaluates the same trajectory code at t = 0, its scalar path: exact)
        assert c[0] == float(first[s]), s
        # and the vehicle's outputs are its trajectory at the step's end time: the FMU's time
        # (a sum of steps) and libcosim's (whole nanoseconds) differ by the rounding of the
        # 300 steps, |dt| <= 300 eps t, which moves v by at most max |dv/dt| |dt|
        t = d["time"]
        vdot = np.abs(np.gradient(v, t)).max()
        tol = 2 * rounding(t.size) * t.max() * vdot
        np.testing.assert_allclose(v, ascent().inputs(t)[s], rtol=rounding(4), atol=tol)


def test_surface_responds_to_the_coupled_inputs(cosim):
    _, d = cosim
    assert np.all(np.isfinite(d["surface.tip_displacement"]))
    assert np.abs(d["surface.tip_displacement"]).max() > 0
    # stable at the start of the ascent (Mach 8, cold): positive stability margin
    assert np.all(d["surface.stability_margin"] > 0)


def test_aerodynamic_heating_through_the_ssp_parameter_binding(tmp_path, ascent_cosim):
    """build_ssp.py --heating aerodynamic binds the surface's String parameter in the SSD;
    libcosim applies it: the surface's wall temperatures are the computed field of its
    inputs (equal to SlaveCore stepping the inputs the surface received), not the
    prescribed T_0 + 1.35 delta_T of the vehicle's delta_T."""
    from hsvcs.analysis.manoeuvre import SIGNALS
    from hsvcs.fmu.slave import SlaveCore, Status

    d = ascent_cosim(tmp_path, "--heating", "aerodynamic", stop=STOP, step=STEP)
    core = SlaveCore(lambda msg, status: None, n_exposed=15)
    core.set_param("heating", "aerodynamic")
    assert core.initialize() == Status.OK
    t_max = []
    for k in range(d["time"].size):
        for s in SIGNALS:
            core.set_input(s, float(d[f"surface.{s}"][k]))
        assert core.step(k * STEP, STEP) != Status.ERROR
        t_max.append(core.thermal_outputs()[0])
    # the FMU runs SlaveCore on the same inputs: the same code path (exact)
    np.testing.assert_array_equal(d["surface.T_wall_max"], t_max)
    assert d["surface.T_wall_max"][-1] > 293.15 + 10.0  # the leading edge heats
    prescribed = 293.15 + 1.35 * d["surface.delta_T"]
    assert np.abs(d["surface.T_wall_max"] - prescribed).max() > 10.0
