"""``hsvcs heating`` / the heating study on the compiled thermal step (issue 21;
hsvcs.cli.runtime, hsvcs.fmu.compiled.CompiledThermal, runtime_api.c hsvrt_thermal_*).

The compiled step is the Python one's algorithm in C (aeroheat.c, the same operations in
the same order, libm's pow/exp/log in place of numpy's): the two paths differ by rounding,
bounded below from the steps' conditioning (tests/tolerance.py), and the flutter margins
of the two fields by the flutter search's own tolerance.
"""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

from hsvcs.analysis.boundary import flutter_point
from hsvcs.analysis.heating_history import heating_history, python_advance, trajectory_steps
from hsvcs.analysis.trajectory import read_columns
from hsvcs.cli import main, runtime
from hsvcs.cli.heating import OPTIONAL, REQUIRED
from hsvcs.fmu import compiled
from hsvcs.model.coupling import ThermalCoupling
from hsvcs.model.heating import _ROS2_GAMMA, MAX_SUBSTEP
from hsvcs.model.limits import InputError
from hsvcs.model.system import load_model
from tolerance import rounding, solved

#: flutter_boundary's default rtol; its root is refined to rtol / 100 (analysis/boundary.py)
SEARCH_RTOL = 1e-4 / 100
#: floating-point operations per cell and ROS2 step outside the solves (flux terms with
#: their pow/exp/log, radiation, conduction, the stage sums): an upper count with margin
OPS_PER_STEP = 256


@pytest.fixture(scope="module")
def lib():
    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.fail("no C compiler: the compiled runtime cannot be built (apt-get install gcc)")
    rt, why = runtime.runtime_library()
    assert rt is not None, why
    return rt


@pytest.fixture(scope="module")
def coupling():
    return ThermalCoupling.of(load_model("square"))


def _ascent(root):
    return read_columns(root / "examples" / "trajectory_ascent.csv", REQUIRED, OPTIONAL)


def _stage_matrix(c: ThermalCoupling, field: np.ndarray, h: float) -> np.ndarray:
    """rho c h I - gamma h (K + D_radiation): the ROS2 stage matrix's conduction and
    radiation part (the convective slope only adds to its diagonal)."""
    th, g = c.thermal, c.thermal._grid
    gh = _ROS2_GAMMA * h
    n = th.n_cells
    A = np.diag(g.heat_capacity + gh * (g.conduction_diagonal + 4 * g.radiation * field**3))
    off = -gh * g.kh_dx2 * np.ones(n - 1)
    return A + np.diag(off, 1) + np.diag(off, -1)


def test_the_compiled_history_equals_the_python_one_on_the_shipped_ascent(lib, coupling, root):
    tr = _ascent(root)
    args = (tr["time_s"], tr["mach"], tr["altitude_m"], tr.get("alpha_rad"))
    ref = heating_history(coupling, *args)
    fast = heating_history(coupling, *args, advance=compiled.CompiledThermal(lib, coupling, None))
    # the field: every step rounds its ~OPS_PER_STEP operations per cell and solves twice
    # with the stage matrix; the errors of the steps add (the heat equation does not
    # amplify them), so the bound is the steps' count times one step's
    n_steps = sum(len(s) for s in trajectory_steps(coupling, *args[:3], np.zeros(11)))
    assert n_steps == 80  # 20 s in 2 s rows, MAX_SUBSTEP = 0.25 s
    A = _stage_matrix(coupling, ref.fields[-1], MAX_SUBSTEP)
    bound = n_steps * (rounding(OPS_PER_STEP) + solved(A, 2.0))
    rise = ref.fields - coupling.thermal.initial_temperature
    err = np.abs(fast.fields - ref.fields).max() / np.abs(rise).max()
    assert 0 < np.abs(rise).max() and err <= bound, (err, bound)
    for k in ref.outputs:
        scale = np.abs(ref.outputs[k]).max()
        assert np.abs(fast.outputs[k] - ref.outputs[k]).max() <= bound * scale, k
    # the margins: the same stability at every row, the flutter Mach within the search's
    # tolerance of both roots plus the field's difference times its sensitivity
    assert list(fast.buckled) == list(ref.buckled) and fast.kind == ref.kind
    last = coupling.model_at(ref.fields[-1])
    hotter = coupling.model_at(ref.fields[-1] + 1.0)  # 1 K more everywhere
    h_end = float(tr["altitude_m"][-1])
    m0 = flutter_point(last, 1.0, h_end, mach_max=ref.mach_max).mach
    m1 = flutter_point(hotter, 1.0, h_end, mach_max=ref.mach_max).mach
    assert m0 is not None and m1 is not None  # the square plate flutters at the end
    dT = np.abs(fast.fields - ref.fields).max()
    sens = abs(m1 - m0)  # |dM_f / dT| for a uniform 1 K [1/K]
    live = np.isfinite(ref.flutter_mach)
    assert np.array_equal(live, np.isfinite(fast.flutter_mach))
    tol = 2 * SEARCH_RTOL * ref.flutter_mach[live] + 2 * sens * dT + 4 * SEARCH_RTOL * m0
    assert np.all(np.abs(fast.flutter_mach[live] - ref.flutter_mach[live]) <= tol)
    mg = np.isfinite(ref.margin)
    assert np.array_equal(mg, np.isfinite(fast.margin))
    assert np.all(np.abs(fast.margin[mg] - ref.margin[mg]) <= tol / ref.mach[mg])


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_cli_steps_compiled_by_default_and_python_when_asked(lib, root, tmp_path, capsys):
    traj = str(root / "examples" / "trajectory_ascent.csv")
    outs = {}
    for name, extra in (("auto", []), ("python", ["--runtime", "python"])):
        outs[name] = tmp_path / f"{name}.csv"
        assert main(["heating", "square", traj, "--out", str(outs[name]), *extra]) == 0
    assert "compiled thermal step not used" not in capsys.readouterr().err
    a, b = _rows(outs["auto"]), _rows(outs["python"])
    assert [list(r) for r in a] == [list(r) for r in b]
    for ra, rb in zip(a, b, strict=True):  # 8 significant digits written: within 1e-7
        for k in ra:
            x, y = float(ra[k]), float(rb[k])
            assert x == y or (np.isnan(x) and np.isnan(y)) or abs(x - y) <= 1e-7 * abs(y), k
    assert runtime.integrator("python") is None


