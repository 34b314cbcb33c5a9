"""The ``hsvcs`` command.  SI everywhere; temperatures are T_ref differences in K.

Every number on the command line is checked where it enters, with the rules of
:mod:`hsvcs.model.limits`; a mistake is one line on stderr naming the option (or key,
or column and line), the value and the allowed range, and the exit status is 2.
Piston-theory validity is summed into one warning line per command.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Sequence

import numpy as np

from ..model.aero import summed_piston_warnings, warn_validity
from ..model.config import load_config
from ..model.limits import (
    A_INF,
    ALTITUDE,
    COUNT,
    MACH_INPUT,
    Q_INF,
    InputError,
)
from ..model.units import K_TO_DEGF, degf_to_k
from .common import (
    BRANCHES,
    MACH_HELP,
    N_POINTS,
    T_MAX,
    Parser,
    add_altitude,
    add_config,
    add_mach_max,
    add_n_modes,
    add_t_ref,
    add_t_refs,
    aero_text,
    altitude_of,
    cli_model,
    damping_line,
    fmt,
    load_cli_config,
    mach_max_of,
    smallest_margin,
)
from .convergence import convergence_mark, outside_theory_text, warn_unconverged

# -- commands ------------------------------------------------------------------------------


def cmd_modes(args: argparse.Namespace) -> int:
    """Natural frequencies of the (heated) plate in vacuum, mass, area, buckling T_ref."""
    from ..model.surface import build_surface

    cfg = load_cli_config(args)
    s = build_surface(cfg)
    f = s.frequencies_hz(args.t_ref)
    n = args.count
    tb = s.buckling_t_ref
    out = {
        "frequencies_hz": [float(v) for v in f[:n]],
        "mass_kg": s.mass_kg,
        "area_m2": s.area_m2,
        "buckling_t_ref_k": tb,
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(
        f"{cfg.name}: taper {cfg.planform.taper:g}, sweep {np.degrees(cfg.planform.sweep):g} deg "
        f"(chord fraction {cfg.planform.sweep_reference:g}), "
        f"{cfg.discretization.terms**2} Ritz terms"
    )
    print(
        f"mass {s.mass_kg:.2f} kg, area {s.area_m2:.4f} m^2, T_ref = {args.t_ref:g} K "
        f"({cfg.heating.profile} profile, amplitude {cfg.heating.amplitude:g})"
    )
    print(
        "buckling T_ref: "
        + ("none (profile cannot buckle the plate)" if tb is None else f"{tb:.2f} K")
    )
    for k, v in enumerate(f[:n], 1):
        flag = "  (unstable: buckled)" if v < 0 else ""
        print(f"  mode {k:2d}: {v:10.3f} Hz{flag}")
    return 0


def cmd_flutter(args: argparse.Namespace) -> int:
    """Flutter / divergence / buckling Mach at constant altitude for each T_ref (with
    --mach: the flutter dynamic pressure at that Mach and the altitude it corresponds to)."""
    from ..analysis.boundary import MACH_MIN, flutter_boundary
    from ..analysis.vg import unstable_branch

    if getattr(args, "mach", None) is not None:
        return _flutter_at_mach(args)
    model = cli_model(args)
    alt = altitude_of(args)
    mach_max = mach_max_of(args)
    fb = flutter_boundary(model, args.t_ref or [0.0], alt, mach_max=mach_max, convergence=True)
    warn_unconverged(fb.points, model.config)
    branches: list[int | None] = []
    for p in fb.points:  # the tracked branch (cold mode, 1-based) that goes unstable
        v = p.result.eigenvector
        b = None
        if p.mach is not None and v is not None:
            b = unstable_branch(model, p.t_ref_k, p.mach, v, alt, MACH_MIN) + 1
        branches.append(b)
    if args.json:
        out = [{**p.as_dict(), "branch": b} for p, b in zip(fb.points, branches, strict=True)]
        print(json.dumps({"results": out}))
        return 0
    cfg = model.config
    print(damping_line(cfg))
    print(
        f"{cfg.name}: altitude {alt:.0f} m, n_modes {model.n}, Mach {MACH_MIN:g}-{mach_max:g}, "
        f"{cfg.heating.profile} profile (amplitude {cfg.heating.amplitude:g}), " + aero_text(model)
    )
    print(
        f"{'T_ref [K]':>10s} {'[degF]':>8s}  {'kind':10s} {'Mach':>9s} {'freq [Hz]':>10s}  "
        "branch  modes"
    )
    for p, b in zip(fb.points, branches, strict=True):
        modes = ",".join(str(k + 1) for k in p.dominant_modes) + (
            "" if p.well_resolved else "  (poorly resolved!)"
        )
        modes += "  (outside piston theory's range)" if p.piston_theory_issues else ""
        modes += convergence_mark(p) + outside_theory_text(p)
        print(
            f"{p.t_ref_k:10.3f} {K_TO_DEGF * p.t_ref_k:8.2f}  {p.kind:10s} "
            f"{fmt(p.mach):>9s} {fmt(p.frequency_hz, '.3f'):>10s}  "
            f"{'-' if b is None else b:>6}  {modes}"
        )
    return 0


def _flutter_at_mach(args: argparse.Namespace) -> int:
    """``hsvcs flutter CONFIG --mach M``: flutter q_inf [Pa] and its altitude [m]."""
    from ..analysis.envelope import flutter_at_mach

    for opt, v in (("--altitude", args.altitude), ("--mach-max", args.mach_max)):
        if v is not None:
            raise InputError(
                f"{opt} does not go with --mach (the search runs over the dynamic pressure, "
                "each at its own altitude)"
            )
    model = cli_model(args)
    with summed_piston_warnings(1):
        warn_validity(args.mach, model.config.airfoil.thickness_ratio, model.alpha, model.theory)
    res = [flutter_at_mach(model, args.mach, t) for t in args.t_ref or [0.0]]
    if args.json:
        print(json.dumps({"results": [r.as_dict() for r in res]}))
        return 0
    print(
        f"{model.config.name}: Mach {args.mach:g}, n_modes {model.n}; dynamic pressure of the "
        "first coalescence flutter or divergence (single-mode aerodynamic-damping roots listed "
        "apart), each q at the altitude of the standard atmosphere where gamma p M^2 / 2 = q"
    )
    print(f"{'T_ref [K]':>10s}  {'kind':15s} {'q_inf [Pa]':>12s} {'freq [Hz]':>10s}  altitude")
    for r in res:
        print(
            f"{r.t_ref_k:10.3f}  {r.kind:15s} {fmt(r.q_flutter_pa, '.6g'):>12s} "
            f"{fmt(r.frequency_hz, '.3f'):>10s}  {r.where}"
        )
        if r.kind == "stable":
            print(f"{'':12s}(stable for q_inf in [{r.q_min_pa:.4g}, {r.q_max_pa:.4g}] Pa)")
        if r.outside_theory:  # as flutter lists them (outside_theory_text), by q_inf
            w = r.negative_weight_mach
            print(
                f"{'':6s}listed apart, outside piston theory's range (single-mode "
                "aerodynamic-damping instabilities"
                + (
                    ""
                    if w is None
                    else f"; the piston-theory weight is negative behind "
                    f"mid-chord above Mach {w:.4g}"
                )
                + "):"
            )
            for x in r.outside_theory:
                print(
                    f"{'':8s}q_inf {x.mach:.6g} Pa at {x.frequency_hz:.4g} Hz, "
                    f"mode {x.classification.mode + 1}"
                )
    return 0


def cmd_vg(args: argparse.Namespace) -> int:
    """Every aeroelastic branch tracked over Mach (at an altitude) or over the dynamic
    pressure (at a Mach): per-branch CSV, JSON, V-g and V-f plots."""
    from pathlib import Path

    from ..analysis.boundary import MACH_MIN
    from ..analysis.plots import plot_vg
    from ..analysis.vg import G_LINE, vg_mach, vg_q, write_vg

    model = cli_model(args)
    name = model.config.name
    if args.q_range is not None:
        if args.mach is None:
            raise InputError("--q-range needs --mach (the Mach the dynamic pressure varies at)")
        for opt, v in (("--altitude", args.altitude), ("--mach-max", args.mach_max)):
            if v is not None:
                raise InputError(f"{opt} does not go with --q-range")
        q0, q1 = args.q_range
        if not q1 > q0:
            raise InputError(f"--q-range: QMAX = {q1:g} Pa must exceed QMIN = {q0:g} Pa")
        with summed_piston_warnings(1):
            tau = model.config.airfoil.thickness_ratio
            warn_validity(args.mach, tau, model.alpha, model.theory)
        res = vg_q(model, args.t_ref, args.mach, np.linspace(q0, q1, args.n_points))
        stem = f"vg_{name}_{args.t_ref:g}K_M{args.mach:g}"
        where = f"Mach {args.mach:g}, q_inf {q0:g}-{q1:g} Pa (each q at its ISA altitude)"
        unit = " Pa"
    else:
        if args.mach is not None:
            raise InputError("--mach goes with --q-range (a Mach sweep runs to --mach-max)")
        alt = altitude_of(args)
        mach_max = mach_max_of(args)
        if not mach_max > MACH_MIN:
            raise InputError(f"--mach-max = {mach_max:g} must exceed {MACH_MIN:g}")
        res = vg_mach(model, args.t_ref, np.linspace(MACH_MIN, mach_max, args.n_points), alt)
        stem = f"vg_{name}_{args.t_ref:g}K"
        where = f"altitude {alt:.0f} m, Mach {MACH_MIN:g}-{mach_max:g}"
        unit = ""
    out = Path(args.out)
    files = write_vg(res, out, stem)
    title = f"{name}: T_ref = {args.t_ref:g} K, {where}; {model.n} branches by cold mode"
    files.append(plot_vg(res, out / f"{stem}.png", title=title, g_line=G_LINE))
    first = res.first_crossing
    print(f"{name}: T_ref = {args.t_ref:g} K, {where}, {model.n} branches")
    for c in res.crossings:
        print(
            f"  branch of cold mode {c.cold_mode + 1:2d} crosses g = 0 at "
            f"{res.parameter} {c.value:.6g}{unit}, {c.frequency_hz:.4g} Hz"
        )
    if first is None:
        print("  no branch crosses g = 0 in the range")
    if res.unstable_at_start:
        print(
            "  unstable at the first point: cold modes "
            + ", ".join(str(k + 1) for k in res.unstable_at_start)
        )
    if res.ambiguous.any():
        print(f"  {int(res.ambiguous.sum())} steps stayed ambiguous at the finest step")
    print(f"wrote {len(files)} files to {out}")
    return 0


def cmd_envelope(args: argparse.Namespace) -> int:
    """Flutter boundary in Mach-altitude and Mach-q for each T_ref, with a trajectory's
    margin (CSV + PNG)."""
    from ..analysis.envelope import envelope_with_trajectory, write_envelope
    from ..analysis.trajectory import read_trajectory

    h0, h1 = args.altitude_range
    if not h1 > h0:
        raise InputError(f"--altitude-range: the top {h1:g} m must be above the bottom {h0:g} m")
    model = cli_model(args)
    traj = None if args.trajectory is None else read_trajectory(args.trajectory)
    t_refs = args.t_ref or [0.0]
    with summed_piston_warnings(len(t_refs) * args.n_altitudes):
        env, margin = envelope_with_trajectory(
            model, t_refs, np.linspace(h0, h1, args.n_altitudes), traj, mach_max_of(args)
        )
    files = write_envelope(env, args.out, margin, model.config.discretization.gamma)
    print(
        f"{model.config.name}: flutter boundary at {len(t_refs)} temperatures x "
        f"{args.n_altitudes} altitudes ({h0:g}-{h1:g} m), Mach search to {env.mach_max:g}"
    )
    if margin is not None:
        print(f"  trajectory: {margin.time_s.size} points, {smallest_margin(margin)}")
    print(f"wrote {', '.join(str(f) for f in files)}")
    return 0


def cmd_critical(args: argparse.Namespace) -> int:
    """Critical T_ref at which the plate goes unstable at a given Mach and altitude."""
    from ..analysis.boundary import critical_t_ref

    model = cli_model(args)
    with summed_piston_warnings(len(args.mach)):
        res = [
            critical_t_ref(model, m, altitude_of(args), t_max=args.t_max, convergence=True)
            for m in args.mach
        ]
    warn_unconverged(res, model.config, "critical T_ref")
    if args.json:
        print(json.dumps({"results": [r.as_dict() for r in res]}))
        return 0
    print(f"{model.config.name}: altitude {altitude_of(args):.0f} m, n_modes {model.n}")
    print(damping_line(model.config))
    for r in res:
        t = "-" if r.t_ref_k is None else f"{r.t_ref_k:.3f} K ({K_TO_DEGF * r.t_ref_k:.2f} degF)"
        print(
            f"  Mach {r.mach:8.3f}: {r.kind:13s} T_ref {t}, {fmt(r.frequency_hz, '.3f')} Hz"
            + convergence_mark(r)
        )
    return 0


def cmd_margin(args: argparse.Namespace) -> int:
    """Flutter margin M_flutter(T_ref)/M - 1 along a trajectory CSV."""
    from ..analysis.trajectory import margin_csv

    model = cli_model(args)
    res = margin_csv(model, args.trajectory, args.out, mach_max=mach_max_of(args), convergence=True)
    print(damping_line(model.config))
    print(
        f"wrote {args.out}: {res.time_s.size} points, {smallest_margin(res)}"
        + convergence_mark(res)
    )
    if res.convergence is not None:
        warn_unconverged([res], model.config, "flutter Mach along the trajectory")
    bad = np.flatnonzero(res.margin < 0)
    print(
        f"unstable from t = {res.time_s[bad[0]]:g} s" if bad.size else "stable along the trajectory"
    )
    return 0


def cmd_loci(args: argparse.Namespace) -> int:
    """Eigenvalue loci (Re and frequency of every root vs Mach) as CSV and PNG."""
    from pathlib import Path

    from ..analysis.boundary import flutter_point, plate_loci
    from ..analysis.plots import plot_loci

    mach_max = mach_max_of(args)
    if not args.mach_min < mach_max:
        raise InputError(f"--mach-min = {args.mach_min:g} must be below --mach-max = {mach_max:g}")
    model = cli_model(args)
    alt = altitude_of(args)
    machs = np.linspace(args.mach_min, mach_max, args.n_mach)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t_refs = args.t_ref or [0.0]
    with summed_piston_warnings(len(t_refs)):  # one flutter point per temperature
        for dt in t_refs:
            lc = plate_loci(model, dt, machs, alt, n_branches=args.branches)
            nb = lc.eigenvalues.shape[1]
            stem = out / f"loci_{model.config.name}_{dt:g}K"
            header = (
                ["mach"]
                + [f"re_{j + 1}_per_s" for j in range(nb)]
                + [f"frequency_{j + 1}_hz" for j in range(nb)]
            )
            np.savetxt(
                stem.with_suffix(".csv"),
                np.column_stack([machs, lc.real, lc.frequency_hz]),
                delimiter=",",
                header=",".join(header),
                comments="",
                fmt="%.8g",
            )
            pt = flutter_point(model, dt, alt, mach_min=args.mach_min, mach_max=mach_max)
            plot_loci(
                lc,
                stem.with_suffix(".png"),
                instability=pt.result,
                title=f"{model.config.name}: T_ref = {dt:g} K, {alt:.0f} m, "
                f"the {nb} lowest-frequency of {model.n} branches",
            )
            print(
                f"wrote {stem}.csv, {stem}.png ({nb} branches; {pt.kind}"
                + ("" if pt.mach is None else f" at Mach {pt.mach:.4f}, {pt.frequency_hz:.3f} Hz")
                + ")"
            )
    return 0


def cmd_statespace(args: argparse.Namespace) -> int:
    """Linearized state-space model at an operating point, saved as .npz."""
    from ..analysis.statespace import linearize
    from ..model.atmosphere import FlightCondition

    if args.altitude is not None and (args.q_inf is not None or args.a_inf is not None):
        raise InputError("give either --altitude or --q-inf and --a-inf, not both")
    if (args.q_inf is None) != (args.a_inf is None):
        raise InputError("--q-inf and --a-inf go together")
    if args.q_inf is not None:
        q, a = args.q_inf, args.a_inf
    else:
        fc = FlightCondition.at_altitude(args.mach, altitude_of(args))
        q, a = fc.q_inf, fc.a_inf
    if args.out is None and not args.me_guidance:
        raise InputError("give --out FILE (.npz), --me-guidance, or both")
    model = cli_model(args)
    ss = linearize(model, args.mach, q, a, args.t_ref)
    if args.out is not None:
        path = ss.save_npz(args.out)
        g = float(ss.poles.real.max())
        print(
            f"wrote {path}: {ss.A.shape[0]} states, inputs {', '.join(ss.input_names)}; "
            f"outputs tip_displacement, Q[1..{(len(ss.output_names) - 3)}], lift, "
            f"pivot_moment; Mach {args.mach:g}, q_inf {q:.6g} Pa, a_inf {a:.6g} m/s, "
            f"T_ref {args.t_ref:g} K; max Re(pole) {g:.4g} 1/s "
            f"({'unstable' if g > 0 else 'stable'})"
        )
    if args.me_guidance:
        from ..analysis.model_exchange import guidance

        print(
            f"Model Exchange at Mach {args.mach:g}, q_inf {q:.6g} Pa, a_inf {a:.6g} m/s, "
            f"T_ref {args.t_ref:g} K:"
        )
        print("\n".join(guidance(model, args.mach, q, a, args.t_ref).lines()))
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    """The thesis study (Table 3, Figs. 10-13 and 15) or the computed-heating study
    (Fig. 15 scenario and the SSP ascent): CSV + PNG and report.md."""
    from ..analysis import studies

    if args.alpha is not None and args.aero != "local":
        raise InputError("--alpha of 'study thesis' needs --aero local")
    if args.name == "heating":
        if args.aero is not None:
            raise InputError(
                "--aero is an option of 'hsvcs study thesis' only (the heating study uses "
                "the configurations' own theory)"
            )
        for opt, v in (
            ("--n-temps", args.n_temps),
            ("--fmu", args.fmu),
            ("--altitude", args.altitude),
        ):
            if v is not None:
                raise InputError(f"{opt} is an option of 'hsvcs study thesis' only")
        from .runtime import RUNTIMES, integrator

        res = studies.run_heating_study(
            args.out,
            n_modes=args.n_modes,
            progress=not args.no_progress,
            integrator=integrator(args.runtime or RUNTIMES[0]),
        )
        for c in res.cases:
            print(
                f"{c.scenario.name} {c.plate}: prescribed {c.prescribed_onset.describe()}; "
                f"computed {c.computed_onset.describe()}"
            )
        print(f"wrote {len(res.files)} files and {res.report}")
        return 0
    if args.runtime is not None:
        raise InputError(
            f"--runtime {args.runtime} is an option of 'hsvcs study heating' only (the "
            "thesis study steps no temperature field)"
        )
    fmu = args.fmu
    if studies.fig15 in studies.FIGURES:  # find (or build) the FMU before the long steps
        from ..analysis.fig15 import ensure_fmu

        fmu = ensure_fmu(fmu)
    ctx = studies.run_thesis_study(
        args.out,
        n_temps=31 if args.n_temps is None else args.n_temps,
        altitude_m=altitude_of(args),
        n_modes=args.n_modes,
        progress=not args.no_progress,
        fmu=fmu,
        aero=args.aero,
        alpha=0.0 if args.alpha is None else args.alpha,
    )
    n = sum(len(a.files) for a in ctx.artifacts)
    print(f"wrote {n} files and {ctx.out / 'report.md'}")
    return 0


def cmd_build_fmu(args: argparse.Namespace) -> int:
    """Build the FMU (hsvcs.build): the pythonfmu one, or the native C one."""
    from ..build import run

    return run(args)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Parameter sweep (flutter Mach, critical T_ref, frequencies) on Dask or serially."""
    import time

    from ..analysis.sweep import load_sweep, plot_summary, run_dask, run_serial, write_results

    spec = load_sweep(args.sweep)
    t0 = time.perf_counter()
    if args.serial:
        rows = run_serial(spec, progress=not args.no_progress)
    else:
        rows = run_dask(
            spec, scheduler=args.scheduler, n_workers=args.workers, progress=not args.no_progress
        )
    wall = time.perf_counter() - t0
    path = write_results(rows, args.out)
    h = spec.base.heating
    plot_summary(
        rows,
        path.with_name("sweep_summary.png"),
        f"({h.profile} heating profile, amplitude {h.amplitude:g})",
    )
    print(
        f"{spec.n_points} points ({len(spec.geometries())} geometries) in {wall:.2f} s "
        f"({'serial' if args.serial else 'dask'}); wrote {path} and sweep_summary.png"
    )
    return 0


