"""Start-up cost of the command line: what a call imports before its verb runs.

Every call builds the parser of every verb, so a verb module's top level must stay light; and
the prediction path (``track-twin predict``/``run``, every twin node) must not pull in the
heavy optional modules (matplotlib only when figures are written; scipy.signal only for the PSD
check).  Each check runs in a fresh interpreter, so the other tests' imports do not hide one.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

PAPER = str(Path(__file__).resolve().parents[2] / "config" / "paper.yaml")
HEAVY = ("matplotlib", "scipy.signal", "scipy.stats", "rclpy")


def _imported(code: str) -> set[str]:
    probe = f"{code}\nimport sys\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return set(out.stdout.split())


def test_parser_of_every_verb_imports_nothing_heavy():
    assert _imported("from track_twin.cli import build_parser; build_parser()") == set()


@pytest.mark.parametrize("sample_config", [None, PAPER])
def test_prediction_set_up_imports_no_figures_and_no_signal(sample_config):
    arg = "None" if sample_config is None else repr(sample_config)
    code = ("from track_twin.scenario.config import load_config; from track_twin.scenario.prediction import build_prediction; "
            f"s = build_prediction(load_config({arg})); s.base.quality")
    assert _imported(code) == set()
