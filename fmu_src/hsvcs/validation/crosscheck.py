"""``hsvcs crosscheck`` and ``hsvcs check-fmu``: validating FMUs against the reference scenarios.

The FMUs and the importing hosts are data (:data:`FMUS`, :data:`HOSTS`): a
second FMU with the same variables (the native twin) is one more
:class:`FmuSpec`, a C driver one more :class:`HostSpec` whose command line
takes the cross-check files. Every host runs in its own process.

Cross-check tree (FMI cross-check rules; one model per FMU folder, so each
scenario is a model of its own, ``<Model> = <FMU>_<scenario>``, e.g.
``HSVControlSurface_fig15``, the same FMU copied as ``<Model>.fmu``, since
fmpy's validators require the .fmu to be named after the folder)::

    fmus/2.0/cs/linux64/<exporting tool>/<version>/<Model>/
        <Model>.fmu  <Model>_in.csv  <Model>_ref.csv  <Model>_ref.opt  ReadMe.txt
    results/2.0/cs/linux64/<importing tool>/<version>/<exporting tool>/<version>/<Model>/
        <Model>_out.csv  passed | failed

A result passes when the host ran, fmpy's ``cross_check.validate_result``
finds no problem (its band: 10 % of the reference's range, 10 % of the samples
allowed outside) and ``validate_cross_check_result`` reports nothing.

``check-fmu`` is much tighter (:data:`hsvcs.validation.scenarios.REL_TOL` = 1e-6 of each
signal's peak at every sample): it is meant to catch a wrong model.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement, tostring

import numpy as np

from ..model.config import DEFAULT_CONFIG, ConfigError
from .scenarios import (
    REL_TOL,
    ScenarioFiles,
    add_scenarios_to_fmu,
    fmu_info,
    fmu_scenarios,
    package_scenarios,
    read_csv,
)

PLATFORM = "linux64"
FMI_VERSION, FMI_TYPE = "2.0", "cs"
HOST_TIMEOUT_S = 600.0


# ---------------------------------------------------------------------------
# FMUs and hosts (data)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FmuSpec:
    """An FMU under test. ``build``: command template with ``{dest}`` (the .fmu path to
    write); ``tool``/``version``: exporting tool (default: the modelDescription's
    generationTool, e.g. 'PythonFMU 0.7.0')."""

    model: str
    build: tuple[str, ...]
    tool: str | None = None
    version: str | None = None


@dataclass(frozen=True)
class HostSpec:
    """An importing host. ``command``: template with ``{fmu} {in_csv} {ref_csv} {opt}
    {out_csv} {params}`` (params: a JSON file of parameter start values; a host may ignore
    it, the scenarios' parameters equal the FMU's defaults); ``probe``: returns
    (version, None) when usable, else (None, why); ``fmus``: models it runs (None: all)."""

    name: str
    probe: Callable[[], tuple[str | None, str | None]] = field(repr=False)
    command: tuple[str, ...]
    fmus: tuple[str, ...] | None = None


def _python_host(host: str) -> tuple[str, ...]:
    return (
        sys.executable,
        "-m",
        "hsvcs.validation.hostrun",
        host,
        "--fmu",
        "{fmu}",
        "--in",
        "{in_csv}",
        "--ref",
        "{ref_csv}",
        "--opt",
        "{opt}",
        "--out",
        "{out_csv}",
        "--params",
        "{params}",
    )


def _probe_cdriver() -> tuple[str | None, str | None]:
    """Usable when a C compiler is there (the driver is compiled from
    hsvcs/validation/cdriver.c)."""
    import shutil

    if shutil.which("gcc") or shutil.which("cc"):
        return "1.0", None
    return None, "no C compiler (Debian: apt-get install gcc)"


def _probe_module(module: str, dist: str) -> Callable[[], tuple[str | None, str | None]]:
    """Usable when ``import module`` works in a fresh interpreter (it may load native libraries)."""

    def probe() -> tuple[str | None, str | None]:
        import importlib.metadata as im

        try:
            version = im.version(dist)
        except im.PackageNotFoundError:
            return None, f"{dist} is not installed (pip install {dist})"
        r = subprocess.run(
            [sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=120
        )
        if r.returncode:
            last = (r.stderr.strip().splitlines() or ["import failed"])[-1]
            return None, f"import {module} fails: {last}"
        return version, None

    return probe


FMUS: list[FmuSpec] = [
    FmuSpec("HSVControlSurface", (sys.executable, "-m", "hsvcs.build", "--dest", "{dest}")),
    # the native twin (same variables)
    FmuSpec(
        "HSVControlSurfaceNative",
        (sys.executable, "-m", "hsvcs.build", "--native", "--dest", "{dest}"),
    ),
]

HOSTS: list[HostSpec] = [
    HostSpec("FMPy", _probe_module("fmpy", "fmpy"), _python_host("fmpy")),
    HostSpec("libcosimpy", _probe_module("libcosimpy", "libcosimpy"), _python_host("libcosim")),
    # ecos needs Debian's libtbb12 (apt-get install libtbb12)
    HostSpec("ecospy", _probe_module("ecospy", "ecospy"), _python_host("ecospy")),
    # our plain C host (an empty environment: no Python), for the native FMU
    HostSpec(
        "hsvcs-cdriver", _probe_cdriver, _python_host("cdriver"), fmus=("HSVControlSurfaceNative",)
    ),
]


def exporting_tool(fmu: str | Path, spec: FmuSpec | None = None) -> tuple[str, str]:
    """(tool, version) of the FMU's exporter, for the tree's folder names."""
    if spec is not None and spec.tool and spec.version:
        return spec.tool, spec.version
    from fmpy import read_model_description

    gen = (read_model_description(str(fmu), validate=False).generationTool or "unknown").split()
    tool = gen[0] if gen else "unknown"
    version = gen[1] if len(gen) > 1 else "unknown"
    return (spec.tool if spec and spec.tool else tool), (
        spec.version if spec and spec.version else version
    )


# ---------------------------------------------------------------------------
# Running a host and comparing
# ---------------------------------------------------------------------------


@dataclass
class Run:
    """One host x FMU x scenario run."""

    host: str
    fmu: str
    scenario: str
    status: str = "skipped"  # pass | fail | skipped
    message: str = ""
    worst_band: float = float("nan")  # max |y - y_ref| / (fmpy band half-width), worst signal
    worst_signal: str = ""
    seconds: float = float("nan")


def run_host(
    command: Sequence[str], fmu: Path, files: ScenarioFiles, out_csv: Path, params: dict
) -> tuple[bool, str, float]:
    """Run a host command on one scenario; (ok, message, wall time [s])."""
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(params, fh)
        pfile = fh.name
    subst = {
        "fmu": str(fmu),
        "in_csv": str(files.path("_in.csv")),
        "ref_csv": str(files.path("_ref.csv")),
        "opt": str(files.path("_ref.opt")),
        "out_csv": str(out_csv),
        "params": pfile,
    }
    cmd = [c.format(**subst) for c in command]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    try:
        # cwd: the output folder, so that nothing beside the caller's cwd (e.g. fmu_src/
        # with the slave script) pre-empts what the FMU imports from its own resources
        r = subprocess.run(
            cmd, capture_output=True, text=True, timeout=HOST_TIMEOUT_S, env=env, cwd=out_csv.parent
        )
    except subprocess.TimeoutExpired:
        return False, f"timed out after {HOST_TIMEOUT_S:g} s", time.perf_counter() - t0
    finally:
        os.unlink(pfile)
    wall = time.perf_counter() - t0
    if r.returncode != 0 or not out_csv.is_file():
        tail = (r.stderr.strip().splitlines() or [f"exit code {r.returncode}"])[-1]
        return False, f"host failed (exit {r.returncode}): {tail}", wall
    return True, "", wall


def _band_half_width(y_ref: np.ndarray) -> float:
    """fmpy's cross-check band half-width: 10 % of the range (0.5 or 10 % of |y| if flat)."""
    lo, hi = float(np.min(y_ref)), float(np.max(y_ref))
    if lo == hi:
        return 0.5 if lo == 0 else abs(lo) * 0.1
    return (hi - lo) * 0.1


