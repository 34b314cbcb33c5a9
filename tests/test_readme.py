"""README, CI and the CLI agree (what a newcomer types is what CI runs)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path


def _code_lines(root) -> list[str]:
    text = (root / "README.md").read_text()
    return [
        line.strip()
        for block in re.findall(r"```\n(.*?)```", text, re.S)
        for line in block.splitlines()
    ]


def test_ci_runs_readme_test_command(root):
    ci = [line.strip() for line in (root / ".ci" / "run").read_text().splitlines()]
    test_cmd = next(line for line in _code_lines(root) if "pytest" in line)
    tail = test_cmd.split("&&", 1)[1].strip()  # after creating the venv
    assert tail in ci


def test_cli_modes_json():
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "hsvcs.cli",
            "modes",
            "square",
            "--json",
            "--t-ref",
            "50",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    data = json.loads(out.stdout)
    assert set(data) == {"frequencies_hz", "mass_kg", "area_m2", "buckling_t_ref_k"}
    assert len(data["frequencies_hz"]) == 5
    assert data["frequencies_hz"][0] < 14.28  # heating softens the cold 14.28 Hz mode
    assert data["buckling_t_ref_k"] > 50


def test_cli_reports_bad_input_cleanly(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[planform]\ntaper = 1.5\n")
    out = subprocess.run(
        [sys.executable, "-m", "hsvcs.cli", "modes", str(bad)], capture_output=True, text=True
    )
    assert out.returncode == 2
    assert "planform.taper" in out.stderr and "1.5" in out.stderr and "allowed" in out.stderr


def test_cli_plots(tmp_path):
    from hsvcs.cli import main

    for argv in (
        ["plot", "planform", "square"],
        ["plot", "modes", "square", "--t-ref", "0", "100", "--count", "2"],
        ["plot", "frequencies", "square", "--n-temps", "4"],
        ["plot", "flutter", "taper_075", "--n-temps", "3"],
    ):
        out = tmp_path / f"{argv[1]}.png"
        assert main([*argv, "--out", str(out)]) == 0
        assert out.read_bytes()[:4] == b"\x89PNG"


_NOT_SOURCE = {"build", "dist", "out", "__pycache__"}  # .gitignore'd build products


def _section(text: str, title: str) -> str:
    """The Markdown section ``## title`` of ``text`` (up to the next ``## ``)."""
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start : end if end >= 0 else len(text)]


def test_readme_layout_names_every_subpackage_and_folder(root):
    """README's layout names every subpackage of hsvcs and every top-level folder, and
    lists the layers in their order (so that it stays true)."""
    layout = _section((root / "README.md").read_text(), "Layout")
    package = root / "fmu_src" / "hsvcs"
    subpackages = sorted(
        d.name for d in package.iterdir() if (d / "__init__.py").is_file() and d.name[0] != "_"
    )
    assert {"model", "analysis", "fmu", "native", "validation", "cli"} <= set(subpackages)
    for name in subpackages:
        assert f"  {name}/ " in layout, name
    folders = [
        d.name
        for d in root.iterdir()
        if d.is_dir()
        and d.name[0] not in "._"
        and d.name not in _NOT_SOURCE
        and not d.name.endswith(".egg-info")
    ]
    assert {"fmu_src", "examples", "models", "docs", "tests", "benchmarks"} <= set(folders)
    for name in folders:
        assert f"\n{name}/ " in layout or f"\n{name}/hsvcs/ " in layout, name
    order = ["model/", "analysis/", "fmu/", "native/", "validation/", "build.py", "cli/"]
    positions = [layout.index(f"  {name} ") for name in order]
    assert positions == sorted(positions), "the layers in README's layout are out of order"


def test_layout_doc_lists_every_module(root):
    """docs/layout.md names every module of the package (every .py file under
    fmu_src/hsvcs except _legacy/ and __init__.py) with its path in the package, once."""
    text = (root / "docs" / "layout.md").read_text()
    package = root / "fmu_src" / "hsvcs"
    modules = sorted(
        p.relative_to(package).as_posix()
        for p in package.rglob("*.py")
        if p.name != "__init__.py" and "_legacy" not in p.relative_to(package).parts
    )
    assert len(modules) > 40
    listed = re.findall(r"^- `([\w/]+\.py)`:", text, re.M)
    assert sorted(listed) == modules, set(modules) ^ set(listed)


# -- every command in README.md and docs/*.md parses ------------------------------------------


def _doc_files(root) -> list:
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def _strip_optional(line: str) -> tuple[str, list[str]]:
    """A synopsis line without its ``[...]`` groups (innermost first) and its ``# ...``
    comment, and the options named in the groups."""
    line = re.sub(r"\s+#\s.*$", "", line)
    optional: list[str] = []
    while True:
        m = re.search(r"\[([^\[\]]*)\]", line)
        if m is None:
            return line, optional
        optional += re.findall(r"(?<![\w-])--?[a-zA-Z][\w-]*", m[1])
        line = line[: m.start()] + line[m.end() :]


