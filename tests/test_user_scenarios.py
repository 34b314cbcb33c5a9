"""CI validation of a design of the user's own (issue 20): ``hsvcs scenarios``, FMUs that
carry the scenarios of their configurations, ``check-fmu`` on them, and the aerodynamic
heating mode's reference.

The design is no shipped configuration (taper 0.5, sweep 0.3 rad, a 50 mm plate). Each FMU
is built once per module; the checks use the short scenarios (pitch_step, 2000 steps at one
condition; aero_heating, 500 steps). A model that is 1 % softer (Young's modulus) or whose
emissivity is 5 % lower must fail: the references are exact to 1e-9 of the peak or better
(their ReadMe), far inside check-fmu's 1e-6, while a 1 % change of the stiffness moves the
frequencies by 0.5 % and the response by far more than 1e-6 of its peak within 2 s.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree.ElementTree import fromstring

import numpy as np
import pytest
import scipy.integrate
import scipy.sparse

pytest.importorskip("fmpy")

from hsvcs.cli import main as cli_main
from hsvcs.validation import crosscheck as xc
from hsvcs.validation import scenarios as sc

REPO = Path(__file__).resolve().parents[1]


def _variant(src: Path, dest: Path, key: str, factor: float) -> Path:
    """A copy of the TOML ``src`` with ``key`` scaled by ``factor`` (added if absent)."""
    text = src.read_text()
    if re.search(rf"^{key}\s*=", text, flags=re.M):
        text, n = re.subn(
            rf"^({key}\s*=\s*)([0-9.eE+-]+)",
            lambda m: f"{m[1]}{factor * float(m[2])!r}",
            text,
            flags=re.M,
        )
        assert n == 1
    else:
        from hsvcs.model.config import load_config

        cfg = load_config(src)
        section, value = {
            "youngs_modulus": ("material", cfg.material.youngs_modulus),
            "emissivity": ("thermal", cfg.thermal.emissivity),
        }[key]
        text += f"\n[{section}]\n{key} = {factor * value!r}\n"
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(text)
    return dest


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("user_design")


@pytest.fixture(scope="module")
def design(work, user_design) -> Path:
    return user_design(work)


@pytest.fixture(scope="module")
def softer(work, design) -> Path:
    """The same design 1 % softer, under the same name (another folder)."""
    return _variant(design, work / "soft" / "my_design.toml", "youngs_modulus", 0.99)


@pytest.fixture(scope="module")
def refs(work, design) -> Path:
    """hsvcs scenarios my_design.toml --out refs/ (prescribed and aerodynamic, cheap ones)."""
    out = work / "refs"
    argv = ["scenarios", str(design), "--out", str(out), "--cheap"]
    assert cli_main([*argv, "--heating", "prescribed", "--heating", "aerodynamic"]) == 0
    return out


def _build(*args: str, cwd: Path) -> None:
    r = subprocess.run(
        [sys.executable, str(REPO / "build_fmu.py"), *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.fixture(scope="module")
def native_of(work):
    """native_of(toml, tag): the native FMU built with --config toml (cached)."""
    built: dict[str, Path] = {}

    def make(toml: Path, tag: str) -> Path:
        if tag not in built:
            d = work / f"native_{tag}"
            _build("--native", "--config", str(toml), "--dest", str(d), cwd=work)
            built[tag] = d / "HSVControlSurfaceNative.fmu"
        return built[tag]

    return make


# ---------------------------------------------------------------------------
# hsvcs scenarios
# ---------------------------------------------------------------------------


def test_scenarios_record_the_design(refs, design):
    names = sorted(p.name for p in refs.iterdir())
    assert names == ["my_design_aero_heating", "my_design_near_flutter", "my_design_pitch_step"]
    from hsvcs import __version__
    from hsvcs.model.config import load_config

    want = sc.config_sha256(load_config(design))
    for n in names:
        meta = json.loads((refs / n / "scenario.json").read_text())
        assert meta["parameters"]["config"] == "my_design"
        assert meta["config"] == {
            "name": "my_design",
            "file": str(design.resolve()),
            "overrides": {},
            "sha256": want,
        }
        assert meta["hsvcs_version"] == __version__
        readme = (refs / n / "ReadMe.txt").read_text()
        assert f"sha256 {want}" in readme and f"hsvcs {__version__}" in readme
        # stated accuracy: far inside the check's tolerance
        for k, e in meta["reference_error"].items():
            assert e <= 1e-9 * meta["peak"][k], (n, k)
    aero = json.loads((refs / "my_design_aero_heating" / "scenario.json").read_text())
    assert aero["parameters"]["heating"] == "aerodynamic"
    assert {"T_wall_max", "delta_T_equivalent", "tip_displacement"} <= set(aero["outputs"])


def test_config_hash_is_of_the_physics(design, softer, tmp_path):
    from hsvcs.model.config import load_config

    renamed = tmp_path / "other_name.toml"
    renamed.write_text(design.read_text().replace('"my_design"', '"other"'))
    a, b, c = (sc.config_sha256(load_config(p)) for p in (design, renamed, softer))
    assert a == b != c
    # an override changes the hash, and the scenario names
    d = sc.Design.of(design, {"plate_thickness": 0.06})
    assert d.sha256() != a and d.label.startswith("my_design_") and d.label != "my_design"


def test_scenarios_skip_what_does_not_apply(design, tmp_path, capsys):
    """fig15 and ascent heat the plate past this design's buckling T_ref: not written."""
    assert cli_main(["scenarios", str(design), "--out", str(tmp_path), "--scenario", "fig15"]) == 1
    out = capsys.readouterr().out
    assert (
        "skipped fig15 for my_design: its T_ref reaches 166.667 K, at or above the buckling" in out
    )


