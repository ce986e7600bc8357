"""The layout's rules: the bundled core imports only stdlib/numpy/itself; layers flow one way.

Imports are read from the source with :mod:`ast` (every ``import`` statement,
also inside functions), so a lazy import cannot slip past.
"""

import ast
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "pdo_fmu"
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
