"""The layout's rules: the bundled core imports only stdlib/numpy/itself; layers flow one way;
no import circle anywhere in the package; no layer imports the package ``__init__``.

Imports are read from the source with :mod:`ast` (every ``import`` statement,
also inside functions), so a lazy import cannot slip past.
"""

import ast
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[2] / "pdo_fmu"
#: Layer → the pdo_fmu layers it may import (besides itself).
ALLOWED = {
    "core": set(),
    "physics": {"core"},
    "fmi": {"core", "physics"},
    "studies": {"core", "physics", "fmi"},
}


def _imports(path: Path) -> list[tuple[str, int]]:
    """(absolute module, level) of every import in ``path``; level > 0 for relative ones."""
    tree = ast.parse(path.read_text(), str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, 0) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            out.append((node.module or "", node.level))
    return out


def _resolve(path: Path, module: str, level: int) -> str:
    if level == 0:
        return module
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    base = parts[:-level]
    return ".".join(base + ([module] if module else []))


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: Path = PKG) -> dict[str, set[str]]:
    """Module → the modules of the package ``root`` it imports, from every ``.py`` below it.

    Every import statement counts, also inside functions (a lazy import closes a circle
    as well, only later). ``from . import a`` names the module ``a`` where there is one,
    else the package ``__init__``. A module that calls ``import_module`` is taken to load
    every module its string constants name (``".fmi.master"`` relative to itself: the
    lazy public names of the package ``__init__``).
    """
    files = sorted(root.rglob("*.py"))
    modules = {_module_name(f, root): f for f in files}

    def resolve(path: Path, module: str, level: int) -> str:
        if level == 0:
            return module
        parts = list(path.relative_to(root.parent).with_suffix("").parts)[:-level]
        return ".".join(parts + ([module] if module else []))

    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        edges = graph[name]
        dynamic = False
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    parts = alias.name.split(".")
                    for k in range(len(parts), 0, -1):  # the module itself, else its package
                        if ".".join(parts[:k]) in modules:
                            edges.add(".".join(parts[:k]))
                            break
            elif isinstance(node, ast.ImportFrom):
                base = resolve(path, node.module or "", node.level)
                subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules]
                edges.update(subs)
                if base in modules and len(subs) < len(node.names):
                    edges.add(base)
            elif isinstance(node, ast.Call):
                func = node.func
                called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
                dynamic = dynamic or called == "import_module"
        if dynamic:
            for node in ast.walk(tree):
                if isinstance(node, ast.Constant) and isinstance(node.value, str):
                    text = node.value
                    target = name + text if text.startswith(".") else text
                    if target in modules:
                        edges.add(target)
        edges.discard(name)
    return graph


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import circles of ``graph``: its strongly connected components of more than one
    module (Tarjan), each sorted, largest first."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(circles, key=lambda c: (-len(c), c))


def _circle_text(graph: dict[str, set[str]], circle: list[str]) -> str:
    inside = set(circle)
    return "; ".join(f"{a} -> {', '.join(sorted(graph[a] & inside))}" for a in circle)


def _layer_files(layer: str) -> list[Path]:
    return sorted((PKG / layer).glob("*.py"))


def _core_violations(path: Path) -> list[str]:
    """Imports of ``path`` that a core module must not make."""
    bad = []
    for module, level in _imports(path):
        if level:  # relative: stays inside pdo_fmu; only core/ itself is allowed
            name = _resolve(path, module, level) if path.is_relative_to(PKG) else module
            if path.is_relative_to(PKG) and not name.startswith("pdo_fmu.core"):
                bad.append(name)
            continue
        top = module.split(".")[0]
        if module.startswith("pdo_fmu"):
            if not module.startswith("pdo_fmu.core"):
                bad.append(module)
        elif top != "numpy" and top not in sys.stdlib_module_names:
            bad.append(module)
    return bad


