"""Reference scenarios, the FMI cross-check tree, ``hsvcs crosscheck`` and ``hsvcs check-fmu``.

The references are checked against an independent integration (a tight
``solve_ivp`` of x' = A x + B u with the inputs held over each step) and
against their own regeneration; the FMU runs happen in subprocesses (each host
in its own interpreter), on the session's FMU built by build_fmu.py (hsvcs.build).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree.ElementTree import fromstring

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.cross_check.validate_vendor_repo import validate_repo  # noqa: E402
from fmpy.util import read_ref_opt_file  # noqa: E402

from hsvcs.analysis.manoeuvre import SIGNALS  # noqa: E402
from hsvcs.cli import main as cli_main  # noqa: E402
from hsvcs.model.system import load_model  # noqa: E402
from hsvcs.validation import crosscheck as xc  # noqa: E402
from hsvcs.validation import scenarios as sc  # noqa: E402
from tolerance import EPS, rounding  # noqa: E402

REPO = Path(__file__).resolve().parents[1]

SHIPPED = sc.package_scenarios()


@pytest.fixture(scope="module")
def fmu_with_scenarios(fmu_path, tmp_path_factory) -> Path:
    """The session's FMU with the scenarios added under extra/ (a copy)."""
    p = tmp_path_factory.mktemp("xc_fmu") / "HSVControlSurface.fmu"
    shutil.copyfile(fmu_path, p)
    assert sc.add_scenarios_to_fmu(p) == sorted(SHIPPED)
    return p


@pytest.fixture(scope="module")
def tampered_fmu(fmu_with_scenarios, tmp_path_factory) -> Path:
    """The FMU with its embedded square plate 5 % softer (Young's modulus x 0.95)."""
    import re

    p = tmp_path_factory.mktemp("xc_tampered") / "HSVControlSurface.fmu"
    with (
        zipfile.ZipFile(fmu_with_scenarios) as zi,
        zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as zo,
    ):
        members = [
            m for m in zi.namelist() if m.startswith("resources/") and m.endswith("/square.toml")
        ]
        assert len(members) == 1, members
        for item in zi.infolist():
            data = zi.read(item.filename)
            if item.filename == members[0]:
                text, n = re.subn(
                    r"(youngs_modulus\s*=\s*)([0-9.eE+-]+)",
                    lambda m: f"{m[1]}{0.95 * float(m[2])!r}",
                    data.decode(),
                )
                assert n == 1
                data = text.encode()
            zo.writestr(item, data)
    return p


# ---------------------------------------------------------------------------
# The references
# ---------------------------------------------------------------------------


def test_four_scenarios_are_shipped():
    assert {"fig15", "pitch_step", "ascent", "near_flutter"} <= set(SHIPPED)
    assert set(SHIPPED) == set(sc.SCENARIOS)


def _held_input_solve_ivp(scn: sc.Scenario, n_steps: int) -> np.ndarray:
    """Outputs at t_0..t_n by DOP853 (rtol 1e-12) over each step with the inputs of t_k held,
    sampled as a host records them (C, D of the step's condition, u of its start)."""
    model = sc.model_for(scn.parameters)
    t, U = scn.input_table()
    ix = {k: i for i, k in enumerate(SIGNALS)}
    n = model.n
    x = np.zeros(2 * n)
    rows = []
    for k in range(n_steps + 1):
        cond = [U[k, ix[s]] for s in ("mach", "q_inf", "a_inf", "delta_T")]
        A, B, C, D = model.state_space(*cond)
        u = U[k, :5]
        if k == 0:
            rows.append(np.concatenate([C @ x + D @ u, x]))
        if k == n_steps:
            break
        f = lambda _t, z, A=A, b=B @ u: A @ z + b
        sol = scipy.integrate.solve_ivp(
            f, (t[k], t[k + 1]), x, method="DOP853", rtol=1e-12, atol=1e-16
        )
        x = sol.y[:, -1]
        rows.append(np.concatenate([C @ x + D @ u, x]))
    return np.array(rows)


