"""CLI helpers: bounded flags and output paths checked before the computation."""

from __future__ import annotations

import argparse
import os

import pytest

from track_twin.cli.api import check_output_dir, check_output_file, number
from track_twin.core.errors import InputError


def test_number_states_the_range():
    t = number(0.0, 0.1, unit="s", lo_open=True)
    assert t("1e-4") == 1e-4
    for bad, words in (("0", "must be in (0, 0.1] s, got 0"), ("nan", "got nan"), ("inf", "got inf"),
                       ("x", "must be a number in (0, 0.1] s, got 'x'")):
        with pytest.raises(argparse.ArgumentTypeError, match=words.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[").replace("]", r"\]")):
            t(bad)
    n = number(3, 20000, integer=True)
    assert n("4e2") == 400 and isinstance(n("4e2"), int)
    with pytest.raises(argparse.ArgumentTypeError, match="whole number"):
        n("3.5")
    assert "4294967295" in str(pytest.raises(argparse.ArgumentTypeError, number(0, 2**32 - 1, integer=True), "-1").value)


def test_output_file_checks(tmp_path):
    ext = (".png",)
    assert check_output_file(str(tmp_path / "a.png"), flag="--plot", extensions=ext) == tmp_path / "a.png"
    assert check_output_file(None, flag="--plot") is None
    cases = [
        (str(tmp_path), "is a directory"),
        (str(tmp_path / "a.xyz"), "extension '.xyz'"),
        (str(tmp_path / "a"), "no extension"),
        (str(tmp_path / "no" / "a.png"), "does not exist"),
    ]
    (tmp_path / "f").write_text("")
    cases.append((str(tmp_path / "f" / "a.png"), "is not a directory"))
    for path, words in cases:
        with pytest.raises(InputError, match=words):
            check_output_file(path, flag="--plot", extensions=ext)
    # parents are created later when allowed
    assert check_output_file(str(tmp_path / "x" / "y" / "a.csv"), flag="--out", create_parents=True)
    assert not (tmp_path / "x").exists() and os.listdir(tmp_path) == ["f"]  # the probe left nothing


def test_output_dir_checks(tmp_path):
    (tmp_path / "f").write_text("")
    assert check_output_dir(str(tmp_path / "new" / "dir"), flag="--out") == tmp_path / "new" / "dir"
    with pytest.raises(InputError, match="is a file; give a directory"):
        check_output_dir(str(tmp_path / "f"), flag="--out")
    with pytest.raises(InputError, match="is a file, not a directory"):
        check_output_dir(str(tmp_path / "f" / "sub"), flag="--out")


def test_unwritable_directory_is_refused(tmp_path):
    if os.geteuid() == 0:  # root ignores modes: a file system that refuses creation
        target = "/proc/track_twin.png"
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        target = str(ro / "a.png")
    with pytest.raises(InputError, match="cannot write into"):
        check_output_file(target, flag="--plot", extensions=(".png",))