def band_deviation(out_csv: Path, ref_csv: Path) -> tuple[float, str]:
    """Worst max|y - y_ref| / band half-width over the signals, and that signal."""
    names, ref = read_csv(ref_csv)
    onames, out = read_csv(out_csv)
    worst, which = 0.0, ""
    for j, n in enumerate(names[1:], 1):
        if n not in onames:
            return float("inf"), n
        y = out[:, onames.index(n)]
        yr = np.interp(out[:, 0], ref[:, 0], ref[:, j])
        d = float(np.max(np.abs(y - yr))) / _band_half_width(ref[:, j])
        if not d <= worst:
            worst, which = d, n
    return worst, which


def fmpy_verdict(out_csv: Path, model_dir: Path, model: str) -> str | None:
    """fmpy's cross-check verdict (None: passed) of a result against the model folder's
    reference."""
    from fmpy.cross_check import validate_result
    from fmpy.cross_check.validate_vendor_repo import read_csv as xc_read_csv
    from fmpy.util import read_ref_opt_file

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # scipy.ndimage.filters in fmpy
        opt = read_ref_opt_file(str(model_dir / f"{model}_ref.opt"))
        return validate_result(
            result=xc_read_csv(str(out_csv)),
            reference=xc_read_csv(str(model_dir / f"{model}_ref.csv")),
            t_start=opt["StartTime"],
            t_stop=opt["StopTime"],
        )