# numpy.longdouble has a wider mantissa than float64 on x86-64 (80-bit) and Linux arm64
# (128-bit); where it does not (macOS arm64), a recomputation is float64 throughout and its
# error estimate is 0: its own error is then taken as the shipped file's (same recursion)
LONGDOUBLE_IS_WIDER = float(np.finfo(np.longdouble).eps) < EPS


def _model_rounding(scn: sc.Scenario) -> float:
    """Relative rounding of the reduced model's matrices on this machine: its modes solve the
    symmetric-definite eigenproblem K v = lambda M v of the Ritz basis, whose eigenvectors
    (and so every modal matrix) are accurate to eps kappa, kappa = lambda_max / lambda_min
    (6.6e4 for the square plate: 1.5e-11)."""
    ritz = sc.model_for(scn.parameters).surface.ritz
    lam = scipy.linalg.eigh(ritz.K, ritz.M, eigvals_only=True)
    return EPS * float(lam.max() / lam.min())


def _shipped_vs_recomputed_tol(scn: sc.Scenario, meta: dict, k: str, own: float) -> float:
    """|shipped - recomputed| of output k: the shipped file's stated error (scenario.json's
    reference_error, max abs over the run, the one its ReadMe states) + the recomputation's
    own error ``own`` + the model matrices' rounding times the signal's peak (dominant for
    the feed-through Q[k], whose stated error is 1e-16 of the peak)."""
    return meta["reference_error"][k] + own + _model_rounding(scn) * meta["peak"][k]


@pytest.mark.parametrize(
    "name,n_steps", [("pitch_step", 60), ("near_flutter", 30), ("fig15", 8), ("ascent", 8)]
)
def test_reference_agrees_with_a_tight_solve_ivp(name, n_steps):
    scn = sc.SCENARIOS[name]
    ref = sc.reference(scn, n_steps=n_steps)
    Y = _held_input_solve_ivp(scn, n_steps)
    n = sc.model_for(scn.parameters).n
    col = {
        "tip_displacement": 0,
        "lift": n + 1,
        "pivot_moment": n + 2,
        "Q[1]": 1,
        "Q[2]": 2,
        "q_modal[1]": n + 3,
        "q_modal[2]": n + 4,
        "q_modal[3]": n + 5,
    }
    for k, j in col.items():
        y = ref.values[k]
        peak = np.abs(y).max()
        assert peak > 0, k
        np.testing.assert_allclose(y, Y[:, j], rtol=0, atol=1e-9 * peak, err_msg=f"{name} {k}")
    # and the shipped file holds the same numbers on that window, within the shipped file's
    # stated accuracy plus the recomputation's own error plus the rounding of this machine's
    # model matrices (_shipped_vs_recomputed_tol); both were computed the same way, but on
    # another machine (BLAS kernel, LAPACK, libm) the last bits of A, B, C, D differ
    names, data = sc.read_csv(SHIPPED[name].path("_ref.csv"))
    meta = SHIPPED[name].meta
    for j, k in enumerate(names[1:], 1):
        own = ref.error[k] if LONGDOUBLE_IS_WIDER else meta["reference_error"][k]
        tol = _shipped_vs_recomputed_tol(scn, meta, k, own)
        assert np.abs(data[: n_steps + 1, j] - ref.values[k]).max() <= tol, (name, k)


