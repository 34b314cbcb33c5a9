"""``hsvcs heating`` / the heating study on the compiled thermal step (issue 21;
hsvcs.cli.runtime, hsvcs.fmu.compiled.CompiledThermal, runtime_api.c hsvrt_thermal_*).

The compiled step is the Python one's algorithm in C (aeroheat.c, the same operations in
the same order, libm's pow/exp/log in place of numpy's): the two paths differ by rounding,
bounded below from the steps' conditioning (tests/tolerance.py), and the flutter margins
of the two fields by the flutter search's own tolerance.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest

from hsvcs.analysis.boundary import flutter_point
from hsvcs.analysis.heating_history import heating_history, python_advance, trajectory_steps
from hsvcs.analysis.trajectory import read_columns
from hsvcs.cli import main
from hsvcs.cli import runtime as cli_runtime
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
def lib(runtime):
    """The CLI's loaded library: the session's build (conftest.py) in the CLI's cache."""
    rt, why = cli_runtime.runtime_library()
    assert rt is not None, why
    assert rt.path == runtime  # the session fixture's file, not a second build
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


class Ascent(NamedTuple):
    """The shipped ascent on both paths and the derived bounds of their differences."""

    ref: Any
    fast: Any
    bound: float  # the field's relative bound (of the largest rise)
    rise: float  # the largest temperature rise [K]
    m0: float  # the flutter Mach at the end [-]
    sens: float  # |dM_f / dT| for a uniform 1 K [1/K]

    def flutter_tol(self, mach: np.ndarray, dT: float) -> np.ndarray:
        """The flutter Mach's bound: the search's tolerance of both roots plus the field's
        difference ``dT`` [K] times its sensitivity."""
        return 2 * SEARCH_RTOL * mach + 2 * self.sens * dT + 4 * SEARCH_RTOL * self.m0


@pytest.fixture(scope="module")
def ascent(lib, coupling, root) -> Ascent:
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
    rise = float(np.abs(ref.fields - coupling.thermal.initial_temperature).max())
    last = coupling.model_at(ref.fields[-1])
    hotter = coupling.model_at(ref.fields[-1] + 1.0)  # 1 K more everywhere
    h_end = float(tr["altitude_m"][-1])
    m0 = flutter_point(last, 1.0, h_end, mach_max=ref.mach_max).mach
    m1 = flutter_point(hotter, 1.0, h_end, mach_max=ref.mach_max).mach
    assert m0 is not None and m1 is not None  # the square plate flutters at the end
    return Ascent(ref, fast, bound, rise, m0, abs(m1 - m0))


def test_the_compiled_history_equals_the_python_one_on_the_shipped_ascent(ascent):
    ref, fast, bound = ascent.ref, ascent.fast, ascent.bound
    err = np.abs(fast.fields - ref.fields).max() / ascent.rise
    assert 0 < ascent.rise and err <= bound, (err, bound)
    for k in ref.outputs:
        scale = np.abs(ref.outputs[k]).max()
        assert np.abs(fast.outputs[k] - ref.outputs[k]).max() <= bound * scale, k
    # the margins: the same stability at every row, the flutter Mach within the search's
    # tolerance of both roots plus the field's difference times its sensitivity
    assert list(fast.buckled) == list(ref.buckled) and fast.kind == ref.kind
    dT = np.abs(fast.fields - ref.fields).max()
    live = np.isfinite(ref.flutter_mach)
    assert np.array_equal(live, np.isfinite(fast.flutter_mach))
    tol = ascent.flutter_tol(ref.flutter_mach[live], dT)
    assert np.all(np.abs(fast.flutter_mach[live] - ref.flutter_mach[live]) <= tol)
    mg = np.isfinite(ref.margin)
    assert np.array_equal(mg, np.isfinite(fast.margin))
    assert np.all(np.abs(fast.margin[mg] - ref.margin[mg]) <= tol / ref.mach[mg])


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


