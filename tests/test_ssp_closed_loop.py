"""The closed-loop vehicle example (examples/ssp, ``--loop closed``; docs/vehicle_loop.md):
RigidVehicle + SurfaceActuator + the control surface, run by libcosim.

The FMUs run in subprocesses (build_ssp.py, run_ssp.py): they embed Python and must not
share this test process' interpreter state. The reference of the stability checks is
an independent linear model of the loop, written here from the equations of
docs/vehicle_loop.md with the data read from the built FMUs' modelDescription start
values, and the surface's quasi-steady derivatives (hsvcs.analysis.statespace)."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("libcosimpy")
STEP, STOP = 1e-3, 1.8  # s
T_STEP = 0.2  # s, the command's step (vehicle.t_step)
SMALL_STEP = math.radians(0.1)  # rad: the servo's reference stays below its rate limit
#: the runs: rigid and heated, then heated again (reproducibility)
CASES = ("rigid,heated", "heated")
SMALL = ("--set", f"vehicle.theta_step={SMALL_STEP!r}", "--set", f"vehicle.t_step={T_STEP!r}")
EX = Path(__file__).resolve().parents[1] / "examples" / "ssp"


def _build(out: Path, *args: str) -> Path:
    r = subprocess.run(
        [sys.executable, str(EX / "build_ssp.py"), "--loop", "closed", "--out", str(out), *args],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return out / "loop.ssp"


def _run(ssp: Path, out: Path, cases: str, *args: str, stop: float = STOP) -> dict:
    r = subprocess.run(
        [
            sys.executable,
            str(EX / "run_ssp.py"),
            "--ssp",
            str(ssp),
            "--stop",
            str(stop),
            "--step",
            str(STEP),
            "--out",
            str(out),
            "--cases",
            cases,
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    res = {}
    for case in cases.split(","):
        with (out / f"loop_{case}.csv").open() as fh:
            rows = list(csv.reader(fh))
        res[case] = {k: np.array([float(x[i]) for x in rows[1:]]) for i, k in enumerate(rows[0])}
    return res


@pytest.fixture(scope="module")
def python_loop(tmp_path_factory):
    out = tmp_path_factory.mktemp("loop_py")
    ssp = _build(out)
    runs = [_run(ssp, out / f"run{k}", cases, *SMALL) for k, cases in enumerate(CASES)]
    return out, ssp, runs


def _starts(fmu: Path) -> dict[str, float]:
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    return {v.name: float(v.start) for v in md.modelVariables if v.start is not None}


def loop_matrix(veh: dict, act: dict, model, t: float, t_ref: float):
    """x' = A x + b theta_cmd of the loop, x = [theta, q, gamma, delta, delta_dot], at the
    ascent's condition at t, the rate limit inactive (delta_ref = delta_cmd), the surface
    quasi-steady: its loads G u (G = D - C A^-1 B) with u = [alpha, alpha_dot, -, h_dot, -]
    (the acceleration columns are left out: the loop's equations stay explicit)."""
    from hsvcs.analysis.manoeuvre import ascent
    from hsvcs.analysis.statespace import linearize

    s = {k: float(v) for k, v in ascent().inputs(t).items()}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # piston theory's validity notes
        ss = linearize(model, s["mach"], s["q_inf"], s["a_inf"], t_ref)
    G = ss.D - ss.C @ np.linalg.solve(ss.A, ss.B)
    e = np.eye(5)
    V, qs = s["mach"] * s["a_inf"], s["q_inf"] * veh["ref_area"]
    l_arm, n, c = veh["pivot_arm"], veh["n_surfaces"], veh["ref_chord"]
    # surface inputs: alpha = theta + delta, alpha_dot = q + delta_dot, h_dot = -V gamma + l q
    U = np.zeros((5, 5))
    U[0], U[1], U[3] = e[0] + e[3], e[1] + e[4], l_arm * e[1] - V * e[2]
    lift, moment = G[-2] @ U, G[-1] @ U
    alpha_v = e[0] - e[2]
    A = np.zeros((5, 5))
    A[0], A[3] = e[1], e[4]
    pitch = qs * c * (veh["Cm_alpha"] * alpha_v + veh["Cm_q"] * c / (2 * V) * e[1])
    A[1] = (pitch + n * (moment - l_arm * lift)) / veh["pitch_inertia"]
    A[2] = (qs * veh["CL_alpha"] * alpha_v + n * lift) / (veh["mass"] * V)
    w = 2 * math.pi * act["frequency"]
    K, C = act["inertia"] * w * w, 2 * act["damping_ratio"] * w * act["inertia"]
    cmd = veh["k_theta"] * e[0] + veh["k_q"] * e[1]
    A[4] = (K * (cmd - e[3]) - C * e[4] + moment) / act["inertia"]
    b = np.zeros(5)
    b[4] = -K * veh["k_theta"] / act["inertia"]
    return A, b


@pytest.fixture(scope="module")
def data(python_loop):
    out, _, _ = python_loop
    return _starts(out / "RigidVehicle.fmu"), _starts(out / "SurfaceActuator.fmu")


def test_package_layout(python_loop):
    _, ssp, _ = python_loop
    with zipfile.ZipFile(ssp) as z:
        assert {
            "SystemStructure.ssd",
            "resources/RigidVehicle.fmu",
            "resources/SurfaceActuator.fmu",
            "resources/HSVControlSurface.fmu",
        } <= set(z.namelist())


def test_connections_close_the_loop(python_loop):
    """Each input is the connected output of the communication point before (libcosim's
    fixed-step Jacobi-like exchange; the first step sees the initial outputs)."""
    from hsvcs.analysis.manoeuvre import SIGNALS

    d = python_loop[2][0]["heated"]
    pairs = [(f"vehicle.{s}", f"surface.{s}") for s in SIGNALS] + [
        ("surface.lift", "vehicle.lift"),
        ("surface.pivot_moment", "vehicle.pivot_moment"),
        ("surface.pivot_moment", "actuator.hinge_moment"),
        ("vehicle.delta_cmd", "actuator.delta_cmd"),
        ("actuator.delta", "vehicle.delta"),
        ("actuator.delta_dot", "vehicle.delta_dot"),
        ("actuator.delta_ddot", "vehicle.delta_ddot"),
    ]
    for src, dst in pairs:
        np.testing.assert_array_equal(d[dst][1:], d[src][:-1], err_msg=f"{src} -> {dst}")
    # and the surface's loads do reach the vehicle: nonzero after the command step
    assert np.abs(d["vehicle.lift"]).max() > 0 and np.abs(d["actuator.hinge_moment"]).max() > 0


def test_linearized_loop_is_stable_at_the_start_of_the_ascent(data, python_loop):
    """Eigenvalues of the independent linear loop (rigid and flexible cold/heated surface,
    quasi-steady) in the left half plane at both ends of the tested window (0 and 1.8 s,
    T_ref < 14 K). Not a claim about the heated ascent later on: the quasi-steady surface
    has no elastic modes, and the heated loop goes unstable after about 11 s (the slow test
    at the end)."""
    from hsvcs.analysis.manoeuvre import ascent
    from hsvcs.model.system import load_model

    veh, act = data
    models = {"flexible": load_model(), "rigid": load_model(EX / "square_rigid.toml")}
    for name, model in models.items():
        for t in (0.0, STOP):
            t_ref = float(ascent().inputs(t)["delta_T"]) if name == "flexible" else 0.0
            A, _ = loop_matrix(veh, act, model, t, t_ref)
            assert np.linalg.eigvals(A).real.max() < 0, (name, t)


def test_closed_loop_follows_the_linear_loop(data, python_loop):
    """Stability criterion: the co-simulated pitch response to a small step command is the
    stable linear loop's (above), to the bound of the co-simulation's communication delays:
    the loop holds each exchanged signal one step (command -> actuator -> vehicle -> surface
    -> vehicle: at most 4 steps) and samples the command step once, so the co-simulated
    response is the linear one shifted by at most 5 h, |d theta| <= 5 h max |q|. The pitch
    error then decays: over the last 0.5 s below a quarter of the step."""
    from scipy.linalg import expm

    from hsvcs.model.system import load_model

    veh, act = data
    d = python_loop[2][0]["rigid"]
    model = load_model(EX / "square_rigid.toml")
    t = d["time"]
    x, theta = np.zeros(5), np.empty(t.size)
    for k in range(t.size):  # the linear loop, its matrix updated every 50 steps
        if k % 50 == 0:
            A, b = loop_matrix(veh, act, model, (k + 25) * STEP, 0.0)
            Ad = expm(np.block([[A, b[:, None]], [np.zeros((1, 6))]]) * STEP)
        u = SMALL_STEP if k * STEP >= T_STEP else 0.0
        x = Ad[:5, :5] @ x + Ad[:5, 5] * u
        theta[k] = x[0]
    got = d["vehicle.theta"]
    bound = 5 * STEP * np.abs(d["vehicle.pitch_rate"]).max()
    assert np.abs(got - theta).max() <= bound
    err = got - d["vehicle.theta_cmd"]
    assert np.abs(err[t > T_STEP]).max() <= 1.3 * SMALL_STEP  # bounded
    assert np.abs(err[t > t[-1] - 0.5]).max() < 0.25 * SMALL_STEP  # and decaying


def test_closed_loop_is_reproducible(python_loop):
    a, b = python_loop[2][0]["heated"], python_loop[2][1]["heated"]
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_native_surface_equals_the_python_surface(python_loop, tmp_path):
    """The same loop with HSVControlSurfaceNative (prescribed heating) equals the pythonfmu
    surface's to 1e-9 of each signal's peak (docs/native_fmu.md: the two step the same
    equations; the loop feeds their differences back, so the whole history is compared)."""
    ssp = _build(tmp_path, "--surface", "native")
    with zipfile.ZipFile(ssp) as z:
        assert "resources/HSVControlSurfaceNative.fmu" in z.namelist()
    nat = _run(ssp, tmp_path, "heated", *SMALL)["heated"]
    py = python_loop[2][0]["heated"]
    for k in py:
        peak = np.abs(py[k]).max()
        assert np.abs(nat[k] - py[k]).max() <= 1e-9 * peak, k


def test_native_surface_rejects_aerodynamic_heating_clearly(tmp_path):
    from hsvcs.native.spec import HEATING_NATIVE

    if "aerodynamic" in HEATING_NATIVE:
        pytest.skip("the native FMU has aerodynamic heating now")
    r = subprocess.run(
        [
            sys.executable,
            str(EX / "build_ssp.py"),
            "--out",
            str(tmp_path),
            "--surface",
            "native",
            "--heating",
            "aerodynamic",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert "--surface native --heating aerodynamic" in r.stderr
    assert "--surface python" in r.stderr
    assert not list(tmp_path.iterdir())  # nothing built


@pytest.mark.slow
def test_heated_surface_and_servo_flutter_late_in_the_ascent(data, python_loop):
    """Over the 20 s ascent (docs/vehicle_loop.md): the independent linear model of the
    servo on the flexible surface (surface state space + actuator, hinge moment fed back;
    vehicle held) is unstable at the end of the heated ascent and stable cold, and the
    co-simulation agrees: the oscillation grows heated and decays cold over 18..20 s, at
    the linear model's frequency (within the window's frequency resolution)."""
    from hsvcs.analysis.manoeuvre import ascent
    from hsvcs.analysis.statespace import linearize
    from hsvcs.model.system import load_model

    _, act = data
    out, ssp, _ = python_loop
    res = _run(ssp, out / "full", "cold,heated", stop=20.0)
    model, J = load_model(), act["inertia"]
    w = 2 * math.pi * act["frequency"]
    K, C = J * w * w, 2 * act["damping_ratio"] * w * J
    s = {k: float(v) for k, v in ascent().inputs(19.0).items()}
    for case, t_ref in (("cold", 0.0), ("heated", s["delta_T"])):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ss = linearize(model, s["mach"], s["q_inf"], s["a_inf"], t_ref)
        n = ss.A.shape[0]
        cm, dm = ss.C[-1], ss.D[-1]  # pivot_moment = cm x + dm u, u = [d, d', d'', 0, 0]
        row = np.concatenate([cm, [dm[0] - K, dm[1] - C]]) / (J - dm[2])  # delta''
        Z = np.zeros((n + 2, n + 2))
        Z[:n, :n], Z[:n, n], Z[:n, n + 1] = ss.A, ss.B[:, 0], ss.B[:, 1]
        Z[:n] += np.outer(ss.B[:, 2], row)
        Z[n, n + 1], Z[n + 1] = 1.0, row
        ev = np.linalg.eigvals(Z)
        lam = ev[np.argmax(ev.real)]
        d = res[case]
        t, tip = d["time"], d["surface.tip_displacement"]
        win = [(t >= a) & (t < a + 1.0) for a in (18.0, 19.0)]
        amp = [np.ptp(tip[m] - np.polyval(np.polyfit(t[m], tip[m], 1), t[m])) for m in win]
        grows = amp[1] > amp[0]
        assert (lam.real > 0) == (case == "heated"), (case, lam)  # the claim itself
        assert grows == (lam.real > 0), (case, lam, amp)
        if case == "heated":
            m = t >= 18.0
            y = tip[m] - np.polyval(np.polyfit(t[m], tip[m], 1), t[m])
            crossings = np.count_nonzero(np.diff(np.sign(y)) != 0)
            f = crossings / 2 / (t[m][-1] - t[m][0])
            assert abs(f - abs(lam.imag) / (2 * math.pi)) <= 1.0 / (t[m][-1] - t[m][0]), f