@pytest.mark.parametrize("name", sorted(sc.SCENARIOS))
def test_shipped_files_are_current(name):
    """The shipped inputs are the scenario's (exactly) and a float64 regeneration of the
    reference agrees with the shipped one within its stated error."""
    scn, f = sc.SCENARIOS[name], SHIPPED[name]
    names, data = sc.read_csv(f.path("_in.csv"))
    t, U = scn.input_table()
    assert names == ["time", *SIGNALS]
    assert np.array_equal(data[:, 0], t)  # exact: k h, one multiplication, repr round-trips
    # to round-off: the same arithmetic, but the atmosphere's pow and the manoeuvres' sin/cos
    # come from libm or numpy's SIMD kernels (within 4 ulp each, relative also near a zero,
    # since the argument is the same double); a value chains at most a few of them: 64 eps
    np.testing.assert_allclose(data[:, 1:], U, rtol=rounding(64), atol=0)
    ref64 = sc.reference(scn, extended=False)
    names, data = sc.read_csv(f.path("_ref.csv"))
    meta = f.meta
    for j, k in enumerate(names[1:], 1):
        # the float64 regeneration's own error is of the size stated for the shipped file:
        # the stated error is the deviation of that same float64 recursion (ReadMe)
        bound = _shipped_vs_recomputed_tol(scn, meta, k, meta["reference_error"][k])
        assert np.abs(data[:, j] - ref64.values[k]).max() <= bound, k
    assert meta["reference_error"][k] / meta["peak"][k] < 1e-9


def test_pitch_step_starts_with_the_feedthrough_only():
    """t_0: plate at rest, so tip and modal coordinates are 0 and the loads are D u_0; the
    first step's response is the plate's, ~ (1/2) q'' h^2 from rest."""
    names, data = sc.read_csv(SHIPPED["pitch_step"].path("_ref.csv"))
    row0 = dict(zip(names, data[0], strict=False))
    assert row0["tip_displacement"] == 0.0 and row0["q_modal[1]"] == 0.0
    A, B, C, D = load_model(None).state_space(12.0, sc._Q_12, sc._A_85KFT, 50.0)
    u = np.array([0.02, 0, 0, 0, 0])
    n = load_model(None).n
    # the shipped D u_0 against this machine's: the stated error plus the model's rounding
    meta = SHIPPED["pitch_step"].meta
    tol = _shipped_vs_recomputed_tol(sc.SCENARIOS["pitch_step"], meta, "lift", 0.0)
    assert abs(row0["lift"] - (D @ u)[n + 1]) <= tol
    # one step from rest: x_1 = h^2/2 B_qdd u + O(h^3): q_1 ~ Q_1 h^2 / 2
    h = sc.SCENARIOS["pitch_step"].step
    assert data[1, names.index("q_modal[1]")] == pytest.approx(row0["Q[1]"] * h * h / 2, rel=0.02)


def test_default_config_is_the_square_plate():
    """The scenarios name config 'square'; a host that sets no parameter runs config '' (the
    built-in default): the two must be the same model, bit for bit."""
    a, b = load_model(None), sc.model_for({"config": "square"})
    for x, y in zip(
        a.state_space(12.0, 2.2e5, 299.0, 80.0),
        b.state_space(12.0, 2.2e5, 299.0, 80.0),
        strict=False,
    ):
        assert np.array_equal(x, y)


