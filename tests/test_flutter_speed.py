"""Speed of the flutter sweeps (issue 18, part 6): ``flutter_boundary(method="fast")`` (the
default: the adaptive march on the eigenvalues' exact Mach derivatives, then Newton on the
critical eigenvalue, continued in T_ref) against ``method="grid"`` (the grid march and brentq,
the method before it). "fast" proves less than "grid" (docs/analysis.md, "Methods"), so the
tests here check that it finds the same first root on every thesis point of Figs. 12-13, the
issue's design and (slow) every flutter point of ``hsvcs study heating``.

Tolerances: brentq stops within ``rtol`` (relative) of a root, the fast method within
``rtol / 100`` (a sign change of max Re(lambda) on an interval that narrow, checked here
independently); the same root, so they differ by at most 1.01 rtol.
"""

from __future__ import annotations

import warnings
from functools import cache

import numpy as np
import pytest

from hsvcs.analysis.boundary import (
    PlateFlutterSystem,
    _AffineFamily,
    _continued_root,
    _predict,
    _slopes,
    flutter_boundary,
    flutter_point,
)
from hsvcs.analysis.studies import THESIS_T_MAX_K, thesis_config
from hsvcs.analysis.vg import mac_matrix, unstable_branch, vg_mach
from hsvcs.model.config import from_mapping
from hsvcs.model.limits import RangeError
from hsvcs.model.system import ReducedModel, load_model

RTOL = 1e-4  # flutter_boundary's default
DESIGN = {"planform": {"taper": 0.5, "sweep": 0.3, "plate_thickness": 0.05}}
# the table is classical piston theory (a user's file defaults to local since issue 19)
CLASSICAL = {**DESIGN, "aerodynamics": {"theory": "classical"}}
GEOMETRIES = ("square", "taper_085", "taper_075", "taper_075_sweep_5")
# every 5th of the 31 temperatures of Figs. 12 and 13, so the continuation spans gaps
SAMPLE = np.linspace(0.0, THESIS_T_MAX_K, 31)[::5]