def test_scenarios_cli_errors(design, tmp_path, capsys):
    rc = cli_main(["scenarios", str(design), "--out", str(tmp_path), "--set", "youngs_modulus=1"])
    assert rc == 2
    assert "--set 'youngs_modulus' is not an FMU parameter" in capsys.readouterr().err
    assert cli_main(["scenarios", "nope", "--out", str(tmp_path)]) == 2
    assert "config 'nope' is neither a file nor a shipped configuration" in capsys.readouterr().err
    rc = cli_main(["scenarios", "square", "--out", str(tmp_path), "--set", "taper=2"])
    assert rc == 2
    assert "parameter 'taper' = 2.0" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# The native FMU of the design
# ---------------------------------------------------------------------------


def test_native_fmu_of_the_design_passes_the_refs(native_of, design, refs, capsys):
    fmu = native_of(design, "design")
    rc = xc.check_fmu(fmu, ["my_design_pitch_step", "my_design_aero_heating"], scenario_dir=refs)
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "PASS my_design_pitch_step" in out
    # the native FMU's aerodynamic mode (issue 21)
    assert "PASS my_design_aero_heating" in out


def test_native_fmu_carries_its_scenarios(native_of, design, tmp_path, capsys):
    fmu = native_of(design, "design")
    assert set(sc.fmu_scenarios(fmu, tmp_path)) == {
        "my_design_pitch_step",
        "my_design_near_flutter",
        "my_design_aero_heating",
    }
    info = sc.fmu_info(fmu)
    assert info["kind"] == "native" and info["heating"] == ["prescribed", "aerodynamic"]
    assert list(info["configs"]) == ["my_design"] and info["config_files"] is False
    junit = tmp_path / "j.xml"
    assert xc.check_fmu(fmu, ["my_design_pitch_step"], junit=junit) == 0
    assert "carried by HSVControlSurfaceNative.fmu" in capsys.readouterr().out
    assert fromstring(junit.read_text()).find("testsuite").get("failures") == "0"