# ---------------------------------------------------------------------------
# Files and validators
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(sc.SCENARIOS))
def test_files_follow_the_cross_check_rules(name, fmu_path):
    f = SHIPPED[name]
    md = read_model_description(str(fmu_path))
    variables = {v.name: v for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    opt = read_ref_opt_file(str(f.path("_ref.opt")))
    for suffix in ("_in.csv", "_ref.csv"):
        p = f.path(suffix)
        assert p.stat().st_size <= 1e6, p
        text = p.read_text()
        header, first = text.splitlines()[:2]
        names = header.split(",")
        assert all(n.startswith('"') and n.endswith('"') for n in names), header
        names = [n.strip('"') for n in names]
        assert names[0] == "time" and all(n in variables for n in names[1:])
        assert not any(line.endswith(",") for line in text.splitlines())
        data = np.loadtxt(p, delimiter=",", skiprows=1)
        assert np.all(np.diff(data[:, 0]) > 0)
        assert data[0, 0] == opt["StartTime"] and data[-1, 0] == pytest.approx(opt["StopTime"])
        # a sample at every communication point
        assert data.shape[0] == round((opt["StopTime"] - opt["StartTime"]) / opt["StepSize"]) + 1
        if suffix == "_in.csv":
            assert sorted(names[1:]) == sorted(inputs)
        else:
            assert len(names) - 1 <= 10
            assert all(variables[n].causality == "output" for n in names[1:])
            assert np.all(np.isfinite(data))


def test_add_scenarios_to_fmu(fmu_with_scenarios, tmp_path):
    with zipfile.ZipFile(fmu_with_scenarios) as z:
        names = z.namelist()
    for n in SHIPPED:
        assert f"{sc.FMU_SCENARIO_DIR}/{n}/{n}_ref.csv" in names
    # the unused copy inside the embedded package is dropped (the FMU stays small)
    assert not any(m.startswith(sc.EMBEDDED_SCENARIO_DIR + "/") for m in names)
    assert fmu_with_scenarios.stat().st_size < 4e6
    # adding again replaces (no duplicates); the FMU stays valid
    p = tmp_path / "HSVControlSurface.fmu"
    shutil.copyfile(fmu_with_scenarios, p)
    sc.add_scenarios_to_fmu(p, ["pitch_step"])
    with zipfile.ZipFile(p) as z:
        names2 = z.namelist()
    assert len(names2) == len(set(names2))
    assert not any(m.startswith(f"{sc.FMU_SCENARIO_DIR}/fig15/") for m in names2)
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(p)) == []
    assert set(sc.fmu_scenarios(p, tmp_path / "x")) == {"pitch_step"}
    with pytest.raises(ValueError, match="'nope'.*allowed"):
        sc.add_scenarios_to_fmu(p, ["nope"])


# ---------------------------------------------------------------------------
# check-fmu
# ---------------------------------------------------------------------------


def test_check_fmu_passes_the_built_fmu(fmu_with_scenarios, tmp_path, capsys):
    junit = tmp_path / "check.xml"
    assert cli_main(["check-fmu", str(fmu_with_scenarios), "--junit", str(junit)]) == 0
    out = capsys.readouterr().out
    assert f"{len(SHIPPED)} scenario(s) carried by" in out
    assert out.count("PASS") == len(SHIPPED) and "FAIL" not in out
    suite = fromstring(junit.read_text()).find("testsuite")
    assert suite.get("tests") == str(len(SHIPPED)) and suite.get("failures") == "0"


def test_check_fmu_rejects_the_tampered_fmu(tampered_fmu, tmp_path, capsys):
    junit = tmp_path / "check.xml"
    rc = cli_main(
        [
            "check-fmu",
            str(tampered_fmu),
            "--scenario",
            "pitch_step",
            "--scenario",
            "near_flutter",
            "--junit",
            str(junit),
        ]
    )
    out = capsys.readouterr().out
    assert rc == 1
    assert out.count("  FAIL ") == 2 and "FAILED: pitch_step, near_flutter" in out
    assert "leaves the band first at t = " in out
    suite = fromstring(junit.read_text()).find("testsuite")
    assert suite.get("failures") == "2"