#: half a unit in the 8th significant digit (the OUT.csv's %.8g), relative
WRITTEN = 5e-8


def test_the_cli_steps_compiled_by_default_and_python_when_asked(ascent, root, tmp_path, capsys):
    traj = str(root / "examples" / "trajectory_ascent.csv")
    outs = {}
    for name, extra in (("auto", []), ("python", ["--runtime", "python"])):
        outs[name] = tmp_path / f"{name}.csv"
        assert main(["heating", "square", traj, "--out", str(outs[name]), *extra]) == 0
    assert "compiled thermal step not used" not in capsys.readouterr().err
    a, b = _rows(outs["auto"]), _rows(outs["python"])
    assert [list(r) for r in a] == [list(r) for r in b]
    # per column: the paths' derived bound (the ascent's, the same trajectory and model)
    # plus both values' rounding to the 8 digits written
    ref, dT = ascent.ref, ascent.bound * ascent.rise
    absolute = {k: ascent.bound * float(np.abs(v).max()) for k, v in ref.outputs.items()}
    assert len(a) == ref.mach.size
    for ra, rb, mach in zip(a, b, ref.mach, strict=True):
        assert ra["time_s"] == rb["time_s"] and ra["buckled"] == rb["buckled"]
        fm = float(rb["flutter_mach"])
        for k in ra:
            if k in ("time_s", "buckled"):
                continue
            x, y = float(ra[k]), float(rb[k])
            if np.isnan(y) or (y == 0.0 and k == "flutter_mach"):  # stable / buckled
                assert x == y or (np.isnan(x) and np.isnan(y)), k
                continue
            if k == "flutter_mach":
                tol = float(ascent.flutter_tol(np.array(fm), dT))
            elif k == "margin":
                tol = float(ascent.flutter_tol(np.array(fm), dT)) / mach
            else:  # a temperature: an output's or the field's at a station
                tol = absolute.get(k, dT)
            assert abs(x - y) <= tol + WRITTEN * (abs(x) + abs(y)), (k, x, y, tol)
    assert cli_runtime.integrator("python") is None


def test_the_fmus_switch_forces_the_python_path(lib, monkeypatch):
    monkeypatch.setenv(compiled.FORCE_ENV, "python")
    assert cli_runtime.integrator("auto") is None
    monkeypatch.delenv(compiled.FORCE_ENV)
    of = cli_runtime.integrator("auto")
    assert of is not None