def test_native_fmu_says_which_config_it_lacks(native_of, design, capsys):
    fmu = native_of(design, "design")
    assert xc.check_fmu(fmu, ["pitch_step"], scenario_dir=sc.DATA_DIR) == 1
    assert (
        "scenario 'pitch_step' needs config 'square', which this FMU does not carry "
        "(it carries: my_design)"
    ) in capsys.readouterr().out


def test_softer_native_fmu_fails(native_of, softer, refs, capsys):
    fmu = native_of(softer, "soft")
    rc = xc.check_fmu(fmu, ["my_design_pitch_step"], scenario_dir=refs)
    out = capsys.readouterr().out
    assert rc == 1 and "FAIL my_design_pitch_step leaves the band first at t = " in out
    assert "another design" in out  # the carried config's sha256 is not the scenario's


def test_native_model_description_is_truthful(native_of, design):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    fmu = native_of(design, "design")
    assert validate_fmu(str(fmu)) == []
    v = {x.name: x for x in read_model_description(str(fmu)).modelVariables}
    text = v["config"].description
    assert "'my_design'" in text and "empty = 'my_design'" in text
    assert "resources" not in text and "square" not in text
    assert float(v["taper"].start) == 0.5 and float(v["sweep"].start) == 0.3
    assert float(v["plate_thickness"].start) == 0.05


# ---------------------------------------------------------------------------
# The pythonfmu FMU: config = the TOML path, and --config baked
# ---------------------------------------------------------------------------


def test_pythonfmu_runs_the_design_from_its_file(fmu_path, refs, softer, capsys):
    """The session's FMU (without the design) runs the refs with config = the TOML path."""
    names = ["my_design_pitch_step"]
    assert xc.check_fmu(fmu_path, names, scenario_dir=refs) == 0
    out = capsys.readouterr().out
    assert "PASS my_design_pitch_step" in out and "config 'my_design' from " in out
    rc = xc.check_fmu(fmu_path, names, scenario_dir=refs, config_files={"my_design": str(softer)})
    out = capsys.readouterr().out
    assert rc == 1 and "FAIL my_design_pitch_step leaves the band" in out
    assert "another design" in out


@pytest.fixture(scope="module")
def pyfmu_design(work, design) -> Path:
    """The pythonfmu FMU built with --config my_design.toml."""
    p = work / "py" / "HSVControlSurface.fmu"
    _build("--config", str(design), "--dest", str(p), cwd=work)
    return p


def test_pythonfmu_with_config_carries_and_passes(pyfmu_design, tmp_path, capsys):
    found = sc.fmu_scenarios(pyfmu_design, tmp_path)
    assert set(sc.package_scenarios()) | {
        "my_design_pitch_step",
        "my_design_near_flutter",
        "my_design_aero_heating",
    } == set(found)
    with zipfile.ZipFile(pyfmu_design) as z:
        assert "resources/_hsvcs_fmu/data/my_design.toml" in z.namelist()
    info = sc.fmu_info(pyfmu_design)
    assert "my_design" in info["configs"] and "square" in info["configs"]
    names = ["my_design_pitch_step", "my_design_aero_heating"]
    assert xc.check_fmu(pyfmu_design, names) == 0
    out = capsys.readouterr().out
    assert "from " not in out  # config = 'my_design' found in the FMU, not by its file


def test_aerodynamic_scenario_fails_for_5_percent_emissivity(fmu_path, refs, work, capsys):
    low = _variant(
        refs.parent / "my_design.toml", work / "eps" / "my_design.toml", "emissivity", 0.95
    )
    names = ["my_design_aero_heating"]
    assert xc.check_fmu(fmu_path, names, scenario_dir=refs) == 0
    assert "PASS my_design_aero_heating" in capsys.readouterr().out
    rc = xc.check_fmu(fmu_path, names, scenario_dir=refs, config_files={"my_design": str(low)})
    out = capsys.readouterr().out
    assert rc == 1 and "FAIL my_design_aero_heating leaves the band first" in out
    assert re.search(r"in (T_wall_max|T_leading_edge|T_wall_mean|delta_T_equivalent)", out), out


