"""ament_python package for pitchstab_ros (installs with colcon or with pip)."""

from glob import glob
from pathlib import Path

from setuptools import Extension, find_packages, setup

package_name = "pitchstab_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench", "bench.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/vehicles", glob("config/vehicles/*.yaml")),
        ("share/" + package_name + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + package_name + "/config/foxglove", glob("config/foxglove/*.json")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.xml")),
    ]
    + [
        # The sample flight bags (rosbag2 directories), so installed users can replay them too.
        ("share/" + package_name + "/" + str(d), sorted(str(f) for f in d.iterdir() if f.is_file()))
        for d in sorted(Path("bags").glob("*/"))
        if d.is_dir()
    ],
    # The forecast tick's compiled kernels (pitchstab_ros/physics/_native*.c). optional: without a
    # C compiler or the Python headers the install goes on and the numpy path runs
    # (pitchstab_ros.physics.native says which). -ffp-contract=off: no fused multiply-add, so
    # that the C arithmetic is numpy's, bit for bit.
    ext_modules=[
        Extension(
            "pitchstab_ros.physics._native",
            ["pitchstab_ros/physics/_native.c", "pitchstab_ros/physics/_native_envelopes.c"],
            depends=["pitchstab_ros/physics/_native.h"],
            optional=True,
            extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
        )
    ],
    python_requires=">=3.12",
    install_requires=[
        "numpy>=1.26",
        "scipy>=1.11",
        "mpmath>=1.3",
        "PyYAML>=6.0",
        "mcap>=1.1",
        "mcap-ros2-support>=0.5",
        "rosbags>=0.10",
        "zstandard>=0.22",
        "lz4>=4.0",
        "rich>=13",
        "matplotlib>=3.8",
    ],
    extras_require={
        # pip users get ROS 2 Jazzy from PyPI wheels; colcon users have it from apt.
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        # pitchstab_campaign: Dask distributed for the tasks, pyarrow for campaign.parquet.
        "campaign": ["dask[distributed]>=2024.1", "distributed>=2024.1", "pyarrow>=14"],
        "test": [
            "pytest>=8",
            "pytest-timeout>=2.2",
            "pytest-xdist>=3.5",
            "hypothesis>=6.100",
            "ruff>=0.5",
            "colcon-core>=0.15",
            "colcon-ros>=0.4",
            "colcon-python-setup-py>=0.2",
        ],
    },
    zip_safe=True,
    maintainer="pitchstab_ros developers",
    maintainer_email="pitchstab@example.com",
    description="In-flight pitch stability monitor (Laitone's criteria) for ROS 2 Jazzy",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # Through pitchstab_ros._entry: a Ctrl-C during the imports exits 130 with one line.
            "pitchstab_demo = pitchstab_ros._entry:demo",
            "pitchstab_monitor = pitchstab_ros._entry:monitor",
            "pitchstab_watch = pitchstab_ros._entry:watch",
            "pitchstab_sim = pitchstab_ros._entry:sim",
            "pitchstab_replay = pitchstab_ros._entry:replay",
            "pitchstab_campaign = pitchstab_ros._entry:campaign",
        ],
    },
)