@pytest.mark.parametrize("path", _layer_files("core"), ids=lambda p: p.name)
def test_core_imports_only_stdlib_numpy_and_itself(path):
    assert _core_violations(path) == [], (
        f"{path.name}: core/ may import only the standard library, numpy and itself "
        "(it is bundled into the FMUs)")


def test_the_core_rule_catches_a_lazy_import(tmp_path):
    mod = tmp_path / "mod.py"
    mod.write_text("import math\nimport numpy as np\n\ndef late():\n    import scipy.linalg\n"
                   "    from pythonfmu import Fmi2Slave\n    from pdo_fmu.physics import params\n")
    assert _core_violations(mod) == ["scipy.linalg", "pythonfmu", "pdo_fmu.physics"]


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layers_import_only_the_layers_below(layer):
    for path in _layer_files(layer):
        for module, level in _imports(path):
            name = _resolve(path, module, level)
            if name.startswith("pdo_fmu.") and name.count(".") >= 1:
                other = name.split(".")[1]
                if other in ALLOWED and other != layer:
                    assert other in ALLOWED[layer], f"{layer}/{path.name} imports {name}"
                assert other != "cli", f"{layer}/{path.name} imports the CLI"


def test_no_import_circle_in_the_package():
    graph = import_graph()
    assert "pdo_fmu.fmi.master" in graph["pdo_fmu"]  # the lazy public names are read
    circles = import_circles(graph)
    assert circles == [], "import circles: " + " | ".join(
        _circle_text(graph, c) for c in circles)


def test_the_circle_rule_catches_a_lazy_circle_and_the_init(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from importlib import import_module\n"
                                     "_LAZY = {'thing': '.sub.b'}\n"
                                     "def get(n):\n    return import_module(_LAZY[n], __name__)\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("import math\nfrom . import b\n")
    (pkg / "sub" / "b.py").write_text("def late():\n    from .a import x\n")
    (pkg / "sub" / "c.py").write_text("from .. import __version__\nfrom .a import y\n")
    (pkg / "d.py").write_text("from .sub import c\n")
    graph = import_graph(pkg)
    assert graph == {"pkg": {"pkg.sub.b"}, "pkg.sub": set(), "pkg.sub.a": {"pkg.sub.b"},
                     "pkg.sub.b": {"pkg.sub.a"}, "pkg.sub.c": {"pkg", "pkg.sub.a"},
                     "pkg.d": {"pkg.sub.c"}}
    assert import_circles(graph) == [["pkg.sub.a", "pkg.sub.b"]]
    (pkg / "sub" / "b.py").write_text("from .c import z\n")  # now through the package __init__
    assert import_circles(import_graph(pkg)) == [["pkg", "pkg.sub.a", "pkg.sub.b", "pkg.sub.c"]]


def test_no_layer_imports_the_package_init():
    # the package __init__ imports the layers (the FMI side and the studies lazily): a
    # layer that imported it (e.g. for __version__, which is in pdo_fmu/_version.py)
    # would close a circle
    graph = import_graph()
    offenders = sorted(m for m, targets in graph.items() if "pdo_fmu" in targets)
    assert offenders == []


def test_the_whole_core_folder_is_bundled():
    from pdo_fmu.fmi.build_pythonfmu import core_sources

    bundled = set(core_sources())
    on_disk = {p.name for p in _layer_files("core")}
    assert on_disk <= bundled and "slave.py" in bundled


def test_public_names_import_from_the_package():
    # `from pdo_fmu import NAME` works for every public name (the FMI side and the
    # studies lazily), and plain `import pdo_fmu` does not load fmpy or matplotlib
    import subprocess

    code = ("import sys, pdo_fmu; assert 'fmpy' not in sys.modules and 'matplotlib' not in "
            "sys.modules, 'eager import'; [getattr(pdo_fmu, n) for n in pdo_fmu.__all__]; "
            "from pdo_fmu import sweep, verify, build_fmus, cosimulate, steady_amplitude")
    subprocess.run([sys.executable, "-c", code], check=True)
    import pdo_fmu

    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        pdo_fmu.nothing  # noqa: B018 - the attribute access is the test