def cmd_plot_modes(args: argparse.Namespace) -> int:
    """Mode shapes of the cold and heated plate as a PNG, one row per T_ref."""
    from ..analysis.plots import plot_modes
    from ..model.surface import build_surface

    out = plot_modes(
        build_surface(load_cli_config(args)), args.out, args.t_ref or [0.0], args.count
    )
    print(f"wrote {out}")
    return 0


def cmd_plot_planform(args: argparse.Namespace) -> int:
    """Planform, coordinates and the FMU's inputs and outputs as a PNG."""
    from ..analysis.plots import plot_planform
    from ..model.surface import build_surface

    print(f"wrote {plot_planform(build_surface(load_cli_config(args)), args.out)}")
    return 0


def _temperatures(args: argparse.Namespace) -> np.ndarray:
    return np.linspace(0.0, args.t_max, args.n_temps)


def cmd_plot_frequencies(args: argparse.Namespace) -> int:
    """Natural frequencies against T_ref (full Ritz basis) as a PNG."""
    from ..analysis.plots import plot_frequencies
    from ..model.surface import build_surface

    cfgs = [load_config(c) for c in args.configs]
    temps = _temperatures(args)
    f = []
    for cfg in cfgs:
        s = build_surface(cfg)
        f.append([s.frequencies_hz(t, args.count) for t in temps])
    out = plot_frequencies(
        temps,
        np.array(f),
        [c.name for c in cfgs],
        args.out,
        "Natural frequencies of the heated plate (in vacuum)",
    )
    print(f"wrote {out}")
    return 0


