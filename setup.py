"""ament_python package seal_rig.

Builds with colcon on a ROS 2 Jazzy install and with pip anywhere.
"""

from glob import glob

from setuptools import find_packages, setup

package_name = "seal_rig"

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
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.json")),
        ("share/" + package_name + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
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
    zip_safe=True,
    maintainer="seal_rig developers",
    maintainer_email="dev@seal-rig.local",
    description="Simulated instrumented mechanical face seal test rig (ROS 2)",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "seal-rig = seal_sim_pkg.app.cli:console_main",
            "simulator = seal_sim_pkg.ros.simulator_node:main",
            "monitor = seal_monitor_pkg.ros.monitor_node:main",
            "recorder = seal_sim_pkg.ros.recorder_node:main",
            "view = seal_sim_pkg.ros.view_node:main",
        ],
        # the seal_rig_scenario fixture for users' own alarm-consumer tests
        "pytest11": ["seal_rig = seal_sim_pkg.testing.plugin"],
    },
)