# ---------------------------------------------------------------------------
# crosscheck
# ---------------------------------------------------------------------------


def build_fmus(specs: Iterable[FmuSpec], dest: Path) -> dict[str, Path]:
    """Build each FMU with its command (a subprocess) and add the scenarios to it."""
    out = {}
    for s in specs:
        path = dest / f"{s.model}.fmu"
        cmd = [c.format(dest=str(path)) for c in s.build]
        for c in cmd[1:]:
            if c.endswith(".py") and not Path(c).is_file():
                raise FileNotFoundError(
                    f"cannot build {s.model}: {c} not found (crosscheck "
                    f"builds from a source checkout; or pass --fmu PATH)"
                )
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=dest)
        if r.returncode or not path.is_file():
            raise RuntimeError(
                f"building {s.model} failed (exit {r.returncode}): "
                f"{(r.stderr or r.stdout).strip()[-2000:]}"
            )
        add_scenarios_to_fmu(path)
        out[s.model] = path
    return out


def crosscheck(
    out: str | Path,
    fmus: dict[str, Path] | None = None,
    fmu_specs: Sequence[FmuSpec] = tuple(FMUS),
    hosts: Sequence[HostSpec] = tuple(HOSTS),
    scenarios: Sequence[str] | None = None,
    min_hosts: int = 2,
    log: Callable[[str], None] = print,
) -> tuple[list[Run], list[str]]:
    """Write the cross-check tree under ``out``, run every FMU in every available host on every
    scenario, validate; returns (runs, problems). ``fmus``: model -> existing .fmu (else built)."""
    from fmpy.cross_check.validate_vendor_repo import validate_cross_check_result, validate_test_fmu

    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    specs = {s.model: s for s in fmu_specs}
    if fmus is None:
        (out / "build").mkdir(exist_ok=True)
        fmus = build_fmus(fmu_specs, out / "build")
    avail = package_scenarios()
    names = list(scenarios or avail)
    bad = [n for n in names if n not in avail]
    if bad:
        raise ValueError(f"scenario(s) {bad} unknown: allowed {sorted(avail)}")
    problems: list[str] = []
    runs: list[Run] = []
    model_dirs: dict[tuple[str, str], tuple[Path, str, str, str]] = {}
    # a scenario the FMU cannot run (a heating mode it lacks, a configuration it does not
    # carry) is skipped with check-fmu's reason, and left out of the cross-check tree
    unfit: dict[tuple[str, str], str] = {}
    for model, path in fmus.items():
        tool, ver = exporting_tool(path, specs.get(model))
        info = fmu_info(path)
        for n in names:
            how, _, reason = plan_run(n, avail[n].meta, info)
            if how != "run":
                unfit[model, n] = reason
                continue
            m = f"{model}_{n}"
            d = out / "fmus" / FMI_VERSION / FMI_TYPE / PLATFORM / tool / ver / m
            if d.exists():
                shutil.rmtree(d)
            avail[n].copy_as(d, m)
            shutil.copyfile(path, d / f"{m}.fmu")
            problems += validate_test_fmu(str(d))
            model_dirs[model, n] = (d, m, tool, ver)
    ran_on: dict[str, int] = dict.fromkeys(fmus, 0)
    for h in hosts:
        version, why = h.probe()
        for model in fmus:
            if h.fmus is not None and model not in h.fmus:
                continue
            if version is None:
                runs += [Run(h.name, model, n, "skipped", why or "not available") for n in names]
                continue
            ran_on[model] += 1
            for n in names:
                if (model, n) in unfit:
                    runs.append(Run(h.name, model, n, "skipped", unfit[model, n]))
                    log(f"skipped {h.name}/{version}  {model}_{n}  {unfit[model, n]}")
                    continue
                d, m, tool, ver = model_dirs[model, n]
                rd = (
                    out
                    / "results"
                    / FMI_VERSION
                    / FMI_TYPE
                    / PLATFORM
                    / h.name
                    / version
                    / tool
                    / ver
                    / m
                )
                if rd.exists():
                    shutil.rmtree(rd)
                rd.mkdir(parents=True)
                oc = rd / f"{m}_out.csv"
                files = ScenarioFiles(d, m)
                ok, msg, wall = run_host(
                    h.command, d / f"{m}.fmu", files, oc, avail[n].meta.get("parameters", {})
                )
                r = Run(h.name, model, n, seconds=wall)
                if ok:
                    r.worst_band, r.worst_signal = band_deviation(oc, files.path("_ref.csv"))
                    verdict = fmpy_verdict(oc, d, m)
                    r.status, r.message = ("pass", "") if verdict is None else ("fail", verdict)
                else:
                    r.status, r.message = "fail", msg
                (rd / ("passed" if r.status == "pass" else "failed")).touch()
                vp = validate_cross_check_result(str(rd))
                if vp:
                    problems += vp
                    r.status, r.message = "fail", "; ".join(vp)
                runs.append(r)
                log(
                    f"{r.status:7s} {h.name}/{version}  {m}  worst {r.worst_band:.2e} of band "
                    f"({r.worst_signal})  {wall:.1f} s{'  ' + r.message if r.message else ''}"
                )
    for model, k in ran_on.items():
        if k < min_hosts:
            problems.append(f"{model} ran in {k} importing host(s), fewer than {min_hosts}")
    return runs, problems


