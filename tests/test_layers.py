"""The layer contracts: import-linter passes, and the core imports no Qt and no OpenGL."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_import_linter_contracts_hold():
    # The contracts live in pyproject.toml ([tool.importlinter]); CI runs the same check.
    exe = Path(sys.executable).parent / "lint-imports"  # a test dependency: never skipped
    result = subprocess.run(
        [str(exe), "--no-cache"], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert " 0 broken" in result.stdout
    for contract in ("No import cycles anywhere", "Feet know nothing of editing"):
        assert f"{contract}" in result.stdout


def test_core_imports_no_gui_modules():
    code = textwrap.dedent(
        """
        import importlib, pkgutil, sys
        import eqapp.core
        names = ["eqapp.core"]
        for info in pkgutil.walk_packages(eqapp.core.__path__, "eqapp.core."):
            importlib.import_module(info.name)
            names.append(info.name)
        banned = ("PySide6", "shiboken6", "pyqtgraph", "moderngl", "OpenGL", "psygnal.qt")
        bad = sorted(m for m in sys.modules if m.startswith(banned))
        print(" ".join(names))
        print(",".join(bad))
        """
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    names, bad = [*result.stdout.splitlines(), "", ""][:2]
    core = REPO / "eqapp" / "core"
    expected = {
        "eqapp."
        + ".".join(f.relative_to(core.parent).with_suffix("").parts).replace(".__init__", "")
        for f in core.rglob("*.py")
    }
    assert set(names.split()) == expected  # every module of the core was imported
    assert bad == "", f"the core pulled in {bad}"