def test_shipped_aero_scenario_passes_the_session_fmu(fmu_path, capsys):
    assert xc.check_fmu(fmu_path, ["aero_heating"]) == 0
    assert "PASS aero_heating" in capsys.readouterr().out


# ---------------------------------------------------------------------------
# The aerodynamic reference against an independent integration
# ---------------------------------------------------------------------------


def test_aero_fields_agree_with_bdf_per_update():
    """held_fields (one Radau integration sampled at the update times) against BDF restarted
    at every update (no dense output) on the first 40 updates: within the stated error."""
    from hsvcs.model.coupling import ThermalCoupling

    scn = sc.SCENARIOS["aero_heating"]
    coupling = ThermalCoupling.of(sc.model_for(scn.parameters))
    th = coupling.thermal
    n = 40
    fields = sc.held_fields(coupling, scn, n, *sc.AERO_TOLERANCES[0])
    t, U = scn.input_table()
    cond = th.condition(*(U[0, sc.SIGNALS.index(k)] for k in ("mach", "q_inf", "a_inf", "alpha")))
    nc = th.n_cells
    jac = scipy.sparse.diags([np.ones(nc - 1), np.ones(nc), np.ones(nc - 1)], [-1, 0, 1])
    f = th.initial_state()
    meta = sc.package_scenarios()["aero_heating"].meta
    bound = meta["reference_error"]["T_wall_max"]  # the stated error, max abs [K]
    for k in range(n):
        sol = scipy.integrate.solve_ivp(
            lambda _t, y: th.rate(y, cond),
            (0.0, t[k + 1] - t[k]),
            f,
            method="BDF",
            rtol=1e-12,
            atol=1e-10,
            jac_sparsity=jac,
        )
        f = sol.y[:, -1]
        assert np.abs(f - fields[k + 1]).max() <= 2 * bound, k
    # the field heats: the leading edge most (a real change, not a constant)
    assert fields[n][0] - fields[0][0] > 1.0 and fields[n][0] > fields[n][nc // 2]


def test_set_damping_ratio_reaches_the_reference_model():
    """``--set damping_ratio=0.02``: the scenario carries it and its reference model has the
    modal damping 2 zeta omega_k of every cold mode of the undamped model (closed form);
    ``aero_theory`` is a string override like temperature_profile."""
    zeta = 0.02
    assert sc.parse_override(f"damping_ratio={zeta}") == ("damping_ratio", zeta)
    assert sc.parse_override("aero_theory=local") == ("aero_theory", "local")
    design = sc.Design.of("square", {"damping_ratio": zeta})
    (scn,) = sc.scenarios_for(design, templates=["pitch_step"])
    assert scn.parameters["damping_ratio"] == zeta and scn.design == design
    omega = sc.model_for({"config": "square"}).omega
    damped = sc.model_for(scn.parameters, scn.config_file)
    np.testing.assert_array_equal(np.diag(damped.structural_damping), 2 * zeta * np.abs(omega))


def test_a_scenario_with_overrides_is_the_carried_design():
    """A shipped scenario that overrides a parameter of the carried file (lpt_ascent:
    aero_theory = 'local' on the square plate) is that design: check-fmu's plan notes no
    "another design"; a carried file with another hash still is one."""
    meta = json.loads((sc.DATA_DIR / "lpt_ascent" / "scenario.json").read_text())
    assert meta["config"]["overrides"]  # the case this test is about
    square = sc.config_sha256(sc.Design("square").load_config())
    assert square != meta["config"]["sha256"]  # the override changes the hash
    info = {"heating": ["prescribed"], "configs": {"square": square}}
    what, _, note = xc.plan_run("lpt_ascent", meta, info)
    assert what == "run" and "another design" not in note
    other = {**info, "configs": {"square": "0" * 64}}
    assert "another design" in xc.plan_run("lpt_ascent", meta, other)[2]