def matrix_markdown(runs: Sequence[Run], problems: Sequence[str] = ()) -> str:
    """The compatibility matrix (host x FMU x scenario) as a markdown table."""
    lines = [
        "| host | FMU | scenario | result | worst deviation / band | signal | time [s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        res = r.status + (f" ({r.message})" if r.message else "")
        dev = "" if r.worst_band != r.worst_band else f"{r.worst_band:.1e}"
        sec = "" if r.seconds != r.seconds else f"{r.seconds:.1f}"
        lines.append(
            f"| {r.host} | {r.fmu} | {r.scenario} | {res.replace('|', '/')} | {dev} | "
            f"{r.worst_signal} | {sec} |"
        )
    if problems:
        lines += ["", "Validator problems:", ""] + [f"- {p}" for p in problems]
    return "\n".join(lines) + "\n"


def junit_xml(suite: str, cases: Sequence[tuple[str, str, str, str, float]]) -> str:
    """JUnit XML: cases (classname, name, status pass|fail|skipped, message, seconds)."""
    ts = Element(
        "testsuite",
        name=suite,
        tests=str(len(cases)),
        failures=str(sum(c[2] == "fail" for c in cases)),
        skipped=str(sum(c[2] == "skipped" for c in cases)),
        time=f"{sum(c[4] for c in cases if c[4] == c[4]):.3f}",
    )
    for cls, name, status, msg, sec in cases:
        tc = SubElement(
            ts, "testcase", classname=cls, name=name, time=f"{sec:.3f}" if sec == sec else "0"
        )
        if status == "fail":
            SubElement(tc, "failure", message=msg or "failed").text = msg
        elif status == "skipped":
            SubElement(tc, "skipped", message=msg or "skipped")
    root = Element("testsuites")
    root.append(ts)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="unicode") + "\n"


def cmd_crosscheck(args: argparse.Namespace) -> int:
    out = Path(args.out)
    fmus = None
    if args.fmu:
        fmus = {}
        for p in args.fmu:
            p = Path(p)
            if not p.is_file():
                raise FileNotFoundError(f"--fmu {p}: no such file")
            fmus[p.stem] = p
    hosts = [h for h in HOSTS if not args.host or h.name in args.host]
    if args.host and len(hosts) != len(set(args.host)):
        raise ValueError(f"--host {args.host}: allowed {', '.join(h.name for h in HOSTS)}")
    try:
        runs, problems = crosscheck(
            out, fmus=fmus, hosts=hosts, scenarios=args.scenario, min_hosts=args.min_hosts
        )
    except RuntimeError as e:
        print(f"hsvcs: error: {e}", file=sys.stderr)
        return 2
    md = matrix_markdown(runs, problems)
    (out / "crosscheck_matrix.md").write_text(md)
    cases = [
        (
            f"{r.host}.{r.fmu}",
            r.scenario,
            r.status,
            r.message or f"worst deviation {r.worst_band:.2e} of the band ({r.worst_signal})",
            r.seconds,
        )
        for r in runs
    ]
    cases += [("validators", f"problem {i + 1}", "fail", p, 0.0) for i, p in enumerate(problems)]
    (out / "crosscheck_junit.xml").write_text(junit_xml("hsvcs crosscheck", cases))
    print()
    print(md)
    failed = [r for r in runs if r.status == "fail"]
    print(
        f"{len(runs) - len(failed) - sum(r.status == 'skipped' for r in runs)} passed, "
        f"{len(failed)} failed, {sum(r.status == 'skipped' for r in runs)} skipped, "
        f"{len(problems)} validator problem(s); wrote {out / 'crosscheck_matrix.md'} and "
        f"{out / 'crosscheck_junit.xml'}"
    )
    return 1 if failed or problems else 0