def _quiet(fn, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # piston-theory range, poorly resolved roots
        return fn(*a, **kw)


@cache
def _model(name: str, n_modes: int | None = None) -> ReducedModel:
    if name == "design":
        return _quiet(load_model, from_mapping(CLASSICAL))
    if name == "design_local":
        return _quiet(load_model, from_mapping(DESIGN), theory="local")
    return _quiet(load_model, thesis_config(name), n_modes=n_modes)


def _growth(model: ReducedModel, t_ref: float, machs) -> np.ndarray:
    """max Re(lambda) [1/s] from the model's own state_matrix (not the affine sum)."""
    A = PlateFlutterSystem(model, t_ref).state_matrices(np.asarray(machs, dtype=float))
    return np.linalg.eigvals(A).real.max(axis=-1)


def _same(m: ReducedModel, fast, grid) -> list[int]:
    """Assert the two methods agree; return the indices where only the kinds differ (the
    fast kind is then checked independently, as it is everywhere)."""
    differ = []
    for i, (p, q) in enumerate(zip(fast.points, grid.points, strict=True)):
        if (p.kind, p.instability) != (q.kind, q.instability):
            differ.append(i)
        if q.mach is None:
            assert p.mach is None and p.kind == q.kind
            continue
        # the adaptive march's bracket (not the grid's) holds the same root
        lo_b, hi_b = p.result.bracket
        assert lo_b < p.mach <= hi_b
        assert abs(p.mach - q.mach) <= 1.01 * RTOL * q.mach
        # the fast root brackets a sign change of max Re within rtol / 100 (independently:
        # the state_matrix path, not the affine sum it iterated on), and the root that
        # crosses there is real for a divergence, complex for a flutter
        lo, hi = p.mach * (1 - 0.01 * RTOL), p.mach  # the bracket's unstable end is reported
        A = PlateFlutterSystem(m, p.t_ref_k).state_matrices(np.array([lo, hi]))
        lam = np.linalg.eigvals(A)
        g = lam.real.max(axis=-1)
        assert g[0] <= 0.0 < g[1]
        top = lam[1, np.argmax(lam[1].real)]
        real = abs(top.imag) <= np.sqrt(np.finfo(float).eps) * np.abs(lam[1]).max()
        assert p.kind == ("divergence" if real else "flutter")
    return differ


@pytest.mark.parametrize("name", GEOMETRIES)
def test_fast_equals_grid_on_the_thesis_sweep(name):
    """Every one of the 31 temperatures of Figs. 12 and 13 (124 points over the four
    geometries): the adaptive march (its weaker guarantee, docs/analysis.md "Methods") finds
    the same first root as the grid march, with fewer eigenvalue problems."""
    m = _model(name)
    temps = np.linspace(0.0, THESIS_T_MAX_K, 31)
    fast = _quiet(flutter_boundary, m, temps)
    grid = _quiet(flutter_boundary, m, temps, method="grid")
    assert all(p.kind == "flutter" for p in grid.points)
    assert _same(m, fast, grid) == []
    for p, q in zip(fast.points, grid.points, strict=True):
        assert p.result.n_eig < q.result.n_eig
        # the adaptive march stayed stable up to its bracket, like the grid below its own
        assert p.result.grid_growth is not None and np.all(p.result.grid_growth[:-1] <= 0.0)
        assert p.result.grid_growth[-1] > 0.0


def test_slopes_are_the_eigenvalue_derivatives():
    """The march's first and second Mach derivatives of every eigenvalue (left/right
    eigenvectors, second-order perturbation theory) against central differences of the
    eigenvalues from the model's own state_matrix (another path): the difference is within
    the finite differences' own error, estimated from two step sizes (Richardson: the error
    of step h is about 4/3 |D(h) - D(h/2)|; factor 3 for the estimate) plus their rounding,
    eps |lambda| / h and eps |lambda| / h^2."""
    m = _model("taper_075_sweep_5")
    system = PlateFlutterSystem(m, 80.0)
    fam = _AffineFamily.of(m)
    base = fam.A0 + 80.0 * fam.AT
    flat = fam.Aj.reshape(fam.Aj.shape[0], -1)
    x = 30.0
    lam, d1, d2 = _slopes(fam, base, flat, x, system.p_inf, system.a_inf)

    def at(ms):
        ev = np.linalg.eigvals(system.state_matrices(np.asarray(ms)))
        # each root matched to the nearest of lam (roots at least 25 1/s apart, the steps
        # move them far less)
        return ev[:, np.argmin(np.abs(ev[:, :, None] - lam[None, None, :]), axis=1)[0]]

    eps = np.finfo(float).eps
    scale = np.abs(lam).max()

    def differences(h):
        e = at([x - h, x, x + h])
        return (e[2] - e[0]) / (2 * h), (e[2] - 2 * e[1] + e[0]) / h**2

    h = 0.05
    (a1, a2), (b1, b2) = differences(h), differences(h / 2)
    bound1 = 3 * 4 / 3 * np.abs(a1 - b1) + 100 * eps * scale / h
    bound2 = 3 * 4 / 3 * np.abs(a2 - b2) + 100 * eps * scale / (h / 2) ** 2
    assert np.all(np.abs(d1 - b1) <= bound1)
    assert np.all(np.abs(d2 - b2) <= bound2)
    assert np.abs(d1.real).max() > 10 * bound1.max()  # the slopes are resolved


@pytest.mark.slow
def test_fast_equals_grid_on_the_heating_study_rows(monkeypatch):
    """``hsvcs study heating``'s 813 flutter boundaries (computed heating row by row, continued
    from the previous row; the prescribed ramp's trajectory margin): each equals the grid
    method's root."""
    import hsvcs.analysis.boundary as boundary
    import hsvcs.analysis.heating_history as history
    from hsvcs.analysis.studies import HEATING_PLATES, heating_case, heating_scenarios

    pairs = []
    whole = boundary.flutter_boundary

    def both_point(model, t_ref, altitude_m, **kw):
        fast = whole(model, t_ref, altitude_m, **kw)[0]
        kw.pop("mach_guess", None)
        pairs.append((model, fast, whole(model, t_ref, altitude_m, method="grid", **kw)[0]))
        return fast

    def both_boundary(model, *a, **kw):
        fast = whole(model, *a, **kw)
        grid = whole(model, *a, method="grid", **kw)
        pairs.extend((model, p, q) for p, q in zip(fast.points, grid.points, strict=True))
        return fast

    monkeypatch.setattr(history, "flutter_point", both_point)
    monkeypatch.setattr(boundary, "flutter_boundary", both_boundary)
    for scenario in heating_scenarios():
        for plate in HEATING_PLATES:
            _quiet(heating_case, scenario, plate)
    assert len(pairs) > 1500
    for model, p, q in pairs:
        assert (p.kind, p.instability) == (q.kind, q.instability)
        if q.mach is not None:
            assert abs(p.mach - q.mach) <= 1.01 * RTOL * q.mach, (model.config.name, p.t_ref_k)


def test_two_threads_share_the_refinements():
    """workers = 2: each thread continues its own contiguous half of the temperatures."""
    m = _model("taper_075_sweep_5")
    fast = _quiet(flutter_boundary, m, SAMPLE, workers=2)
    assert _same(m, fast, _quiet(flutter_boundary, m, SAMPLE, method="grid")) == []
    assert [p.t_ref_k for p in fast.points] == list(SAMPLE)


def test_fast_equals_grid_on_the_users_design():
    m = _model("design")
    T = [0.0, 50.0, 100.0]
    grid = _quiet(flutter_boundary, m, T, method="grid")
    assert _same(m, _quiet(flutter_boundary, m, T), grid) == []
    # local piston theory is refined on the grid path: the same
    local = _model("design_local")
    assert local.theory == "local"
    fast, grid = (_quiet(flutter_boundary, local, T, method=k) for k in ("fast", "grid"))
    assert [p.mach for p in fast.points] == [p.mach for p in grid.points]


def test_single_mode_roots_fall_back_to_the_reference_search():
    """taper_075 with the full basis: the first root is a single-mode kHz branch (listed
    apart); the fast method hands the search above it to the reference (the same code
    path: exact), and without skipping it refines that root itself."""
    m = _model("taper_075", 0)
    fast = _quiet(flutter_point, m, 0.0)
    grid = _quiet(flutter_point, m, 0.0, method="grid")
    assert fast.instability == "coalescence" and fast.outside_theory
    assert fast.mach == grid.mach and fast.outside_theory == grid.outside_theory
    raw = _quiet(flutter_point, m, 0.0, skip_single_mode=False)
    raw_grid = _quiet(flutter_point, m, 0.0, skip_single_mode=False, method="grid")
    assert raw.instability == raw_grid.instability == "single_mode"
    assert abs(raw.mach - raw_grid.mach) <= 1.01 * RTOL * raw_grid.mach


def test_buckling_and_the_steep_drop_before_it():
    """Towards buckling the flutter Mach drops steeply (the continuation's guess misses the
    bracket and the secant start takes over); above it the plate is buckled (the generic
    search, both methods)."""
    m = _model("square")
    tb = m.buckling_t_ref
    assert tb is not None
    T = np.concatenate([np.linspace(0.0, 0.98 * tb, 6), [0.99 * tb, 1.05 * tb]])
    fast = _quiet(flutter_boundary, m, T)
    grid = _quiet(flutter_boundary, m, T, method="grid")
    # at 0.99 T_b a real root crosses (divergence, M 15.98446): max Re jumps from the
    # complex pair's -0.062 1/s to 0 within 3e-4 of Mach, so brentq, stopping within
    # rtol = 1.6e-3 of Mach, lands below the jump and reports that pair (flutter, 5.4 Hz);
    # the fast bracket, 100 x narrower, holds the jump: the divergence (checked in _same)
    assert _same(m, fast, grid) == [6]
    assert (fast.points[6].kind, grid.points[6].kind) == ("divergence", "flutter")
    assert fast.points[-1].kind == "buckled"
    assert fast.points[-2].mach < 0.5 * fast.points[0].mach


def test_a_wrong_guess_finds_the_same_root():
    """The guess only starts the iteration: one at either end of the bracket, or outside it,
    ends at the same root to rtol / 100 (the bracket is kept by the signs of max Re)."""
    m = _model("taper_085")
    system = PlateFlutterSystem(m, 80.0)
    ref = _quiet(flutter_point, m, 80.0, method="grid")
    lo, hi = ref.result.bracket
    g = _growth(m, 80.0, [lo, hi])
    fam = _AffineFamily.of(m)
    for guess in (None, lo * (1 + 1e-9), hi * (1 - 1e-9), 2 * hi):
        r = _continued_root(fam, system, (lo, hi), (g[0], g[1]), guess, RTOL, 1e-9, True)
        assert r is not None and r.kind == "flutter"
        assert abs(r.mach - ref.mach) <= 1.01 * RTOL * ref.mach


def test_continuation_is_linear_in_t_ref_at_one_altitude():
    h = 25908.0
    assert _predict([], 10.0, h) is None
    assert _predict([(0.0, h, 50.0)], 10.0, h) == 50.0
    assert _predict([(0.0, h, 50.0), (10.0, h, 48.0)], 20.0, h) == 46.0
    # a trajectory's rows (the altitude changes): the last root
    assert _predict([(0.0, h, 50.0), (10.0, 2e4, 48.0)], 20.0, 2e4) == 48.0
    assert _predict([(0.0, h, 50.0), (10.0, h, 48.0)], 20.0, 2e4) == 48.0


def test_unknown_method_is_named():
    with pytest.raises(RangeError, match="method = 'newton'.*'fast' or 'grid'"):
        flutter_boundary(_model("square"), 0.0, method="newton")


@pytest.mark.parametrize(
    ("name", "t_ref"), [("square", 0.0), ("taper_075", 120.0), ("design", 0.0)]
)
def test_unstable_branch_on_the_coarse_grid_is_the_fine_tracking_label(name, t_ref):
    """The CLI's branch label (9 Machs, 3 lead-in points, halvings where branches come close)
    equals the label of the full V-g tracking (:func:`vg_mach`, 33 Machs, 9 lead-in points)."""
    m = (
        _model(name)
        if name != "design"
        else _quiet(load_model, from_mapping(CLASSICAL), n_modes=15)
    )
    p = _quiet(flutter_point, m, t_ref)
    res = vg_mach(m, t_ref, np.linspace(min(2.0, 0.5 * p.mach), p.mach, 33))
    assert res.end_vectors is not None
    mac = mac_matrix(np.asarray(p.result.eigenvector).reshape(-1, 1), res.end_vectors)[0]
    fine = int(res.cold_modes[int(np.argmax(mac))])
    assert unstable_branch(m, t_ref, p.mach, p.result.eigenvector) == fine


def test_a_callers_guess_changes_no_answer():
    """``mach_guess`` only sets where the adaptive march aims and Newton starts: the same
    root to rtol / 100 (each within rtol / 100 of it) for a good, a low and a high guess."""
    m = _model("square")
    ref = _quiet(flutter_point, m, 100.0)
    for guess in (ref.mach, 10.0, 90.0):
        p = _quiet(flutter_point, m, 100.0, mach_guess=guess)
        lo, hi = p.result.bracket
        assert lo < ref.mach < hi
        assert abs(p.mach - ref.mach) <= 2 * 0.01 * RTOL * ref.mach
    with pytest.raises(RangeError, match="mach_guess"):
        flutter_point(m, 100.0, mach_guess=0.5)


def test_a_callers_guess_reaches_the_first_worker(monkeypatch):
    """With ``workers`` > 1 the share that holds the first condition continues the caller's
    ``mach_guess`` like one worker does: the first condition is predicted from it (a spy on
    the continuation), and its point is the same computation as with one worker (exact)."""
    import hsvcs.analysis.boundary as boundary

    m = _model("square")
    t = np.array([100.0, 150.0, 200.0])
    one = _quiet(flutter_boundary, m, t, mach_guess=10.0).points[0]
    seen: list[tuple[float, float | None]] = []
    predict = boundary._predict

    def spy(history, t_ref, altitude):
        out = predict(history, t_ref, altitude)
        seen.append((t_ref, out))
        return out

    monkeypatch.setattr(boundary, "_predict", spy)
    two = _quiet(flutter_boundary, m, t, workers=2, mach_guess=10.0).points[0]
    assert (100.0, 10.0) in seen  # the first condition starts from the caller's guess
    assert two.mach == one.mach and two.result.n_eig == one.result.n_eig