def _doc_commands(root) -> list[tuple[str, str]]:
    """(file name, line) of every ``hsvcs ...`` or ``python build_fmu.py ...`` command in a
    fenced code block of README.md or docs/*.md (``.venv/bin/`` prefixes dropped, lines
    joined by ``&&`` split)."""
    found = []
    for path in _doc_files(root):
        for block in re.findall(r"^```[^\n]*\n(.*?)^```", path.read_text(), re.S | re.M):
            for line in block.splitlines():
                for cmd in line.split("&&"):
                    cmd = re.sub(r"^(\.venv/bin/|\$ )", "", cmd.strip())
                    if cmd.startswith(("hsvcs ", "python build_fmu.py")):
                        found.append((path.name, cmd))
    return found


def _subparser(parser, name: str):
    import argparse

    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices[name]


def test_every_documented_command_parses(root):
    """Each command line shown in README.md and docs/ parses with the real parser
    (hsvcs.cli.build_parser; python build_fmu.py is hsvcs build-fmu), and every option
    named in a synopsis' [optional] part exists on that command."""
    import shlex

    from hsvcs.cli import build_parser

    commands = _doc_commands(root)
    files = {name for name, _ in commands}
    assert {"README.md", "analysis.md", "fmu.md", "native_fmu.md", "validation.md"} <= files
    parser = build_parser()
    for name, line in commands:
        text, optional = _strip_optional(line)
        argv = shlex.split(text)
        argv = ["build-fmu", *argv[2:]] if argv[0] == "python" else argv[1:]
        try:
            parser.parse_args(argv)
        except SystemExit as e:
            raise AssertionError(f"{name}: {line!r} does not parse (exit {e.code})") from None
        sub = _subparser(parser, argv[0])
        if argv[0] == "plot":
            sub = _subparser(sub, argv[1])
        for opt in optional:
            assert opt in sub._option_string_actions, f"{name}: {line!r}: no option {opt}"


def test_documented_command_check_can_fail(root):
    # the check above rejects a misspelled option and an unknown option in a synopsis
    from hsvcs.cli import build_parser

    parser = build_parser()
    try:
        parser.parse_args(["flutter", "square", "--tref", "50"])
    except SystemExit as e:
        assert e.code == 2
    else:
        raise AssertionError("a misspelled option parsed")
    text, optional = _strip_optional("hsvcs modes square [--t-ref K [--json]]  # a comment")
    assert text.split() == ["hsvcs", "modes", "square"] and optional == ["--json", "--t-ref"]


# -- README's Python snippets run ---------------------------------------------------------------


def _python_blocks(root) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", (root / "README.md").read_text(), re.S | re.M)


def test_readme_api_quick_start_runs(root, capsys):
    """README's first Python snippet runs as written (new import paths, no warning)."""
    import warnings

    from hsvcs.model.system import load_model

    code = _python_blocks(root)[0]
    assert "from hsvcs.model.system import load_model" in code
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # not even a PistonTheoryWarning (pyproject ignores it)
        exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    # frequencies, then the flutter point (kind, Mach, Hz), then the critical T_ref
    assert len(out) == 3 and out[1].split()[0] == "flutter"
    model = load_model("square")
    f = model.surface.frequencies_hz(100.0)
    assert 0.0 < f[0] < model.surface.frequencies_hz(0.0)[0]  # heating softens the plate
    assert 0.0 < float(out[2]) < model.buckling_t_ref  # flutter before buckling at Mach 12


def test_readme_fmu_quick_start_runs(root, fmu_path):
    """README's fmpy snippet runs as written, on the session's FMU: the pitch step at
    50 K is stable at Mach 12 (its flutter Mach is far above), lift follows the pitch."""
    code = _python_blocks(root)[1]
    assert code.count('"models/HSVControlSurface.fmu"') == 1
    env: dict = {}
    exec(
        compile(code.replace("models/HSVControlSurface.fmu", str(fmu_path)), "README", "exec"), env
    )
    res = env["res"]
    assert len(res) == 2001 and res["time"][-1] == 2.0
    assert (res["stability_margin"] > 0).all() and (res["lift"][1:] > 0).all()


# -- build-fmu --variables-doc, and --readme its deprecated spelling -----------------------------


def test_variables_doc_option_and_deprecated_readme_spelling(tmp_path, capsys, monkeypatch):
    """--variables-doc FILE rewrites the table between the markers (a 0.1 start marker
    too); --readme FILE does the same with a deprecation warning naming --variables-doc."""
    from hsvcs import build
    from hsvcs.cli import main

    fmu = tmp_path / "x.fmu"
    monkeypatch.setattr(build, "build", lambda dest: Path(dest).write_bytes(b"") or Path(dest))
    monkeypatch.setattr(build, "variables_table", lambda path: "| generated |")
    old = "<!-- fmu-variables:start (generated by python build_fmu.py --readme) -->"
    for option, start in (("--variables-doc", build.TABLE_START), ("--readme", old)):
        doc = tmp_path / f"{option[2:]}.md"
        doc.write_text(f"# head\n\n{start}\n| stale |\n{build.TABLE_END}\n\ntail\n")
        assert main(["build-fmu", "--dest", str(fmu), option, str(doc)]) == 0
        err = capsys.readouterr().err
        assert doc.read_text() == (
            f"# head\n\n{build.TABLE_START}\n| generated |\n{build.TABLE_END}\n\ntail\n"
        )
        deprecated = "--readme is deprecated" in err and "use --variables-doc" in err
        assert deprecated == (option == "--readme"), err
    assert main(["build-fmu", "--dest", str(fmu), "--readme", "a.md", "--variables-doc"]) == 2
    assert "not both" in capsys.readouterr().err