# ---------------------------------------------------------------------------
# check-fmu
# ---------------------------------------------------------------------------


@dataclass
class Check:
    """check-fmu verdict of one scenario (``status``: pass, fail or skipped)."""

    scenario: str
    passed: bool
    message: str
    worst: float = float("nan")  # max |y - y_ref| / tolerance over signals and samples
    seconds: float = float("nan")
    status: str = ""

    def __post_init__(self) -> None:
        if not self.status:
            self.status = "pass" if self.passed else "fail"


def compare(out_csv: Path, ref_csv: Path, rel_tol: float) -> tuple[bool, str, float]:
    """Tight comparison: |y - y_ref| <= rel_tol * max|y_ref| for every signal and sample.
    Returns (passed, message naming the first time and signal out of tolerance, worst ratio)."""
    names, ref = read_csv(ref_csv)
    onames, out = read_csv(out_csv)
    if out.shape[0] != ref.shape[0] or not np.allclose(out[:, 0], ref[:, 0], rtol=0, atol=1e-9):
        return (
            False,
            (
                f"time grid differs: {out.shape[0]} samples from {out[0, 0]:g} to "
                f"{out[-1, 0]:g} s, reference {ref.shape[0]} from {ref[0, 0]:g} to "
                f"{ref[-1, 0]:g} s"
            ),
            float("inf"),
        )
    first: tuple[int, str, float, float, float] | None = None
    worst, wname = 0.0, ""
    for j, n in enumerate(names[1:], 1):
        if n not in onames:
            return False, f"output {n!r} missing from the result", float("inf")
        y, yr = out[:, onames.index(n)], ref[:, j]
        tol = rel_tol * float(np.max(np.abs(yr)))
        tol = tol if tol > 0 else rel_tol
        ratio = np.abs(y - yr) / tol
        ratio[~np.isfinite(y)] = np.inf
        r = float(ratio.max())
        if r > worst:
            worst, wname = r, n
        bad = np.flatnonzero(ratio > 1.0)
        if bad.size and (first is None or bad[0] < first[0]):
            i = int(bad[0])
            first = (i, n, float(y[i]), float(yr[i]), tol)
    if first is not None:
        i, n, yi, yri, tol = first
        return (
            False,
            (
                f"leaves the band first at t = {ref[i, 0]:g} s in {n}: {yi:.10g}, reference "
                f"{yri:.10g}, tolerance {tol:.3g} (worst {worst:.3g} x tolerance, {wname})"
            ),
            worst,
        )
    return True, f"worst {worst:.2e} of the tolerance ({wname})", worst


def _carried_text(configs: Mapping[str, Any] | None) -> str:
    return ", ".join(sorted(configs)) if configs else "none"


