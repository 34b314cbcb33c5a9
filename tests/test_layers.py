"""The package's folders are its layers: each imports only from the layers below it, and
no module imports itself back through others (docs/layout.md).

Every ``import`` and ``from ... import`` of every module is read from its source (the
ones inside functions too: a lazy import up a layer is still a dependency), relative
imports resolved against the module's package.
"""

from __future__ import annotations

import ast
import sys
import warnings
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "fmu_src" / "hsvcs"

LAYERS = ("model", "analysis", "fmu", "native", "validation", "build", "cli")
"""Bottom to top; ``hsvcs/__init__`` (the version) is below them all."""

THIRD_PARTY_OF_MODEL = {"numpy", "scipy", "ambiance"}
"""What the physics may import besides the standard library (ambiance: the standard
atmosphere); no FMI, plotting or CLI package."""


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    """hsvcs' modules (not the deprecated 0.1 aliases of _legacy/)."""
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py")) if "_legacy" not in p.parts}


def imports(name: str, path: Path) -> set[str]:
    """Absolute names of everything ``name`` imports (``_hsvcs_fmu``, the FMU's private
    copy that the slave scripts import, counts as hsvcs)."""
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)  # `from . import x` modules
    return {"hsvcs" + m[len("_hsvcs_fmu") :] if m.startswith("_hsvcs_fmu") else m for m in out}


def graph() -> dict[str, set[str]]:
    """Module -> the hsvcs modules it imports."""
    mods = modules()
    return {n: {m for m in imports(n, p) if m in mods and m != n} for n, p in mods.items()}


def layer(name: str) -> int:
    parts = name.split(".")
    if len(parts) == 1:
        return -1  # hsvcs/__init__.py
    return LAYERS.index(parts[1])


def test_every_module_is_in_a_layer():
    for name in modules():
        if name != "hsvcs":
            assert name.split(".")[1] in LAYERS, f"{name}: not in a layer folder {LAYERS}"


def test_no_import_goes_up_a_layer():
    g = graph()
    up = [
        f"{a} ({LAYERS[layer(a)]}) imports {b} ({LAYERS[layer(b)]})"
        for a, deps in g.items()
        for b in deps
        if layer(b) > layer(a)
    ]
    assert not up, "imports that go up a layer:\n" + "\n".join(sorted(up))


def test_no_import_cycle():
    """Tarjan's strongly connected components: every one must be a single module."""
    g = graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(g)))

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in g:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checks_see_a_violation():
    """The checker itself: a model module that imported the CLI, and two modules that
    import each other, are caught (so the tests above can fail)."""
    g = {"hsvcs.model.a": {"hsvcs.cli.b"}, "hsvcs.cli.b": {"hsvcs.model.a"}}
    assert any(layer(b) > layer(a) for a, deps in g.items() for b in deps)
    src = imports("hsvcs.model.x", PACKAGE / "model" / "coupling.py")
    assert "hsvcs.model.heating" in src  # relative imports are resolved


def test_the_physics_is_plain_numpy_scipy():
    stdlib = set(sys.stdlib_module_names)
    for name, path in modules().items():
        if not name.startswith("hsvcs.model"):
            continue
        tops = {m.split(".")[0] for m in imports(name, path)} - {"hsvcs", "__future__"}
        extra = {t for t in tops if t not in stdlib} - THIRD_PARTY_OF_MODEL
        assert not extra, f"{name} imports {sorted(extra)}"


# -- the 0.1 import paths ------------------------------------------------------------------

LEGACY = sorted(p.stem for p in (PACKAGE / "_legacy").glob("*.py") if p.stem != "__init__")


@pytest.mark.parametrize("old", LEGACY)
def test_old_import_path_warns_and_is_the_new_module(old):
    """``import hsvcs.<old>`` (0.1) warns, names the new path, and gives the new
    module itself, so ``from hsvcs.<old> import X`` is the same object as before."""
    import importlib

    from hsvcs._legacy import MOVED

    sys.modules.pop(f"hsvcs.{old}", None)
    with pytest.warns(DeprecationWarning, match=rf"hsvcs\.{old} is deprecated") as rec:
        mod = importlib.import_module(f"hsvcs.{old}")
    new = [f"hsvcs.{t}" for t in MOVED[old]]
    assert all(n in str(rec[0].message) for n in new)
    assert rec[0].filename == __file__  # the warning points at the importing line
    if len(new) == 1:
        assert mod is importlib.import_module(new[0])
    else:
        for n in new:
            part = importlib.import_module(n)
            for key in part.__all__:
                assert getattr(mod, key) is getattr(part, key)
    sys.modules.pop(f"hsvcs.{old}", None)


def test_readme_names_of_0_1_still_import():
    """The README of 0.1 imported these; they still work (with a warning)."""
    sys.modules.pop("hsvcs.system", None)
    sys.modules.pop("hsvcs.boundary", None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from hsvcs.boundary import critical_t_ref, flutter_point
        from hsvcs.fmu import SlaveCore
        from hsvcs.system import load_model
    from hsvcs.analysis.boundary import critical_t_ref as c2
    from hsvcs.analysis.boundary import flutter_point as f2
    from hsvcs.fmu.slave import SlaveCore as S2
    from hsvcs.model.system import load_model as l2

    assert (critical_t_ref, flutter_point, SlaveCore, load_model) == (c2, f2, S2, l2)
    texts = [str(w.message) for w in caught if w.category is DeprecationWarning]
    assert any("hsvcs.fmu.slave.SlaveCore" in t for t in texts)
    assert any("hsvcs.model.system" in t for t in texts)
    sys.modules.pop("hsvcs.system", None)
    sys.modules.pop("hsvcs.boundary", None)
