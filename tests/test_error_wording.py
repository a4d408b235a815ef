"""Library errors are worded in the library's terms (config keys, argument names), never with a
command-line option: the same error reaches a ROS node's log or a Python caller, where no
``--flag`` exists.  The CLI adds its option names itself (:func:`track_twin.cli.with_flags`)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from track_twin.cli import with_flags

ROOT = Path(__file__).resolve().parents[1] / "track_twin"
FLAG = re.compile(r"(?<![\w-])--[a-z]")


def _raised_texts(path: Path):
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
            for sub in ast.walk(node.exc):
                if isinstance(sub, ast.Constant) and isinstance(sub.value, str):
                    yield node.lineno, sub.value


def test_library_errors_name_no_command_line_option():
    found = [f"{p.relative_to(ROOT.parent)}:{line}: {text!r}"
             for pkg in ("core", "field", "scenario") for p in sorted((ROOT / pkg).rglob("*.py"))
             for line, text in _raised_texts(p) if FLAG.search(text)]
    assert not found, "\n".join(found)


def test_the_scan_sees_a_flag_in_a_raise(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text('def f(x):\n    raise ValueError(f"--speed-kmh must be > 0, got {x}")\n')
    assert [t for _, t in _raised_texts(bad) if FLAG.search(t)] == ["--speed-kmh must be > 0, got "]


def test_the_cli_adds_the_options_its_verb_has():
    text = "`measured.from_km` and `measured.to_km` go together"
    assert with_flags(text, {"--from-km", "--to-km"}) == \
        "`measured.from_km` (--from-km) and `measured.to_km` (--to-km) go together"
    assert with_flags(text, {"--json"}) == text  # a verb without the option: the key alone