def plan_run(
    name: str,
    meta: Mapping[str, Any],
    info: Mapping[str, Any],
    config_files: Mapping[str, str] | None = None,
) -> tuple[str, dict[str, Any], str]:
    """How check-fmu runs scenario ``name`` (its scenario.json ``meta``) on an FMU that
    carries and implements ``info`` (:func:`hsvcs.validation.scenarios.fmu_info`):
    (``run``, the parameters to set, a note) or (``skip`` | ``fail``, {}, why).

    A configuration the FMU does not carry is run from a TOML file where the FMU accepts
    files: ``config_files[name]`` (check-fmu --config-file NAME=FILE), else the scenario's
    own file if it is still there."""
    params = dict(meta.get("parameters", {}))
    heating = str(params.get("heating", "prescribed"))
    modes = list(info.get("heating") or [])
    if heating not in modes:
        return (
            "skip",
            {},
            f"scenario {name!r} needs heating = {heating!r}, which this FMU does not implement "
            f"(it implements: {', '.join(modes) or 'none'}): skipped",
        )
    cfg = str(params.get("config") or DEFAULT_CONFIG)
    want = (meta.get("config") or {}).get("sha256")
    carried = info.get("configs")
    files = info.get("config_files", False)
    note = ""
    given = (config_files or {}).get(cfg)
    own = (meta.get("config") or {}).get("file")
    if given is not None or (carried is not None and cfg not in carried):
        path = given if given is not None else own
        if not files or path is None or not Path(path).is_file():
            why = (
                f"scenario {name!r} needs config {cfg!r}, which this FMU does not carry (it "
                f"carries: {_carried_text(carried)})"
            )
            if files:
                why += f"; give its TOML file with --config-file {cfg}=FILE"
                if own is not None and not Path(own).is_file():
                    why += f" (the scenario's file {own} does not exist)"
            elif given is not None:
                why = (
                    f"--config-file {cfg}={given}: this FMU takes no configuration files "
                    f"(it carries: {_carried_text(carried)}); rebuild it with "
                    f"hsvcs build-fmu --native --config {given}"
                )
            return "fail", {}, why
        from .scenarios import Design

        params["config"] = str(Path(path).resolve())
        note = f"config {cfg!r} from {path}"
        overrides = (meta.get("config") or {}).get("overrides") or {}
        have = Design(cfg, str(path), overrides).sha256()
        if want and have != want:
            note += f" (sha256 {have[:12]}, the scenario's {want[:12]}: another design)"
    elif carried and want and carried.get(cfg) and not _same_design(carried[cfg], want, meta):
        note = (
            f"config {cfg!r} of this FMU has sha256 {carried[cfg][:12]}, the scenario's "
            f"{want[:12]}: another design"
        )
    return "run", params, note


def _same_design(carried: str, want: str, meta: Mapping[str, Any]) -> bool:
    """The FMU's carried configuration (sha256 ``carried``, its file as baked: no overrides)
    is the scenario's design (sha256 ``want``, with the scenario's parameter overrides, e.g.
    ``aero_theory``): equal hashes, or, with overrides, this installation's file of that name
    hashes to ``carried`` and with the overrides to ``want``."""
    if carried == want:
        return True
    c = meta.get("config") or {}
    overrides = c.get("overrides") or {}
    if not overrides or not c.get("name"):
        return False
    from .scenarios import Design

    try:
        base = Design(str(c["name"]), c.get("file"), {})
        return base.sha256() == carried and Design(base.name, base.file, overrides).sha256() == want
    except Exception:  # a file that is gone, an override out of range: not provably the same
        return False


