"""The import rules of the layers, and every package saying what it is for and may import.

* ``track_twin.core`` (physics) imports numpy, scipy and the standard library only, and nothing
  of the package outside ``track_twin.core``;
* the pure packages ``track_twin.field`` (measurements), ``track_twin.calibration`` and
  ``track_twin.assets`` — each checked as soon as it exists — import no ROS (rclpy, any
  ``*_msgs``, rosidl), no mcap and no matplotlib, and of the package only the core and each
  other;
* both hold when imported with those libraries made unimportable, not only in their source
  text (a lazy import inside a function is found by the source check, an import through another
  module by the run-time one);
* the scenario layer imports no ROS and no mcap (and none of nodes, bag, CLI), the bag package
  no matplotlib and of rclpy only its message serialisation (no node, no graph).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import track_twin

PKG = Path(track_twin.__file__).parent
STDLIB = set(sys.stdlib_module_names)
CORE_THIRD_PARTY = {"numpy", "scipy"}
PURE = ("field", "calibration", "assets")  # the last two: checked once they appear
FORBIDDEN_IN_PURE = {"rclpy", "mcap", "mcap_ros2", "matplotlib", "rosidl_runtime_py", "rosbag2_py"}


def _is_ros_message_package(root: str) -> bool:
    return root.endswith("_msgs") or root.endswith("_interfaces")


def _imports(path: Path) -> list[str]:
    """Absolute dotted names of every import in ``path`` (relative ones resolved)."""
    module = ".".join(path.relative_to(PKG.parent).with_suffix("").parts)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    package = package.removesuffix(".__init__")
    names = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                names.append(".".join(base + ([node.module] if node.module else [])))
            elif node.module:
                names.append(node.module)
    return names


def _sources(package: str) -> list[Path]:
    return sorted((PKG / package).rglob("*.py"))


def test_core_imports_only_numpy_scipy_stdlib_and_itself():
    files = _sources("core")
    assert len(files) >= 20
    for path in files:
        for name in _imports(path):
            root = name.split(".")[0]
            if root == "track_twin":
                assert name == "track_twin.core" or name.startswith("track_twin.core."), (
                    f"{path.relative_to(PKG)} imports {name} (outside the core)"
                )
            else:
                assert root in CORE_THIRD_PARTY | STDLIB, f"{path.relative_to(PKG)} imports {name}"


PRESENT_PURE = [p for p in PURE if (PKG / p / "__init__.py").exists()]


@pytest.mark.parametrize("package", PRESENT_PURE)
def test_pure_packages_import_no_ros_mcap_matplotlib(package):
    allowed_internal = ("track_twin.core",) + tuple(f"track_twin.{p}" for p in PURE)
    for path in _sources(package):
        for name in _imports(path):
            root = name.split(".")[0]
            where = path.relative_to(PKG)
            assert root not in FORBIDDEN_IN_PURE and not _is_ros_message_package(root), f"{where} imports {name}"
            if root == "track_twin":
                assert any(name == a or name.startswith(a + ".") for a in allowed_internal), (
                    f"{where} imports {name}: a pure package uses only the core and the other pure packages"
                )


@pytest.mark.parametrize("package, forbidden", [
    ("scenario", {"rclpy", "mcap", "mcap_ros2", "rosidl_runtime_py", "rosbag2_py"}),
    ("bag", {"rclpy", "matplotlib"}),  # rclpy.serialization (CDR of messages) is allowed
])
def test_scenario_and_bag_run_without_a_ros_graph(package, forbidden):
    for path in _sources(package):
        for name in _imports(path):
            root = name.split(".")[0]
            where = path.relative_to(PKG)
            if package == "bag" and name == "rclpy.serialization":
                continue
            assert root not in forbidden, f"{where} imports {name}"
            if package == "scenario":
                assert not _is_ros_message_package(root), f"{where} imports {name}"
                assert not name.startswith(("track_twin.nodes", "track_twin.cli", "track_twin.bag")), f"{where} imports {name}"


def test_field_is_checked():
    # the rule must bite on the one pure package that exists today
    assert "field" in PRESENT_PURE


BLOCKER = r"""
import importlib, importlib.abc, pkgutil, sys
BLOCKED = {"rclpy", "mcap", "mcap_ros2", "matplotlib", "rosidl_runtime_py", "rosbag2_py", "yaml"}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        root = name.split(".")[0]
        if root in BLOCKED or root.endswith("_msgs") or root.endswith("_interfaces"):
            raise ImportError(f"blocked: {name}")
        return None
sys.meta_path.insert(0, Block())
count = 0
for pkg_name in sys.argv[1:]:
    pkg = importlib.import_module(pkg_name)
    for m in pkgutil.walk_packages(pkg.__path__, pkg_name + "."):
        importlib.import_module(m.name)
        count += 1
print(count)
"""


def test_core_and_pure_packages_import_with_ros_mcap_yaml_matplotlib_absent():
    packages = ["track_twin.core"] + [f"track_twin.{p}" for p in PRESENT_PURE]
    proc = subprocess.run([sys.executable, "-c", BLOCKER, *packages], capture_output=True, text=True,
                          timeout=60, cwd=PKG.parent)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout.strip()) >= 20


def _packages() -> list[Path]:
    return sorted(p.parent for p in PKG.rglob("__init__.py"))


@pytest.mark.parametrize("package", _packages(), ids=lambda p: ".".join(p.relative_to(PKG.parent).parts))
def test_every_package_says_what_it_is_for_and_what_it_may_import(package):
    doc = ast.get_docstring(ast.parse((package / "__init__.py").read_text())) or ""
    assert len(doc.split()) >= 8, f"{package.relative_to(PKG.parent)}: no docstring saying what it is for"
    assert "may import" in doc.lower(), f"{package.relative_to(PKG.parent)}: the docstring must say what it may import"