def cmd_plot_flutter(args: argparse.Namespace) -> int:
    """Flutter Mach against T_ref at constant altitude as a PNG."""
    from ..analysis.boundary import flutter_boundary
    from ..analysis.plots import plot_flutter_mach
    from ..model.system import load_model

    temps = _temperatures(args)
    alt = altitude_of(args)
    curves, outside = [], []
    with summed_piston_warnings(len(args.configs) * temps.size):
        for c in args.configs:
            fb = flutter_boundary(load_model(c), temps, alt)
            curves.append((fb.model_name, fb.mach))
            outside.append(np.array([bool(p.piston_theory_issues) for p in fb.points]))
    out = plot_flutter_mach(
        temps,
        curves,
        args.out,
        f"Flutter boundary at {alt:.0f} m (p-method, piston order from config)",
        outside=outside,
    )
    print(f"wrote {out}")
    return 0


# -- parser --------------------------------------------------------------------------------

MARGIN_EPILOG = """\
The trajectory CSV has a header row with at least the columns
  time_s      time [s]
  mach        free-stream Mach number (>= 1)
  altitude_m  geometric altitude [m] of the standard atmosphere
  t_ref_k   temperature rise T_ref [K] of the heating profile
(extra columns are ignored), e.g.
  time_s,mach,altitude_m,t_ref_k
  0,8,22000,0
  20,12,25908,150
A sample ships as examples/trajectory_ascent.csv. The output CSV adds t_ref_degf,
kind, mach_flutter, frequency_hz and margin = M_flutter / M - 1."""