def check_fmu(
    fmu: str | Path,
    scenarios: Sequence[str] | None = None,
    junit: str | Path | None = None,
    rel_tol: float | None = None,
    host: str = "fmpy",
    log: Callable[[str], None] = print,
    scenario_dir: str | Path | None = None,
    config_files: Mapping[str, str] | None = None,
) -> int:
    """Simulate ``fmu`` with fmpy on the scenarios it carries (or those in ``scenario_dir``;
    the package's if it carries none), compare; 0 if all that ran pass (and one ran).

    ``rel_tol``: in place of each scenario's (scenario.json ``rel_tol``);
    ``config_files``: config name -> TOML file for the scenarios of a configuration the FMU
    does not carry (an FMU that accepts files: the pythonfmu one). A scenario that needs a
    heating mode the FMU does not implement is skipped, saying so; one that needs a
    configuration the FMU can neither find nor read fails, saying so."""
    from .scenarios import fmu_info

    given, fmu = fmu, Path(fmu).resolve()  # the host runs in another folder
    if not fmu.exists():
        raise FileNotFoundError(f"FMU '{given}' does not exist")
    if not fmu.is_file() or not zipfile.is_zipfile(fmu):
        raise FileNotFoundError(f"FMU '{given}': not an .fmu file (an FMU is a zip archive)")
    if rel_tol is not None and not 0 < rel_tol < 1:
        raise ValueError(f"rel_tol = {rel_tol!r} is out of range: allowed (0, 1)")
    runner = next(h for h in HOSTS if h.name.lower().startswith(host.lower()))
    info = fmu_info(fmu)
    checks: list[Check] = []
    with tempfile.TemporaryDirectory(prefix="hsvcs_check_") as tmpdir:
        tmp = Path(tmpdir)
        if scenario_dir is not None:
            d = Path(scenario_dir).resolve()  # the host runs in another folder
            if not d.is_dir():
                raise FileNotFoundError(f"--scenarios {str(scenario_dir)!r}: no such folder")
            found = _scan_dir(d)
            source = f"in {scenario_dir}"
            if not found:
                raise FileNotFoundError(
                    f"--scenarios {str(scenario_dir)!r}: no scenario (no */scenario.json); "
                    f"write them with hsvcs scenarios CONFIG --out {scenario_dir}"
                )
        else:
            found = fmu_scenarios(fmu, tmp / "scenarios")
            source = f"carried by {fmu.name}"
            if not found:
                found, source = package_scenarios(), "of the hsvcs package (the FMU carries none)"
        names = list(scenarios or found)
        bad = [n for n in names if n not in found]
        if bad:
            raise ValueError(f"scenario(s) {bad} not found ({source}): allowed {sorted(found)}")
        tol_text = f"{rel_tol:g}" if rel_tol is not None else "each scenario's (rel_tol)"
        log(
            f"check-fmu {fmu}: {len(names)} scenario(s) {source}; tolerance {tol_text} of each "
            f"signal's peak"
        )
        for n in names:
            f = found[n]
            meta = f.meta
            action, params, note = plan_run(n, meta, info, config_files)
            if action != "run":
                checks.append(Check(n, action != "fail", note, status=action))
                log(f"  {'SKIP' if action == 'skip' else 'FAIL'} {n:14s} {note}")
                continue
            oc = tmp / f"{n}_out.csv"
            ok, msg, wall = run_host(runner.command, fmu, f, oc, params)
            tol = rel_tol if rel_tol is not None else float(meta.get("rel_tol", REL_TOL))
            if ok:
                ok, msg, worst = compare(oc, f.path("_ref.csv"), tol)
            else:
                worst = float("nan")
            if note:
                msg += f"; {note}"
            checks.append(Check(n, ok, msg, worst, wall))
            log(f"  {'PASS' if ok else 'FAIL'} {n:14s} {msg}  ({wall:.1f} s)")
    if junit:
        cases = [
            ("check-fmu." + fmu.stem, c.scenario, c.status, c.message, c.seconds) for c in checks
        ]
        Path(junit).write_text(junit_xml(f"hsvcs check-fmu {fmu.name}", cases))
    failed = [c.scenario for c in checks if c.status == "fail"]
    skipped = [c.scenario for c in checks if c.status == "skipped" or c.status == "skip"]
    ran = len(checks) - len(skipped)
    if failed:
        log("FAILED: " + ", ".join(failed))
    elif ran == 0:
        log(f"FAILED: nothing ran (all {len(checks)} skipped)")
    else:
        log(f"all {ran} passed" + (f", {len(skipped)} skipped" if skipped else ""))
    return 1 if failed or ran == 0 else 0


def _scan_dir(d: Path) -> dict[str, ScenarioFiles]:
    """Scenario folders under d (``*/scenario.json``)."""
    out = {}
    for meta in sorted(d.glob("*/scenario.json")):
        name = json.loads(meta.read_text())["name"]
        out[name] = ScenarioFiles(meta.parent, name)
    return out


def _config_files(items: Sequence[str] | None) -> dict[str, str]:
    out: dict[str, str] = {}
    for it in items or ():
        name, sep, path = it.partition("=")
        if not sep or not name.strip() or not path.strip():
            raise ConfigError(
                f"--config-file {it!r}: expected NAME=FILE, e.g. my_design=my_design.toml"
            )
        if not Path(path).expanduser().is_file():
            raise FileNotFoundError(f"--config-file {it!r}: no such file {path!r}")
        out[name.strip()] = str(Path(path).expanduser().resolve())
    return out


def cmd_check_fmu(args: argparse.Namespace) -> int:
    return check_fmu(
        args.fmu,
        args.scenario,
        args.junit,
        args.rel_tol,
        scenario_dir=args.scenarios,
        config_files=_config_files(args.config_file),
    )


# ---------------------------------------------------------------------------
# scenarios
# ---------------------------------------------------------------------------


