"""The package installs the ROS way: package.xml format 3; a colcon build lays out ament's tree."""

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from test_launch_files import LAUNCH_FILES, launch_problems

ROOT = Path(__file__).resolve().parent.parent
EXEC_DEPENDS = {
    "rclpy",
    "std_msgs",
    "geometry_msgs",
    "sensor_msgs",
    "nav_msgs",
    "trajectory_msgs",
    "diagnostic_msgs",
    "python3-numpy",
    "python3-scipy",
}
SCRIPTS = {
    "pitchstab_monitor",
    "pitchstab_replay",
    "pitchstab_sim",
    "pitchstab_watch",
    "pitchstab_demo",
    "pitchstab_campaign",
}


def test_package_xml_is_format_3_ament_python():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "pitchstab_ros"
    assert root.find("export/build_type").text == "ament_python"
    deps = {e.text for e in root.findall("exec_depend")}
    assert deps >= EXEC_DEPENDS, f"missing exec_depend: {EXEC_DEPENDS - deps}"
    assert (ROOT / "resource" / "pitchstab_ros").is_file()


def test_colcon_build_installs_ament_layout(tmp_path):
    colcon = shutil.which("colcon") or str(Path(sys.executable).with_name("colcon"))
    if not Path(colcon).exists():
        pytest.fail("colcon is not installed: it is in the [test] extra (pip install -e .[test])")
    src = tmp_path / "src" / "pitchstab_ros"
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".venv", ".git", "build", "install", "log", "*.egg-info", "bags", "*.so"
        ),  # (no in-place build of the kernel: colcon must compile it)
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("COLCON")}
    r = subprocess.run(
        [colcon, "build", "--event-handlers", "console_direct-"],
        check=False,
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    inst = tmp_path / "install" / "pitchstab_ros"
    scripts = {p.name for p in (inst / "lib" / "pitchstab_ros").iterdir()}
    assert scripts >= SCRIPTS, f"missing scripts in lib/pitchstab_ros: {SCRIPTS - scripts}"
    share = inst / "share" / "pitchstab_ros"
    assert (share / "package.xml").is_file()
    assert (share / "config" / "pitchstab.yaml").is_file()
    assert any((share / "config" / "vehicles").glob("*.yaml"))
    assert any((share / "config" / "scenarios").glob("*.yaml"))
    assert (share / "config" / "foxglove" / "pitchstab.json").is_file()
    for name in LAUNCH_FILES:
        assert (share / "launch" / name).is_file(), f"{name} not installed in share/pitchstab_ros"
    # What ros2 launch would find: executables in lib/pitchstab_ros, files in the share.
    assert launch_problems(share / "launch", share, scripts) == []
    marker = inst / "share" / "ament_index" / "resource_index" / "packages" / "pitchstab_ros"
    assert marker.is_file()
    # The compiled forecast kernel is built and installed (where the build has a compiler and
    # the Python headers, as here: the one that runs the tests), and the installed tree selects it.
    site = inst / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" / "site-packages"
    assert list((site / "pitchstab_ros" / "physics").glob("_native*.so")), r.stdout[-3000:]
    probe = "from pitchstab_ros.physics import native; print(native.status(), native.__file__)"
    out = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=tmp_path,
        env={**env, "PYTHONPATH": str(site), "PITCHSTAB_NATIVE": "1"},
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout.split()
    assert out[0] == "true" and Path(out[1]).is_relative_to(site), out