def test_without_a_compiler_the_python_path_says_so_once(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv(cli_runtime.CACHE_ENV, str(tmp_path / "empty"))
    monkeypatch.setattr(cli_runtime, "_SAID", set())

    def no_compiler(dest, key):
        raise RuntimeError("C compiler 'gcc' not found: install a C compiler")

    monkeypatch.setattr(cli_runtime, "_build", no_compiler)
    assert cli_runtime.integrator("auto") is None
    assert cli_runtime.integrator("auto") is None
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "building the compiled thermal step once" in err[0]
    assert "compiled thermal step not used" in err[1]
    assert "C compiler 'gcc' not found" in err[1] and "in Python" in err[1]


def test_more_cells_than_the_library_takes_run_in_python(lib, monkeypatch, capsys):
    monkeypatch.setattr(cli_runtime, "_SAID", set())
    cells = int(lib.lib.hsvrt_thermal_cells_max()) + 1
    big = ThermalCoupling.of(load_model("square"), n_cells=cells)
    of = cli_runtime.integrator("auto")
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


# -- the cache (hsvcs.cli.runtime): keys, builds, pruning, a library pruned before it loads


def _stub_build(monkeypatch, calls: list[Path]) -> None:
    """build_runtime writes a stub file (no compiler run) and records where; nothing said yet."""
    import hsvcs.native.build as nb

    monkeypatch.setattr(cli_runtime, "_SAID", set())

    def stub(dest, *args, **kwargs):
        calls.append(Path(dest))
        Path(dest).write_bytes(b"stub")
        return Path(dest)

    monkeypatch.setattr(nb, "build_runtime", stub)


def _libs(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.suffix != ".lock")


def test_the_key_follows_the_sources_stat_and_ignores_bytecode(tmp_path, monkeypatch):
    pkg = tmp_path / "pkg"
    for f in ("model/a.py", "native/c/b.c", "data/c.toml", "__init__.py", "build.py"):
        (pkg / f).parent.mkdir(parents=True, exist_ok=True)
        (pkg / f).write_text("x = 1\n")
    (pkg / "fmu").mkdir()
    monkeypatch.setattr(cli_runtime, "_PACKAGE", pkg)
    k0 = cli_runtime.source_key()
    assert k0 == cli_runtime.source_key() and len(k0) == 16  # stat only: the same each call
    (pkg / "model" / "__pycache__").mkdir()
    (pkg / "model" / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"\0")
    (pkg / "model" / "notes.txt").write_text("not a source")
    assert cli_runtime.source_key() == k0
    st = os.stat(pkg / "native" / "c" / "b.c")
    os.utime(pkg / "native" / "c" / "b.c", ns=(st.st_atime_ns, st.st_mtime_ns + 1))
    k1 = cli_runtime.source_key()
    assert k1 != k0  # an edit (a new modification time)
    (pkg / "fmu" / "d.py").write_text("")
    assert cli_runtime.source_key() not in (k0, k1)  # a new file


def test_a_build_says_so_and_keeps_the_other_installs_libraries(tmp_path, monkeypatch, capsys):
    cache = tmp_path / "cache"
    monkeypatch.setenv(cli_runtime.CACHE_ENV, str(cache))
    calls: list[Path] = []
    _stub_build(monkeypatch, calls)
    cache.mkdir()
    other = cache / "libhsvcs_runtime-0123456789abcdef.so"  # another venv's
    other.write_bytes(b"other")
    path = cli_runtime.ensure_library()
    assert path == cli_runtime.library_path() and path.read_bytes() == b"stub"
    assert len(calls) == 1 and calls[0].parent == cache and calls[0] != path  # a temp file
    assert _libs(cache) == sorted([other.name, path.name])  # no temp file left
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "building the compiled thermal step once" in err[0]
    assert str(cache) in err[0] and "--runtime python" in err[0]
    assert cli_runtime.ensure_library() == path and len(calls) == 1  # cached: no note
    assert capsys.readouterr().err == ""


def test_a_failed_build_leaves_no_temporary_file(tmp_path, monkeypatch):
    import hsvcs.native.build as nb

    monkeypatch.setenv(cli_runtime.CACHE_ENV, str(tmp_path))

    def fails(dest, *args, **kwargs):
        Path(dest).write_bytes(b"half")
        raise RuntimeError("gcc: internal compiler error")

    monkeypatch.setattr(nb, "build_runtime", fails)
    with pytest.raises(RuntimeError, match="internal compiler error"):
        cli_runtime.ensure_library()
    assert _libs(tmp_path) == []


def test_sources_changing_during_the_build_install_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(cli_runtime.CACHE_ENV, str(tmp_path))
    calls: list[Path] = []
    _stub_build(monkeypatch, calls)
    keys = iter(f"{i:016x}" for i in range(100))
    monkeypatch.setattr(cli_runtime, "source_key", lambda: next(keys))  # new at every look
    with pytest.raises(RuntimeError, match="sources changed during 3 builds"):
        cli_runtime.ensure_library()
    assert len(calls) == 3 and _libs(tmp_path) == []


def test_a_build_prunes_the_least_recently_used_and_killed_builds_files(tmp_path):
    now = 2.0e9
    day = 86400.0
    names = [f"libhsvcs_runtime-{i:016x}.so" for i in range(7)]
    for i, n in enumerate(names):  # names[0] the most recently used
        (tmp_path / n).write_bytes(b"")
        os.utime(tmp_path / n, (now - i * day, now - i * day))
    keep = tmp_path / names[6]  # the oldest, about to be loaded
    old_tmp = tmp_path / (names[0] + ".ab12cd")
    young_tmp = tmp_path / (names[1] + ".ef34gh")  # a build running now
    other = tmp_path / "unrelated.so"
    for p, age in ((old_tmp, 2 * cli_runtime.STALE_TEMP_S), (young_tmp, 60.0), (other, 9 * day)):
        p.write_bytes(b"")
        os.utime(p, (now - age, now - age))
    removed = cli_runtime.prune(tmp_path, keep, now=now)
    assert sorted(p.name for p in removed) == sorted([names[4], names[5], old_tmp.name])
    assert cli_runtime.KEEP == 4
    assert _libs(tmp_path) == sorted([*names[:4], keep.name, young_tmp.name, other.name])


def test_a_library_pruned_before_it_loads_is_rebuilt_once(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(cli_runtime.CACHE_ENV, str(tmp_path))
    monkeypatch.delenv(compiled.FORCE_ENV, raising=False)
    calls: list[Path] = []
    _stub_build(monkeypatch, calls)
    path = cli_runtime.library_path()
    path.write_bytes(b"built by another process")
    loaded = object()
    loads: list[Path] = []

    def load(p):
        loads.append(Path(p))
        if len(loads) == 1:  # another process prunes it between the check and the load
            Path(p).unlink()
            return None, f"{p} is missing (no C compiler when the FMU was built?)"
        return loaded, ""

    monkeypatch.setattr(compiled, "load_runtime", load)
    assert cli_runtime.runtime_library() == (loaded, "")
    assert loads == [path, path] and len(calls) == 1 and path.read_bytes() == b"stub"
    err = capsys.readouterr().err
    assert "building the compiled thermal step once" in err and "no C compiler" not in err


def test_a_library_pruned_twice_says_so_in_the_clis_words(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(cli_runtime.CACHE_ENV, str(tmp_path))
    monkeypatch.delenv(compiled.FORCE_ENV, raising=False)
    monkeypatch.setattr(cli_runtime, "_SAID", set())
    calls: list[Path] = []
    _stub_build(monkeypatch, calls)

    def load(p):
        Path(p).unlink()
        return None, f"{p} is missing (no C compiler when the FMU was built?)"

    monkeypatch.setattr(compiled, "load_runtime", load)
    assert cli_runtime.integrator("auto") is None
    assert len(calls) == 2  # the first build, the one rebuild
    err = capsys.readouterr().err.splitlines()
    said = [e for e in err if "compiled thermal step not used" in e]
    assert len(said) == 1 and "removed twice before it loaded" in said[0]
    assert "no C compiler" not in "".join(err)


def test_a_build_finished_by_another_process_during_the_wait_is_not_repeated(tmp_path, monkeypatch):
    import contextlib

    monkeypatch.setenv(cli_runtime.CACHE_ENV, str(tmp_path))
    calls: list[Path] = []
    _stub_build(monkeypatch, calls)

    @contextlib.contextmanager
    def lock(folder):  # the other process renames its build into place while we wait
        cli_runtime.library_path().write_bytes(b"theirs")
        yield

    monkeypatch.setattr(cli_runtime, "_build_lock", lock)
    assert cli_runtime.ensure_library().read_bytes() == b"theirs" and calls == []


def test_the_cache_names_the_fmus_library():
    assert cli_runtime.library_path("k").name == Path(compiled.LIBRARY).stem + "-k.so"


def test_runtime_is_an_error_on_the_thesis_study(tmp_path, capsys):
    for value in ("python", "auto"):
        assert main(["study", "thesis", "--out", str(tmp_path), "--runtime", value]) == 2
        err = capsys.readouterr().err
        assert f"--runtime {value} is an option of 'hsvcs study heating' only" in err