def build_parser() -> argparse.ArgumentParser:
    """The ``hsvcs`` argument parser with every sub-command."""
    parser = Parser(
        prog="hsvcs", description="Aerothermoelastic model of a hypersonic control surface"
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("modes", help="natural frequencies, mass, area, buckling temperature")
    add_config(p)
    add_t_ref(p, "temperature rise T_ref [K] of the heating profile (default 0)", default=0.0)
    p.add_argument(
        "--count", type=COUNT.argtype(), default=5, help="number of frequencies (default 5)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser("flutter", help="flutter Mach at constant altitude (p-method)")
    add_config(p)
    add_t_refs(p)
    add_n_modes(p)
    add_altitude(p)
    add_mach_max(p)
    p.add_argument(
        "--mach",
        type=MACH_INPUT.argtype(),
        default=None,
        metavar="M",
        help=MACH_HELP + ": instead of the flutter Mach, the flutter dynamic pressure [Pa] "
        "at this Mach and the altitude [m] it corresponds to",
    )
    p.add_argument("--json", action="store_true", help='print {"results": [...]}')
    p.set_defaults(func=cmd_flutter)

    p = sub.add_parser(
        "vg",
        help="V-g / V-f: every aeroelastic branch tracked over Mach or dynamic pressure",
        description="Every aeroelastic branch tracked by eigenvector correlation (MAC) over "
        "Mach at an altitude, or over the dynamic pressure at a Mach (--q-range with --mach), "
        "each labelled by the cold mode it starts from; per-branch CSV, JSON and a V-g / V-f "
        "PNG with each branch's flutter crossing and a g = 0.03 line.",
    )
    add_config(p)
    add_t_ref(p, "temperature rise T_ref [K] of the heating profile (default 0)", default=0.0)
    add_n_modes(p)
    add_altitude(p)
    add_mach_max(p)
    p.add_argument(
        "--q-range",
        type=Q_INF.argtype(),
        nargs=2,
        default=None,
        metavar=("QMIN", "QMAX"),
        help="sweep the dynamic pressure [Pa] from QMIN to QMAX at --mach instead of Mach",
    )
    p.add_argument(
        "--mach",
        type=MACH_INPUT.argtype(),
        default=None,
        metavar="M",
        help=MACH_HELP + " (with --q-range)",
    )
    p.add_argument(
        "--n-points",
        type=N_POINTS.argtype(),
        default=99,
        help="grid points, >= 2 (default 99; ambiguous steps are refined)",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=cmd_vg)

    p = sub.add_parser(
        "envelope",
        help="flutter boundary in Mach-altitude and Mach-q, with a trajectory's margin",
        description="Flutter boundary in Mach-altitude (and Mach-q) for each T_ref, with a "
        "trajectory (CSV columns time_s, mach, altitude_m, t_ref_k, as for 'hsvcs margin') "
        "overlaid and the margin along it: envelope.csv, margin.csv, envelope.png.",
    )
    add_config(p)
    add_t_refs(p)
    add_n_modes(p)
    add_mach_max(p)
    p.add_argument("--trajectory", default=None, metavar="CSV", help="trajectory CSV to overlay")
    p.add_argument(
        "--altitude-range",
        type=ALTITUDE.argtype(),
        nargs=2,
        default=(0.0, 40000.0),
        metavar=("HMIN", "HMAX"),
        help=f"altitudes [m] of the boundary, in {ALTITUDE.text()} (default 0 40000)",
    )
    p.add_argument(
        "--n-altitudes",
        type=N_POINTS.argtype(),
        default=41,
        help="altitudes, >= 2 (default 41)",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=cmd_envelope)

    p = sub.add_parser("critical", help="critical T_ref at a Mach and altitude")
    add_config(p)
    p.add_argument(
        "--mach",
        type=MACH_INPUT.argtype(),
        nargs="+",
        action="extend",
        required=True,
        metavar="M",
        help=MACH_HELP + ", one or more",
    )
    add_n_modes(p)
    add_altitude(p)
    p.add_argument(
        "--t-max",
        type=T_MAX.argtype(),
        default=None,
        metavar="KELVIN",
        help="upper end of the T_ref search [K] (default 1.5 x buckling T_ref)",
    )
    p.add_argument("--json", action="store_true", help='print {"results": [...]}')
    p.set_defaults(func=cmd_critical)

    p = sub.add_parser(
        "margin",
        help="flutter margin along a trajectory CSV (columns time_s, mach, altitude_m, t_ref_k)",
        description="Flutter margin M_flutter(T_ref, altitude) / M - 1 at every "
        "point of a trajectory.",
        epilog=MARGIN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_config(p)
    p.add_argument("trajectory", help="input CSV (columns below)")
    p.add_argument("--out", required=True, help="output CSV")
    add_n_modes(p)
    add_mach_max(p, ", at least 1.5 x the largest Mach of the trajectory")
    p.set_defaults(func=cmd_margin)

    p = sub.add_parser("loci", help="eigenvalue loci against Mach (CSV + PNG)")
    add_config(p)
    add_t_refs(p)
    add_n_modes(p)
    add_altitude(p)
    p.add_argument(
        "--mach-min",
        type=MACH_INPUT.argtype(),
        default=2.0,
        metavar="M",
        help="lowest Mach, >= 1 (default 2)",
    )
    add_mach_max(p)
    p.add_argument(
        "--n-mach", type=N_POINTS.argtype(), default=200, help="Mach points, >= 2 (default 200)"
    )
    p.add_argument(
        "--branches",
        type=BRANCHES.argtype(),
        default=6,
        help="draw the lowest-frequency root branches (default 6; 0 = all)",
    )
    p.add_argument("--out", default=".", help="output folder (default .)")
    p.set_defaults(func=cmd_loci)

    p = sub.add_parser("statespace", help="linear state-space model at an operating point (.npz)")
    add_config(p)
    p.add_argument("--mach", type=MACH_INPUT.argtype(), required=True, metavar="M", help=MACH_HELP)
    p.add_argument(
        "--q-inf",
        type=Q_INF.argtype(),
        default=None,
        metavar="PA",
        help="dynamic pressure [Pa], >= 0 (with --a-inf, instead of --altitude)",
    )
    p.add_argument(
        "--a-inf",
        type=A_INF.argtype(),
        default=None,
        metavar="MS",
        help="speed of sound [m/s], > 0 (with --q-inf)",
    )
    add_t_ref(p, "temperature rise T_ref [K] (default 0)", default=0.0)
    add_n_modes(p)
    add_altitude(p)
    p.add_argument("--out", default=None, help="output file (.npz)")
    p.add_argument(
        "--me-guidance",
        action="store_true",
        help="print the stiffness, the largest stable explicit Euler step and the CVode "
        "settings for the native FMU's Model Exchange (docs/native_fmu.md)",
    )
    p.set_defaults(func=cmd_statespace)

    p = sub.add_parser("sweep", help="parameter sweep over taper, sweep, thickness, T_ref, Mach")
    p.add_argument("sweep", help="sweep file (TOML), see hsvcs.analysis.sweep")
    p.add_argument("--out", required=True, help="output folder (sweep.csv, sweep_summary.png)")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="address of a running Dask scheduler (default: a local cluster)",
    )
    p.add_argument(
        "--workers",
        type=COUNT.argtype(),
        default=None,
        help="local cluster worker processes (default: one per core)",
    )
    p.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("study", help="reproduce the thesis studies, or the computed-heating study")
    p.add_argument(
        "name",
        choices=["thesis", "heating"],
        help="study (thesis: Table 3, Figs. 10-13, 15; heating: Fig. 15 scenario and the SSP "
        "ascent with computed heating beside the prescribed ramp)",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--n-temps",
        type=N_POINTS.argtype(),
        default=None,
        help="thesis: temperatures over 0-300 degF, >= 2 (default 31)",
    )
    add_altitude(p)
    add_n_modes(p)
    p.add_argument(
        "--fmu",
        default=None,
        metavar="PATH",
        help="HSVControlSurface.fmu for Fig. 15 (default models/HSVControlSurface.fmu, "
        "built when run from the checkout root; else build it with hsvcs build-fmu)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    from .heating import add_runtime

    add_runtime(p, default=None)  # the heating study's field (cmd_study: not on thesis)
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("plot", help="figures: modes, planform, frequencies, flutter")
    psub = p.add_subparsers(dest="figure", required=True)
    p = psub.add_parser("modes", help="mode shapes of the cold and heated plate (PNG)")
    add_config(p)
    add_t_refs(p, "one or more, one row of the figure each")
    p.add_argument("--count", type=COUNT.argtype(), default=4, help="number of modes (default 4)")
    p.add_argument("--out", default="modes.png", help="output PNG (default modes.png)")
    p.set_defaults(func=cmd_plot_modes)
    p = psub.add_parser("planform", help="planform, coordinates, FMU inputs and outputs (PNG)")
    add_config(p)
    p.add_argument("--out", default="planform.png", help="output PNG (default planform.png)")
    p.set_defaults(func=cmd_plot_planform)
    for name, func, text in (
        ("frequencies", cmd_plot_frequencies, "frequencies against T_ref"),
        ("flutter", cmd_plot_flutter, "flutter Mach against T_ref"),
    ):
        p = psub.add_parser(name, help=f"{text} for one or more configurations (PNG)")
        p.add_argument("configs", nargs="+", help="configurations: shipped names or TOML files")
        p.add_argument(
            "--t-max",
            type=T_MAX.argtype(),
            default=degf_to_k(300.0),
            metavar="KELVIN",
            help="highest T_ref [K] (default 166.7 K = 300 degF)",
        )
        p.add_argument(
            "--n-temps", type=N_POINTS.argtype(), default=31, help="temperatures, >= 2 (default 31)"
        )
        if name == "frequencies":
            p.add_argument(
                "--count", type=COUNT.argtype(), default=3, help="number of modes (default 3)"
            )
        else:
            add_altitude(p)
        p.add_argument("--out", default=f"{name}.png", help=f"output PNG (default {name}.png)")
        p.set_defaults(func=func)

    from .. import build as fmu_build

    p = sub.add_parser(
        "build-fmu",
        help="build HSVControlSurface.fmu (pythonfmu) or, with --native, the C FMU",
        description=fmu_build.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    fmu_build.add_arguments(p)
    p.set_defaults(func=cmd_build_fmu)

    from ..validation.crosscheck import add_subcommands as add_crosscheck  # crosscheck, check-fmu

    add_crosscheck(sub)
    from .heating import add_subcommands as add_heating  # heating, margin --heating

    add_heating(sub)
    from .convergence import add_subcommands as add_converge  # converge, --damping-ratio

    add_converge(sub)
    return parser


def _version() -> str:
    from .. import __version__

    return __version__


# -- warnings and errors -------------------------------------------------------------------


def _report_warnings(caught: list[warnings.WarningMessage]) -> None:
    """Warnings as plain lines on stderr: piston-theory validity summed into one line,
    every other warning once."""
    from ..model.aero import PistonTheoryWarning

    piston = [w.message for w in caught if isinstance(w.message, PistonTheoryWarning)]
    if piston:
        outside = sum(getattr(m, "outside", 1) for m in piston)
        total = sum(getattr(m, "total", 1) for m in piston)
        example = getattr(piston[0], "example", str(piston[0]))
        print(
            f"hsvcs: warning: {outside} of {total} results lie outside piston theory's "
            f"validity range (e.g. {example}); they are the model's, not validated "
            "predictions (docs/model.md §10)",
            file=sys.stderr,
        )
    seen: set[str] = set()
    for w in caught:
        text = str(w.message)
        if isinstance(w.message, PistonTheoryWarning) or text in seen:
            continue
        seen.add(text)
        print(f"hsvcs: warning: {text}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; user mistakes are one line on stderr and exit status 2."""
    args = build_parser().parse_args(argv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        try:
            return int(args.func(args))
        except (InputError, OSError) as exc:
            print(f"hsvcs {args.command}: error: {_one_line(exc)}", file=sys.stderr)
            return 2
        finally:
            _report_warnings(caught)


def _one_line(exc: BaseException) -> str:
    """The exception's message on one line (OSError: its strerror and file name)."""
    if isinstance(exc, OSError) and exc.strerror:
        text = f"{exc.strerror}: '{exc.filename}'" if exc.filename else exc.strerror
    else:
        text = str(exc)
    return " ".join(text.split())


if __name__ == "__main__":
    sys.exit(main())
