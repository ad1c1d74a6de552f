"""ament_python package seal_rig.

Builds with colcon on a ROS 2 Jazzy install and with pip anywhere. The build compiles the numba
kernels into the built package's cache (``seal_sim_pkg/core/__pycache__``), so an install's
first start loads them instead of compiling for tens of seconds (docs/performance.md);
``SEAL_RIG_PRECOMPILE=0`` skips that.
"""

import os
import shutil
import subprocess
import sys
from glob import glob

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

package_name = "seal_rig"

#: run in the built tree by a fresh interpreter; exit code 3: numba & co. are not importable
_PRECOMPILE = """
import sys
sys.path.insert(0, sys.argv[1])
try:
    import numba, numpy, scipy, yaml  # noqa: F401
except ImportError as exc:
    print(f"seal_rig: kernels not precompiled ({exc})", file=sys.stderr)
    sys.exit(3)
from seal_sim_pkg.core.precompile import main
sys.exit(main())
"""


class BuildPyPrecompiled(build_py):
    """build_py, then the numba kernels compiled into the built package's cache."""

    def run(self):
        """Build the package as build_py does, then compile its kernels there."""
        super().run()
        if self.editable_mode:
            return  # an editable install compiles into the source tree's cache on first use
        build_lib = os.path.abspath(self.build_lib)
        if os.environ.get("SEAL_RIG_PRECOMPILE", "1") == "0":  # none shipped, not a stale one
            pattern = os.path.join(build_lib, "seal_sim_pkg", "core", "__pycache__", "*.nb[ic]")
            for name in glob(pattern):
                os.remove(name)
            return
        # a cache the source tree already holds (a developer's runs): numba checks each entry
        # against the kernels' source and the CPU, so what is stale is compiled afresh
        here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "seal_sim_pkg", "core")
        cache = os.path.join(build_lib, "seal_sim_pkg", "core", "__pycache__")
        for name in glob(os.path.join(here, "__pycache__", "kernels.*.nb[ic]")):
            os.makedirs(cache, exist_ok=True)
            shutil.copy2(name, cache)
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # the tree's own
        cmd = [sys.executable, "-c", _PRECOMPILE, build_lib]
        # pip builds in an isolated environment that hides the target's site-packages (numba):
        # then the same interpreter in isolated mode (-I) sees them again
        for attempt in (cmd, [sys.executable, "-I", *cmd[1:]]):
            if subprocess.run(attempt, env=env, check=False).returncode != 3:
                break


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(
        include=["seal_sim_pkg", "seal_sim_pkg.*", "seal_monitor_pkg", "seal_monitor_pkg.*"]
    ),
    package_data={"seal_sim_pkg": ["py.typed"], "seal_monitor_pkg": ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        (
            "share/" + package_name + "/config",
            glob("config/*.yaml") + glob("config/*.json") + glob("config/*.xml"),
        ),
        ("share/" + package_name + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.*")),
    ],
    # The ROS 2 client libraries come from the ROS install (or, on machines without one,
    # from requirements-ros.txt); they are deliberately not listed here.
    install_requires=[
        "numpy>=1.24",
        "scipy>=1.10",
        "numba>=0.58",
        "matplotlib>=3.6",
        "PyYAML>=6",
        "rosbags>=0.10",
    ],
    # seal-rig sweep (design sweeps on Dask, records in Parquet): pip install seal_rig[sweep]
    # seal-rig view and the reports' recording.rrd (Rerun): pip install seal_rig[view]; the rig
    # runs without it. One minor release: Rerun's API and .rrd format change between them.
    extras_require={
        "sweep": ["dask>=2024.1", "distributed>=2024.1", "pyarrow>=14"],
        "view": ["rerun-sdk~=0.47.0"],
    },
    cmdclass={"build_py": BuildPyPrecompiled},
    zip_safe=False,  # numba loads its cache from real files beside the kernels
    maintainer="seal_rig developers",
    maintainer_email="dev@seal-rig.local",
    description="Simulated instrumented mechanical face seal test rig (ROS 2)",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "seal-rig = seal_sim_pkg.app.cli:console_main",
            # the nodes: each takes the stop signals before importing its module (ros/entry.py)
            "simulator = seal_sim_pkg.ros.entry:simulator",
            "monitor = seal_sim_pkg.ros.entry:monitor",
            "recorder = seal_sim_pkg.ros.entry:recorder",
            # the live view (a viewer, not a rig node: it handles its own stop signals)
            "view = seal_sim_pkg.ros.view_node:main",
        ],
        # the seal_rig_scenario fixture for users' own alarm-consumer tests
        "pytest11": ["seal_rig = seal_sim_pkg.testing.plugin"],
    },
)
