"""How a ROS 2 workspace finds the twin's two packages, with the real colcon crawl.

The repository root is the ``track_twin`` ament_python package and holds the interface package
``track_twin_msgs`` in ``msg_defs/``.  colcon's recursive crawl stops descending at the first
directory it identifies as a package, so a plain ``colcon build`` in a workspace finds
``track_twin`` only; naming both base paths finds both, in dependency order.  The README and
docs/ros.md give that command; this test holds it.  colcon runs from its own venv, which
``make test`` creates (``.venv/colcon``).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
COLCON = Path(sys.prefix) / "colcon" / "bin" / "colcon"

pytestmark = pytest.mark.skipif(not COLCON.exists(), reason=f"colcon is not installed at {COLCON} (make test installs it)")


def _list(ws: Path, *args: str) -> list[tuple[str, str]]:
    out = subprocess.run([str(COLCON), "list", "--topological-order", *args], cwd=ws, capture_output=True,
                         text=True, timeout=60, check=True).stdout
    return [tuple(line.split("\t")[:2]) for line in out.splitlines() if line.strip()]


@pytest.fixture
def workspace(tmp_path) -> Path:
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "track_twin").symlink_to(ROOT, target_is_directory=True)
    return tmp_path


def test_both_packages_are_found_with_the_documented_base_paths(workspace):
    found = _list(workspace, "--base-paths", "src/track_twin", "src/track_twin/msg_defs")
    # the interfaces first: track_twin depends on track_twin_msgs (package.xml)
    assert found == [("track_twin_msgs", "src/track_twin/msg_defs"), ("track_twin", "src/track_twin")]


def test_the_default_crawl_stops_at_the_repository_root(workspace):
    # what a user gets without the base paths: the reason the docs name them
    assert [name for name, _ in _list(workspace)] == ["track_twin"]


def test_the_documented_command_is_the_one_in_the_docs():
    cmd = "colcon build --base-paths src/track_twin src/track_twin/msg_defs"
    assert cmd in (ROOT / "README.md").read_text()
    assert cmd in (ROOT / "docs" / "ros.md").read_text()
