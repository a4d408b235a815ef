"""The compiled stepping kernel is part of the build: a failed compile fails the build with the
compiler's message, a missing kernel fails the tests, and only an explicit
``TRACK_TWIN_NO_KERNEL=1`` builds and runs without it (the numpy loop)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from track_twin.core.passage import kernel_available
from track_twin.core.passage.kernel import NO_KERNEL_ENV, kernel_expected

ROOT = Path(__file__).resolve().parents[2]


def test_kernel_is_built_unless_switched_off():
    assert kernel_available() == kernel_expected(), (
        "the C kernel is not built (or stale): run `make setup`; TRACK_TWIN_NO_KERNEL=1 runs "
        "the numpy loop on purpose"
    )


PROBE = """
from track_twin.core.integrator import IntegrationConfig
from track_twin.core.passage import ConstantLoads, PassageConfig, kernel_available, run_passage
from track_twin.core.track import Track, TrackConfig
r = run_passage(Track(TrackConfig(length_m=12.0)), ConstantLoads([1e5]),
                passage=PassageConfig(speed_m_s=50.0, start_x_m=4.0, end_x_m=4.2, monitor_x_m=(), run_in_m=0.0),
                integration=IntegrationConfig(dt_s=2e-4))
print(kernel_available(), r.backend)
"""


def _probe(no_kernel: str | None) -> str:
    env = {k: v for k, v in os.environ.items() if k != NO_KERNEL_ENV}
    if no_kernel is not None:
        env[NO_KERNEL_ENV] = no_kernel
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def test_no_kernel_switch_runs_the_numpy_loop():
    assert _probe("1") == "False numpy"


def test_without_the_switch_the_kernel_runs():
    if not kernel_expected():
        return  # this whole run is on the numpy loop; the switch itself is tested above
    assert _probe(None) == "True c"
    assert _probe("0") == "True c"  # only "1" switches the kernel off


def _build(tmp_path: Path, no_kernel: bool) -> subprocess.CompletedProcess:
    """``setup.py build_ext`` of a copy of the tree with a C compiler that always fails."""
    src = tmp_path / "src"
    (src / "track_twin" / "core").mkdir(parents=True)
    shutil.copy(ROOT / "setup.py", src / "setup.py")
    shutil.copy(ROOT / "track_twin" / "core" / "_kernel.c", src / "track_twin" / "core" / "_kernel.c")
    cc = tmp_path / "broken-cc"
    cc.write_text("#!/bin/sh\necho 'broken-cc: error: this compiler refuses everything' >&2\nexit 1\n")
    cc.chmod(0o755)
    env = {k: v for k, v in os.environ.items() if k != NO_KERNEL_ENV}
    env.update(CC=str(cc), LDSHARED=f"{cc} -shared")
    if no_kernel:
        env[NO_KERNEL_ENV] = "1"
    return subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"], cwd=src, env=env,
                          capture_output=True, text=True, timeout=120)


def test_a_failed_compile_fails_the_build_with_the_compilers_message(tmp_path):
    proc = _build(tmp_path, no_kernel=False)
    assert proc.returncode != 0
    assert "broken-cc: error: this compiler refuses everything" in proc.stdout + proc.stderr


def test_no_kernel_switch_builds_without_a_compiler(tmp_path):
    proc = _build(tmp_path, no_kernel=True)
    assert proc.returncode == 0, proc.stderr
    assert not list((tmp_path / "src" / "track_twin" / "core").glob("_kernel*.so"))