def cmd_scenarios(args: argparse.Namespace) -> int:
    """hsvcs scenarios CONFIG... --out DIR: the reference scenarios of each configuration."""
    from .scenarios import Design, parse_override, write_design

    overrides = dict(parse_override(s) for s in args.set or ())
    designs = [Design.of(c, overrides) for c in args.config]
    labels = [d.label for d in designs]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"configurations {args.config}: two of them are named alike ({labels})")
    heating = args.heating or ["prescribed"]
    n = 0
    for d in designs:
        n += len(write_design(d, args.out, heating, args.scenario, args.cheap, log=print))
    print(f"{n} scenario(s) in {args.out}")
    return 0 if n else 1


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register ``crosscheck`` and ``check-fmu`` on the hsvcs command's subparsers."""
    p = sub.add_parser(
        "crosscheck",
        help="build the FMU(s), run them in every host on the reference scenarios "
        "(FMI cross-check tree, compatibility matrix)",
        description="Build the FMU(s) (hsvcs build-fmu --dest), write the FMI cross-check tree "
        "fmus/2.0/cs/linux64/<tool>/<version>/<FMU>_<scenario>/ and run each FMU in "
        "every available host (FMPy, libcosimpy, ecospy) into results/...; validate "
        "with fmpy's validators and its 10 % band; write crosscheck_matrix.md and "
        "crosscheck_junit.xml in OUT. Exit 1 if anything fails.",
    )
    p.add_argument("--out", required=True, help="output folder (the cross-check tree)")
    p.add_argument(
        "--fmu",
        action="append",
        metavar="PATH",
        help="use this existing FMU instead of building (repeatable; model = file stem)",
    )
    p.add_argument(
        "--host",
        action="append",
        metavar="NAME",
        help=f"only these hosts (repeatable): {', '.join(h.name for h in HOSTS)}",
    )
    p.add_argument("--scenario", action="append", metavar="NAME", help="only these scenarios")
    p.add_argument(
        "--min-hosts",
        type=int,
        default=2,
        help="fail unless each FMU ran in at least this many hosts (default 2)",
    )
    p.set_defaults(func=cmd_crosscheck)

    p = sub.add_parser(
        "check-fmu",
        help="check an FMU against the reference scenarios it carries (tight tolerance)",
        description="Simulate FMU with fmpy on the reference scenarios it carries under "
        "extra/hsvcs/scenarios/ (those of the configurations it was built with; or those in "
        "--scenarios DIR, or the hsvcs package's when it carries none) and compare every "
        "sample of every reference output: |y - y_ref| <= REL_TOL x max|y_ref| (each "
        f"scenario's, {REL_TOL:g} for all; the references are exact held-input solutions, "
        "accurate to 1e-9 of peak or better, see each ReadMe). A scenario that needs a "
        "heating mode the FMU lacks is skipped, one that needs a configuration it does not "
        "carry fails, saying so. Prints pass/fail per scenario and the first time and "
        "output out of tolerance; exit 0 only if all that ran pass.",
    )
    p.add_argument("fmu", help="the .fmu to check")
    p.add_argument(
        "--scenarios",
        metavar="DIR",
        help="run the scenarios in DIR (written by hsvcs scenarios) instead of the FMU's own",
    )
    p.add_argument(
        "--scenario",
        action="append",
        metavar="NAME",
        help="only these scenarios (repeatable; default all)",
    )
    p.add_argument(
        "--config-file",
        action="append",
        metavar="NAME=FILE",
        help="run the scenarios of config NAME with config = FILE (an FMU that takes files: "
        "the pythonfmu one; repeatable)",
    )
    p.add_argument("--junit", metavar="FILE", help="also write the verdicts as JUnit XML")
    p.add_argument(
        "--rel-tol",
        type=float,
        default=None,
        help=f"tolerance as a fraction of each signal's peak (default each scenario's: "
        f"{REL_TOL:g})",
    )
    p.set_defaults(func=cmd_check_fmu)

    p = sub.add_parser(
        "scenarios",
        help="write the reference scenarios of any configuration (for check-fmu --scenarios)",
        description="Write the reference scenarios of each CONFIG (a shipped name or a TOML "
        "file, with --set overrides) into OUT/<scenario>/ in the FMI cross-check format: "
        "_in.csv, _ref.csv (exact held-input solutions computed without the FMU's code), "
        "_ref.opt, ReadMe.txt (accuracy, configuration sha256, hsvcs version) and "
        "scenario.json (the FMU parameters it sets). The square plate's are named pitch_step "
        "etc., another configuration's <name>_pitch_step. fig15 and ascent take ~12 s each.",
    )
    p.add_argument("config", nargs="+", help="shipped configuration names or TOML files")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="FMU parameter override for every CONFIG (repeatable): taper, sweep [rad], "
        "plate_thickness [m], pivot [m], n_modes, piston_order, temperature_profile",
    )
    p.add_argument(
        "--heating",
        action="append",
        choices=("prescribed", "aerodynamic"),
        help="the heating mode(s) of the scenarios (repeatable; default prescribed)",
    )
    p.add_argument(
        "--scenario",
        action="append",
        metavar="NAME",
        help="only these templates (repeatable): fig15, pitch_step, ascent, near_flutter, "
        "aero_heating",
    )
    p.add_argument(
        "--cheap",
        action="store_true",
        help="only the scenarios at one held condition (what build-fmu embeds for a "
        "configuration of your own)",
    )
    p.set_defaults(func=cmd_scenarios)
