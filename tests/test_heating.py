"""Aerodynamic heating and the chordwise field (docs/model.md §13): Eckert's flux
against the constant-property flat-plate solutions and a step-by-step evaluation,
grid convergence of the cell-averaged flux, radiation equilibrium against a root
solve, and the transient field against an independent method-of-lines solution."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
import scipy.sparse

from hsvcs.model import heating
from hsvcs.model.atmosphere import THESIS_ALTITUDE_M, standard_atmosphere
from hsvcs.model.config import ConfigError, SurfaceConfig, from_mapping
from hsvcs.model.edgeflow import FACES, GasState, face_states
from hsvcs.model.heating import (
    SIGMA,
    HeatingCondition,
    PlateThermal,
    eckert_heat_flux,
    recovery_temperature,
    transition_length,
)
from tolerance import rounding

P, _, A, _ = (float(v) for v in standard_atmosphere(THESIS_ALTITUDE_M))
FIG15 = (12.0, 0.7 * P * 144.0, A)  # Mach, q_inf [Pa], a_inf [m/s] of the thesis' Fig. 15

# Incropera & DeWitt, Fundamentals of Heat and Mass Transfer, Table A.4, air at 300 K, 1 atm
NU_300, K_300, PR_300 = 15.89e-6, 26.3e-3, 0.707


@pytest.mark.parametrize(
    ("x", "turbulent", "c", "n"),
    [(0.5, False, 0.332, 0.5), (5.0, True, 0.0296, 0.8)],
)
def test_eckert_low_speed_limit_is_the_flat_plate_solution(x, turbulent, c, n):
    # M_e -> 0 and T_w = T_e: T* = T_e, and Eckert's Stanton number is Pohlhausen's
    # laminar Nu_x = 0.332 Re_x^1/2 Pr^1/3 (Incropera eq. 7.23) or Colburn's turbulent
    # Nu_x = 0.0296 Re_x^4/5 Pr^1/3 (eq. 7.36), here with the tabulated air properties.
    edge = GasState(0.03, 101325.0, 300.0)
    tw = 300.0
    h = eckert_heat_flux(edge, x, tw, turbulent) / (recovery_temperature(edge, turbulent) - tw)
    re = edge.velocity * x / NU_300
    h_ref = c * re**n * PR_300 ** (1 / 3) * K_300 / x
    assert float(h) == pytest.approx(h_ref, rel=0.02)


def test_eckert_hypersonic_flux_step_by_step():
    # The chain of docs/model.md §13 evaluated by hand for a laminar point on the
    # compression face at Mach 12, 85,000 ft (edge state of the oblique shock).
    edge = GasState(11.04734, 3815.239, 260.9009)
    x, tw = 0.02, 600.0
    t_star = 260.9009 * (1 + 0.032 * 11.04734**2 + 0.58 * (600.0 / 260.9009 - 1))
    rho_star = 3815.239 / (287.05 * t_star)
    mu_star = 1.458e-6 * t_star**1.5 / (t_star + 110.4)
    u = 11.04734 * math.sqrt(1.4 * 287.05 * 260.9009)
    st = 0.332 * (rho_star * u * x / mu_star) ** -0.5 * 0.71 ** (-2 / 3)
    taw = 260.9009 * (1 + math.sqrt(0.71) * 0.2 * 11.04734**2)
    q = rho_star * u * 1004.675 * st * (taw - tw)
    # about 40 roundings, powers up to 1.5 and taw - tw cancelling 1.1x: rounding(64)
    assert float(eckert_heat_flux(edge, x, tw, False)) == pytest.approx(q, rel=rounding(64))
    assert 1e5 < q < 1e7  # about 0.6 MW/m^2 two centimetres behind the leading edge


def _thermal(**changes) -> PlateThermal:
    return replace(PlateThermal.from_config(SurfaceConfig()), **changes)


def _reference_face_heat(th: PlateThermal, cond, wall) -> float:
    """integral over the chord of both faces' local flux [W/m] at wall temperature
    wall(x) (scipy quad, x = u^2 removes the leading-edge singularity)."""
    total = 0.0
    for f in cond.faces:
        lo, hi = (0.0, 0.5) if f.name.endswith("front") else (0.5, 1.0)
        xt = transition_length(f.edge, th.transition_reynolds)
        for a, b, turb in (
            (lo * th.chord, min(max(xt, lo * th.chord), hi * th.chord), False),
            (min(max(xt, lo * th.chord), hi * th.chord), hi * th.chord, True),
        ):
            if b > a:
                g = lambda u, t=turb, e=f.edge: (
                    2 * u * float(eckert_heat_flux(e, u * u, wall(u * u), t))
                )
                total += scipy.integrate.quad(
                    g, math.sqrt(a), math.sqrt(b), limit=200, epsabs=0, epsrel=1e-11
                )[0]
    return total


def test_uniform_wall_heat_input_is_exact_on_any_grid():
    # cell fluxes are exact integrals: at a uniform wall temperature the total heat
    # input (with the transition point inside a cell) is the exact integral
    th0 = _thermal(transition_reynolds=2e6)
    for n in (3, 7, 40):
        th = replace(th0, n_cells=n)
        cond = th.condition(*FIG15, 0.02)
        total = float(cond.convective(np.full(n, 500.0)).sum() * th.dx)
        # not rounding: quad's epsrel = 1e-11 (an estimate), with a factor 100 of margin
        assert total == pytest.approx(_reference_face_heat(th, cond, lambda x: 500.0), rel=1e-9)


def test_cell_averaged_laminar_flux_converges_with_the_grid():
    # all laminar, smooth non-uniform wall temperature: the heat input of the cell
    # averages (each at its centre temperature) converges to the exact integral at
    # order 3/2 (the first cell: integral x^-1/2 (T(x) - T_c) dx ~ dx^3/2); the flux
    # sampled at the cell centres converges at order 1/2
    wall = lambda x: 300.0 + 900.0 * (x / 3.15) * (1.2 - x / 3.15)
    err, err_point = [], []
    for n in (10, 20, 40, 80, 160):
        th = _thermal(transition_reynolds=1e12, n_cells=n)
        cond = th.condition(*FIG15, 0.0)
        xc = th.centres_eta * th.chord
        ref = _reference_face_heat(th, cond, wall)
        err.append(abs(cond.convective(wall(xc)).sum() * th.dx / ref - 1))
        point = sum(
            np.where(
                (xc < 0.5 * th.chord) == f.name.endswith("front"),
                eckert_heat_flux(f.edge, xc, wall(xc), False),
                0.0,
            )
            for f in cond.faces
        )
        err_point.append(abs(point.sum() * th.dx / ref - 1))
    assert err[-1] < 1e-4
    assert np.all(np.diff(np.log2(err)) < -1.4)  # order 3/2
    assert np.all(np.diff(np.log2(err_point)) > -0.7)  # order 1/2
    assert err_point[-1] > 20 * err[-1]


def test_radiation_equilibrium_is_the_root_of_q_conv_equals_q_rad():
    # negligible conduction: long after the start every cell sits where its convective
    # flux equals the radiation from both faces
    th = _thermal(n_cells=40, conductivity=1e-9)
    mach, q, a = FIG15
    cond = th.condition(mach, q, a, 0.03)
    steady = th.advance(th.initial_state(), 3000.0, mach, q, a, 0.03, max_substep=10.0)
    one = np.zeros(th.n_cells)
    for i in range(th.n_cells):

        def balance(t, i=i):
            one[:] = t
            return cond.convective(one)[i] - 2 * th.emissivity * SIGMA * (t**4 - cond.t_inf**4)

        root = scipy.optimize.brentq(balance, 250.0, 5000.0, xtol=1e-10)
        assert steady[i] == pytest.approx(root, rel=1e-7)
    assert steady[0] > steady[th.n_cells // 2 - 1] > steady[-1]  # leading edge hottest


def _mol_reference(th: PlateThermal, mach, q, a, alpha, t_end, m):
    """Independent method of lines on m nodes x_j = (j + 1/2) dx: second-order central
    differences with mirror nodes at the adiabatic edges; the source of node j is the
    Eckert flux at the node temperature integrated over [x_j - dx/2, x_j + dx/2]
    (x^-n integrated by hand: the leading-edge singularity is integrable, point values
    would converge at order 1/2 only); scipy Radau to rtol 1e-9."""
    dx = th.chord / m
    lo, hi = np.arange(m) * dx, (np.arange(m) + 1) * dx
    states = dict(zip(FACES, face_states(mach, q, a, alpha, th.thickness_ratio), strict=True))
    t_inf = a * a / (1.4 * 287.05)
    parts = []  # (edge state, turbulent, weight per node = (1/dx) integral x^-n over its part)
    for name, st in states.items():
        f0, f1 = (0.0, 0.5 * th.chord) if name.endswith("front") else (0.5 * th.chord, th.chord)
        xt = min(max(transition_length(st, th.transition_reynolds), f0), f1)
        for x0, x1, turb, n in ((f0, xt, False, 0.5), (xt, f1, True, 0.2)):
            a0, a1 = np.clip(lo, x0, x1), np.clip(hi, x0, x1)
            parts.append((st, turb, (a1 ** (1 - n) - a0 ** (1 - n)) / (1 - n) / dx))
    kh = th.conductivity * th.thickness
    cap = th.density * th.specific_heat * th.thickness

    def rhs(_t, T):
        Tg = np.concatenate([T[:1], T, T[-1:]])
        out = kh * (Tg[2:] - 2 * T + Tg[:-2]) / dx**2
        for st, turb, w in parts:
            out = out + eckert_heat_flux(st, 1.0, T, turb) * w  # flux at x = 1 m is A
        out -= 2 * th.emissivity * SIGMA * (T**4 - t_inf**4)
        return out / cap

    sparsity = scipy.sparse.diags([1.0, 1.0, 1.0], [-1, 0, 1], shape=(m, m))
    sol = scipy.integrate.solve_ivp(
        rhs,
        (0.0, t_end),
        np.full(m, th.initial_temperature),
        method="Radau",
        rtol=1e-9,
        atol=1e-7,
        jac_sparsity=sparsity,
    )
    return sol.y[:, -1]


def test_transient_field_against_method_of_lines():
    th = PlateThermal.from_config(SurfaceConfig())
    mach, q, a = FIG15
    alpha, t_end = 0.02, 20.0
    field = th.advance(th.initial_state(), t_end, mach, q, a, alpha)
    n = th.n_cells
    refs = {m: _mol_reference(th, mach, q, a, alpha, t_end, m) for m in (4 * n, 8 * n)}
    cells = {m: r.reshape(n, -1).mean(axis=1) for m, r in refs.items()}  # cell averages
    rise = cells[8 * n].max() - th.initial_temperature
    assert rise > 500.0
    assert np.abs(cells[4 * n] - cells[8 * n]).max() < 1e-3 * rise  # reference converged
    assert np.abs(field - cells[8 * n]).max() < 5e-3 * rise


def test_thermal_config_section_validated():
    cfg = from_mapping({"thermal": {"emissivity": 0.5, "conductivity": 10}})
    assert cfg.thermal.emissivity == 0.5 and cfg.thermal.conductivity == 10.0
    with pytest.raises(ConfigError, match=r"thermal\.emissivity = 1\.5 is outside .*\[0, 1\]"):
        from_mapping({"thermal": {"emissivity": 1.5}})
    with pytest.raises(ConfigError, match=r"thermal\.initial_wall_temperature = -3"):
        SurfaceConfig().with_overrides(initial_wall_temperature=-3.0)
    with pytest.raises(ConfigError, match=r"unknown key 'thermal\.k'"):
        from_mapping({"thermal": {"k": 1.0}})


def test_radiative_cooling_without_flow_against_closed_form():
    # q_inf = 0: no convection, a uniform field radiates from both faces,
    # C dT/dt = -2 eps sigma (T^4 - a^4), whose solution satisfies
    # F(T) - F(T_0) = -2 eps sigma t / C with F(T) = [ln((T - a)/(T + a)) - 2 atan(T/a)] / (4 a^3)
    th = _thermal(n_cells=8, initial_temperature=1200.0)
    a_inf = 300.0
    a = a_inf**2 / (1.4 * 287.05)
    t = 60.0
    T = th.advance(th.initial_state(), t, 5.0, 0.0, a_inf, 0.0, max_substep=0.05)
    F = lambda T: (math.log((T - a) / (T + a)) - 2 * math.atan(T / a)) / (4 * a**3)
    target = F(1200.0) - 2 * th.emissivity * SIGMA * t / th.heat_capacity
    exact = scipy.optimize.brentq(lambda x: F(x) - target, a + 1e-6, 1200.0, xtol=1e-12)
    # cells alike but for rounding: each of the 1200 substeps' well-conditioned (diagonally
    # dominant) tridiagonal solves rounds by about eps of T
    assert np.ptp(T) <= rounding(1200) * T.max() and exact < 1100.0
    assert T[0] == pytest.approx(exact, rel=1e-6)


@pytest.mark.parametrize("n_cells", [2, 3, 7, 400, 401])
@pytest.mark.parametrize("transition_reynolds", [1e3, 5e5, 2e6, 1e12])
def test_flat_flux_terms_are_the_faces_fluxes(n_cells, transition_reynolds):
    # condition() builds the flat (face, regime, cell) terms on the half-chord rows of
    # the faces; they are those of the faces' weights, and their flux and analytic
    # slope are the sum of the faces' own (per-regime) evaluations
    th = _thermal(n_cells=n_cells, transition_reynolds=transition_reynolds)
    wall = np.linspace(250.0, 2500.0, n_cells)
    for alpha in (-0.05, 0.0, 0.02, math.atan(th.thickness_ratio)):
        cond = th.condition(*FIG15, alpha)
        rebuilt = HeatingCondition(cond.faces, cond.t_inf)
        for a, b in zip(cond.terms, rebuilt.terms, strict=True):
            assert np.array_equal(a, b)
        per_face = sum(f.flux(wall, slope=True) for f in cond.faces)
        # the same (face, regime) terms summed in another order, each a power law of a
        # few roundings: rounding(32) of the terms' absolute sum (observed: 5 eps)
        size = rounding(32) * sum(np.abs(np.asarray(f.flux(wall, slope=True))) for f in cond.faces)
        assert np.all(np.abs(np.asarray(cond.convective(wall, slope=True)) - per_face) <= size)
        assert np.all(np.abs(cond.convective(wall) - per_face[0]) <= size[0])


def test_step_without_positive_definite_system_takes_the_banded_solve(monkeypatch):
    # the stage matrix is factored by LAPACK dptsv; a matrix that is not positive
    # definite (info > 0) goes to scipy's general banded solve, with the same result
    th = _thermal(n_cells=40)
    cond = th.condition(*FIG15, 0.02)
    field = th.advance(th.initial_state(), 5.0, *FIG15, 0.02)
    fast = th.step(field, 0.1, cond)
    monkeypatch.setattr(heating, "dptsv", lambda d, e, b, **_: (d, e, b, 1))
    assert th.step(field, 0.1, cond) == pytest.approx(fast, rel=1e-13, abs=0)


def test_step_rejects_a_field_that_is_not_finite():
    th = _thermal(n_cells=8)
    cond = th.condition(*FIG15, 0.0)
    field = th.initial_state()
    field[3] = math.nan
    with pytest.raises(ValueError, match="not finite"):
        th.step(field, 0.1, cond)