def test_check_fmu_without_scenarios_uses_the_package(fmu_path, tmp_path, capsys):
    import zipfile

    bare = tmp_path / "HSVControlSurface.fmu"  # the FMU without its extra/ scenarios
    with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(bare, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("extra/"):
                dst.writestr(item, src.read(item))
    rc = xc.check_fmu(bare, ["pitch_step"])
    assert rc == 0
    assert "of the hsvcs package" in capsys.readouterr().out


def test_built_fmu_carries_its_scenarios(fmu_path, capsys):
    assert xc.check_fmu(fmu_path, ["pitch_step"]) == 0
    assert "carried by HSVControlSurface.fmu" in capsys.readouterr().out


def test_check_fmu_errors(fmu_path, tmp_path):
    with pytest.raises(ValueError, match=r"scenario\(s\) \['nope'\].*allowed"):
        xc.check_fmu(fmu_path, ["nope"])
    with pytest.raises(ValueError, match=r"rel_tol = 2.0 is out of range: allowed \(0, 1\)"):
        xc.check_fmu(fmu_path, rel_tol=2.0)
    with pytest.raises(FileNotFoundError, match="missing.fmu' does not exist"):
        xc.check_fmu(tmp_path / "missing.fmu")
    (tmp_path / "text.fmu").write_text("not a zip")
    with pytest.raises(FileNotFoundError, match="not an .fmu"):
        xc.check_fmu(tmp_path / "text.fmu")


def test_compare_names_the_first_time_and_signal(tmp_path):
    t = np.linspace(0, 1, 11)
    ref = tmp_path / "ref.csv"
    sc.write_csv(ref, ["time", "a", "b"], [t, np.sin(t), np.cos(t)])
    ok, msg, _ = xc.compare(ref, ref, 1e-6)
    assert ok
    out = tmp_path / "out.csv"
    b = np.cos(t)
    b[7] *= 1 + 1e-5
    a = np.sin(t)
    a[9] += 1e-3
    sc.write_csv(out, ["time", "a", "b"], [t, a, b])
    ok, msg, worst = xc.compare(out, ref, 1e-6)
    assert not ok and "t = 0.7 s in b" in msg and worst > 100


# ---------------------------------------------------------------------------
# crosscheck
# ---------------------------------------------------------------------------


def test_crosscheck_fmpy_and_libcosim(fmu_with_scenarios, tmp_path, capsys):
    pytest.importorskip("libcosimpy")
    out = tmp_path / "xc"
    rc = cli_main(
        [
            "crosscheck",
            "--out",
            str(out),
            "--fmu",
            str(fmu_with_scenarios),
            "--host",
            "FMPy",
            "--host",
            "libcosimpy",
            "--scenario",
            "near_flutter",
        ]
    )
    printed = capsys.readouterr().out
    assert rc == 0, printed
    fmu_count, result_count, problems = validate_repo(str(out))
    assert (fmu_count, result_count, problems) == (1, 2, [])
    tool, ver = xc.exporting_tool(fmu_with_scenarios)
    m = "HSVControlSurface_near_flutter"
    d = out / "fmus" / "2.0" / "cs" / "linux64" / tool / ver / m
    assert {p.name for p in d.iterdir()} == {
        f"{m}.fmu",
        f"{m}_in.csv",
        f"{m}_ref.csv",
        f"{m}_ref.opt",
        "ReadMe.txt",
    }
    results = sorted((out / "results" / "2.0" / "cs" / "linux64").glob(f"*/*/{tool}/{ver}/{m}"))
    assert [r.parts[-5] for r in results] == ["FMPy", "libcosimpy"]
    for r in results:
        assert (r / "passed").is_file() and (r / "passed").stat().st_size == 0
        # both hosts record y(t_{k+1}) = C x_{k+1} + D u(t_k): the tight check holds too
        ok, msg, _ = xc.compare(r / f"{m}_out.csv", d / f"{m}_ref.csv", sc.REL_TOL)
        assert ok, (r.parts[-5], msg)
    md = (out / "crosscheck_matrix.md").read_text()
    assert "| FMPy | HSVControlSurface | near_flutter | pass |" in md
    assert "| libcosimpy | HSVControlSurface | near_flutter | pass |" in md
    suite = fromstring((out / "crosscheck_junit.xml").read_text()).find("testsuite")
    assert suite.get("tests") == "2" and suite.get("failures") == "0"


def test_build_fmus_builds_with_hsvcs_build_and_adds_the_scenarios(tmp_path):
    paths = xc.build_fmus(xc.FMUS[:1], tmp_path)
    fmu = paths["HSVControlSurface"]
    assert fmu == tmp_path / "HSVControlSurface.fmu"
    assert set(sc.fmu_scenarios(fmu, tmp_path / "x")) == set(SHIPPED)
    assert xc.exporting_tool(fmu)[0] == "PythonFMU"


def test_crosscheck_fails_on_a_failing_host_and_too_few_hosts(fmu_with_scenarios, tmp_path):
    broken = xc.HostSpec(
        "broken", lambda: ("1.0", None), (sys.executable, "-c", "raise SystemExit('no luck')")
    )
    absent = xc.HostSpec("absent", lambda: (None, "not installed"), ("true",))
    runs, problems = xc.crosscheck(
        tmp_path / "xc",
        fmus={"HSVControlSurface": fmu_with_scenarios},
        hosts=[broken, absent],
        scenarios=["pitch_step"],
        log=lambda s: None,
    )
    st = {r.host: (r.status, r.message) for r in runs}
    assert st["broken"][0] == "fail" and "no luck" in st["broken"][1]
    assert st["absent"] == ("skipped", "not installed")
    assert problems == ["HSVControlSurface ran in 1 importing host(s), fewer than 2"]
    res = next((tmp_path / "xc" / "results").rglob("HSVControlSurface_pitch_step"))
    assert (res / "failed").is_file() and not (res / "passed").exists()
    md = xc.matrix_markdown(runs, problems)
    assert "| broken | HSVControlSurface | pitch_step | fail (host failed" in md
    assert "fewer than 2" in md


@pytest.fixture(scope="module")
def native_fmu(tmp_path_factory) -> Path:
    """The native twin, built by build_fmu.py --native in a fresh process."""
    d = tmp_path_factory.mktemp("native_xc")
    r = subprocess.run(
        [sys.executable, str(REPO / "build_fmu.py"), "--native", "--dest", str(d)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return d / "HSVControlSurfaceNative.fmu"


def test_crosscheck_native_in_the_c_driver(native_fmu, tmp_path, capsys):
    """The native FMU in hsvcs-cdriver (a C host run with an empty environment, so no
    Python) and fmpy: both pass, and fmpy's validators accept the tree."""
    out = tmp_path / "xc"
    rc = cli_main(
        [
            "crosscheck",
            "--out",
            str(out),
            "--fmu",
            str(native_fmu),
            "--host",
            "hsvcs-cdriver",
            "--host",
            "FMPy",
            "--scenario",
            "pitch_step",
        ]
    )
    printed = capsys.readouterr().out
    assert rc == 0, printed
    assert validate_repo(str(out)) == (1, 2, [])
    assert "pass    hsvcs-cdriver" in printed


def test_crosscheck_runs_the_aerodynamic_scenario_on_the_native_fmu(native_fmu, tmp_path, capsys):
    """The aerodynamic-heating scenario on the native FMU (both heating modes since issue
    21; it was skipped with check-fmu's reason before): run and passed, its test FMU in the
    tree."""
    out = tmp_path / "xc"
    rc = cli_main(
        ["crosscheck", "--out", str(out), "--fmu", str(native_fmu), "--host", "FMPy"]
        + ["--scenario", "aero_heating", "--scenario", "pitch_step", "--min-hosts", "1"]
    )
    printed = capsys.readouterr().out
    assert rc == 0, printed
    assert "does not implement" not in printed
    assert "2 passed, 0 failed, 0 skipped" in printed
    assert list(out.glob("fmus/**/*_aero_heating"))


def test_check_fmu_takes_a_relative_path(fmu_with_scenarios, monkeypatch, capsys):
    """As CI calls it: a path relative to the working folder (the host runs elsewhere)."""
    monkeypatch.chdir(fmu_with_scenarios.parent)
    assert cli_main(["check-fmu", fmu_with_scenarios.name, "--scenario", "pitch_step"]) == 0
    assert "PASS pitch_step" in capsys.readouterr().out
