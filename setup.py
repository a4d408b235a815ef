"""track_twin: ament_python package, also installable with pip.

The C extension ``track_twin.core._kernel`` holds the HHT-alpha stepping loop of the coupled
vehicle/track passage (the hot path) and the residual, banded solve and contact Newton of the
3D passage's step.  It needs only a C compiler, and a failed build fails the
install with the compiler's message.  ``TRACK_TWIN_NO_KERNEL=1`` builds without it on purpose;
the package then runs the identical numpy/scipy loop (slower), which the tests hold to the
kernel wherever the kernel is built.
"""

import os
import platform
from glob import glob

from setuptools import Extension, find_packages, setup


def _kernel_flags():
    """-O3 everywhere; AVX2/FMA code where this CPU has them (the kernel is always compiled on
    the machine that runs it).  Multiply-adds are contracted (the numpy reference agrees to
    ~1e-14 relative, which the tests check)."""
    flags = ["-O3", "-std=c99", "-ffp-contract=fast"]
    try:
        cpu = open("/proc/cpuinfo").read()
    except OSError:
        cpu = ""
    if platform.machine() in ("x86_64", "AMD64") and all(f" {f}" in cpu for f in ("avx2", "fma")):
        flags.append("-march=x86-64-v3")
    return flags


def _ext_modules():
    """The kernel extension, not optional: a compiler error stops the build.  None with
    TRACK_TWIN_NO_KERNEL=1 (the numpy loop is then used, see track_twin.core.passage.kernel)."""
    if os.environ.get("TRACK_TWIN_NO_KERNEL") == "1":
        return []
    return [
        Extension(
            "track_twin.core._kernel",
            sources=["track_twin/core/_kernel.c"],
            extra_compile_args=_kernel_flags(),
        )
    ]


package_name = "track_twin"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["tests", "tests.*"]),
    package_data={package_name: ["data/*.yaml", "data/*.csv", "data/*.xml", "data/*/*.yaml", "data/*/*.csv", "data/schemas/*.json",
                                  "live/web/*.html"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.json")),
    ],
    ext_modules=_ext_modules(),
    python_requires=">=3.10",
    install_requires=["numpy", "scipy", "PyYAML", "matplotlib", "mcap"],
    extras_require={
        "test": ["pytest", "hypothesis", "rosbags", "mcap-ros2-support", "pymcap-cli", "websockets"],
        # the live bridge (track-twin run --live, live_bridge): the Foxglove WebSocket server
        "live": ["foxglove-sdk>=0.30"],
        # track-twin line predict --dask / --scheduler: sections on a Dask cluster
        "cluster": ["dask>=2024.1", "distributed>=2024.1"],
        # track-twin export --to ifc: section.ifc (IFC 4.3)
        "ifc": ["ifcopenshell>=0.8"],
    },
    zip_safe=False,
    maintainer="track_twin developers",
    maintainer_email="track-twin@example.invalid",
    description="Digital twin of a ballasted high-speed railway track section (ROS 2)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "track-twin = track_twin.cli:main",
            "settlement_accumulator = track_twin.nodes.settlement_accumulator:main",
            "train_passage = track_twin.nodes.train_passage:main",
            "track_response = track_twin.nodes.track_response:main",
            "irregularity_monitor = track_twin.nodes.irregularity_monitor:main",
            "recorder = track_twin.nodes.recorder:main",
            "player = track_twin.nodes.player:main",
            "comparison = track_twin.nodes.comparison:main",
            "live_bridge = track_twin.live.bridge:main",
        ],
    },
)
