"""The physics core imports numpy, scipy and the standard library only."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import track_twin.core

CORE = Path(track_twin.core.__file__).parent
ALLOWED_THIRD_PARTY = {"numpy", "scipy"}
STDLIB = set(sys.stdlib_module_names)


def _imported_roots(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def test_core_sources_import_only_numpy_scipy_stdlib():
    files = sorted(CORE.glob("*.py"))
    assert len(files) >= 10
    for path in files:
        bad = _imported_roots(path) - ALLOWED_THIRD_PARTY - STDLIB - {"track_twin"}
        assert not bad, f"{path.name} imports {sorted(bad)}"
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 2:
                raise AssertionError(f"{path.name} imports from outside core ({node.module})")


BLOCKER = r"""
import importlib.abc, sys, pkgutil, importlib
BLOCKED = {"rclpy", "mcap", "mcap_ros2", "yaml", "matplotlib", "rosidl_runtime_py", "track_twin_msgs"}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"blocked: {name}")
        return None
sys.meta_path.insert(0, Block())
import track_twin.core as core
names = [m.name for m in pkgutil.iter_modules(core.__path__) if not m.name.startswith("_")]
for n in names:
    importlib.import_module("track_twin.core." + n)
print(len(names))
"""


def test_core_imports_with_ros_mcap_yaml_absent():
    proc = subprocess.run([sys.executable, "-c", BLOCKER], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout.strip()) >= 10