def test_the_fmus_switch_forces_the_python_path(lib, monkeypatch):
    monkeypatch.setenv(compiled.FORCE_ENV, "python")
    assert runtime.integrator("auto") is None
    monkeypatch.delenv(compiled.FORCE_ENV)
    of = runtime.integrator("auto")
    assert of is not None


def test_without_a_compiler_the_python_path_says_so_once(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv(runtime.CACHE_ENV, str(tmp_path / "empty"))
    monkeypatch.setattr(runtime, "_SAID", set())

    def no_compiler(dest):
        raise RuntimeError("C compiler 'gcc' not found: install a C compiler")

    monkeypatch.setattr(runtime, "_build", no_compiler)
    assert runtime.integrator("auto") is None
    assert runtime.integrator("auto") is None
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "compiled thermal step not used" in err[0]
    assert "C compiler 'gcc' not found" in err[0] and "in Python" in err[0]


def test_more_cells_than_the_library_takes_run_in_python(lib, monkeypatch, capsys):
    monkeypatch.setattr(runtime, "_SAID", set())
    cells = int(lib.lib.hsvrt_thermal_cells_max()) + 1
    big = ThermalCoupling.of(load_model("square"), n_cells=cells)
    of = runtime.integrator("auto")
    assert of is not None
    adv = of(big)
    assert not isinstance(adv, compiled.CompiledThermal)
    assert "cells: the compiled runtime steps 2 to" in capsys.readouterr().err


def test_a_detached_shock_gives_the_python_paths_message(lib, coupling):
    t = np.array([0.0, 1.0])
    m, h, al = np.array([1.5, 1.5]), np.array([20000.0, 20000.0]), np.array([0.3, 0.3])
    msgs = []
    for adv in (None, compiled.CompiledThermal(lib, coupling, python_advance(coupling))):
        with pytest.raises(InputError) as exc:
            heating_history(coupling, t, m, h, al, flutter=False, advance=adv)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1] and msgs[0].startswith("trajectory between rows 1 and 2: ")


def test_a_refused_call_keeps_the_field_and_goes_to_the_fallback(lib, coupling):
    calls = []

    def fallback(field, steps):
        calls.append((field.copy(), np.array(steps)))
        return field

    ct = compiled.CompiledThermal(lib, coupling, fallback)
    f0 = coupling.initial_state()
    ok = np.array([[0.1, 12.0, 2.2e5, 299.0, 0.02]])
    for bad in (
        np.array([[0.0, 12.0, 2.2e5, 299.0, 0.02]]),  # h = 0
        np.array([[0.1, np.nan, 2.2e5, 299.0, 0.02]]),  # not finite
        np.array([[0.1, 0.5, 2.2e5, 299.0, 0.02]]),  # subsonic: no edge flow
        np.vstack([ok, [[0.1, 3.0, 2e4, 299.0, 0.6]]]),  # a detached shock at the 2nd step
    ):
        calls.clear()
        out = ct(f0, bad)
        assert len(calls) == 1 and np.array_equal(calls[0][0], f0)  # from the start field
        assert np.array_equal(out, f0) and ct.why()
    field = f0.copy()
    field[3] = np.inf
    calls.clear()
    ct(field, ok)
    assert len(calls) == 1 and "not finite in cell 3" in ct.why()
    with pytest.raises(ValueError, match="steps"):
        ct(f0, np.zeros((2, 4)))
    assert np.array_equal(ct(f0, np.zeros((0, 5))), f0)
