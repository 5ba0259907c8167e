"""The launch files (``launch/*.launch.xml``) name only what the package installs.

``ros2 launch`` is not installable here, so these tests read the XML as the launch_xml frontend
does: every ``<node exec=...>`` is a console script of the package, every ``$(var x)`` refers to an
``<arg>`` declared before it, every ``$(find-pkg-share pitchstab_ros)/...`` file exists in the
installed share (laid out from setup.py's ``data_files``, or the colcon install in
test_packaging.py) for the defaults and for every ``<choice>``, and the choices are the shipped
vehicle and scenario files.
"""

from __future__ import annotations

import itertools
import os
import re
import runpy
import shlex
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import setuptools
import yaml

from pitchstab_ros.monitor import config_from_parameters, load_params_files
from pitchstab_ros.ros.process import is_managed
from pitchstab_ros.sim.cli import main as sim_main

ROOT = Path(__file__).resolve().parent.parent
PKG = "pitchstab_ros"
LAUNCH_FILES = ("monitor.launch.xml", "sim_loop.launch.xml")
# $(name args): the substitutions these files may use (launch_xml spelling).
SUBSTITUTION = re.compile(r"\$\(([a-z-]+)(?:\s+([^()]*))?\)")
KNOWN_SUBSTITUTIONS = {"var", "find-pkg-share"}


# -- the installed layout, from setup.py -------------------------------------
def setup_kwargs() -> dict:
    """The keyword arguments setup.py passes to ``setuptools.setup`` (run in the repo root)."""
    captured: dict = {}
    saved, cwd = setuptools.setup, Path.cwd()
    setuptools.setup = lambda **kw: captured.update(kw)
    try:
        os.chdir(ROOT)
        runpy.run_path(str(ROOT / "setup.py"), run_name="__main__")
    finally:
        setuptools.setup = saved
        os.chdir(cwd)
    return captured


def console_scripts(kwargs: dict) -> set[str]:
    """Names of the console scripts (``pitchstab_monitor``, ...) of setup.py's entry_points."""
    return {s.split("=")[0].strip() for s in kwargs["entry_points"]["console_scripts"]}


def lay_out_share(kwargs: dict, prefix: Path) -> Path:
    """Install setup.py's data_files under ``prefix`` (as symlinks); returns share/pitchstab_ros."""
    for dest, files in kwargs["data_files"]:
        d = prefix / dest
        d.mkdir(parents=True, exist_ok=True)
        for f in files:
            (d / Path(f).name).symlink_to(ROOT / f)
    return prefix / "share" / PKG


# -- the checker --------------------------------------------------------------
@dataclass
class Arg:
    """A declared ``<arg>``."""

    name: str
    default: str | None
    description: str | None
    choices: list[str] = field(default_factory=list)


def declared_args(root: ET.Element) -> dict[str, Arg]:
    """The ``<arg>`` declarations of a launch file, in order."""
    out: dict[str, Arg] = {}
    for e in root.findall("arg"):
        choices = [c.get("value", "") for c in e.findall("choice")]
        out[e.get("name", "")] = Arg(
            e.get("name", ""), e.get("default"), e.get("description"), choices
        )
    return out


def evaluate(text: str, values: dict[str, str], share: Path) -> str:
    """``text`` with ``$(var x)`` -> ``values[x]``, ``$(find-pkg-share pitchstab_ros)`` -> share."""

    def one(m: re.Match[str]) -> str:
        kind, arg = m.group(1), (m.group(2) or "").strip()
        if kind == "var":
            return values[arg]
        return str(share)

    for _ in range(10):  # defaults may refer to other arguments
        new = SUBSTITUTION.sub(one, text)
        if new == text:
            return new
        text = new
    raise AssertionError(f"substitutions do not settle in {text!r}")


def argument_sets(args: dict[str, Arg], share: Path) -> list[dict[str, str]]:
    """Values of every argument: the defaults, then each choice of each argument with choices."""
    base: dict[str, str] = {}
    for a in args.values():  # in declaration order: a default may use earlier arguments
        base[a.name] = evaluate(a.default or "", base, share)
    sets = [base]
    for a in args.values():
        for c in a.choices:
            values = dict(base, **{a.name: c})
            for later in itertools.dropwhile(lambda x, a=a: x.name != a.name, args.values()):
                if later.name != a.name:
                    values[later.name] = evaluate(later.default or "", values, share)
            sets.append(values)
    return sets


def _check_substitutions(where: str, text: str, known: set[str], problems: list[str]) -> None:
    for m in SUBSTITUTION.finditer(text):
        kind, arg = m.group(1), (m.group(2) or "").strip()
        if kind not in KNOWN_SUBSTITUTIONS:
            problems.append(f"{where}: unknown substitution $({kind} ...)")
        elif kind == "var" and arg not in known:
            problems.append(f"{where}: $(var {arg}) is not a declared <arg> (before it)")
        elif kind == "find-pkg-share" and arg != PKG:
            problems.append(f"{where}: $(find-pkg-share {arg}) is not this package")


def _check_condition(
    where: str, e: ET.Element, sets: list[dict[str, str]], share: Path, problems: list[str]
) -> None:
    """``if=``/``unless=``: launch takes only true/false (or 1/0) there, for every argument set."""
    for attr in ("if", "unless"):
        text = e.get(attr)
        if text is None:
            continue
        for values in sets:
            try:
                v = evaluate(text, values, share)
            except KeyError:
                return  # reported as an undeclared argument
            if v.lower() not in ("true", "false", "1", "0"):
                problems.append(f"{where}: {attr}={text!r} is {v!r}, not true or false")
                return


def launched_nodes(root: ET.Element, values: dict[str, str], share: Path) -> list[ET.Element]:
    """The ``<node>`` elements launch starts with these argument values (their ``if``/``unless``
    conditions)."""

    def on(e: ET.Element) -> bool:
        if_, unless = e.get("if"), e.get("unless")
        true = ("true", "1")
        if if_ is not None and evaluate(if_, values, share).lower() not in true:
            return False
        return unless is None or evaluate(unless, values, share).lower() not in true

    return [e for e in root.findall("node") if on(e)]


def _check_file(
    where: str, text: str, sets: list[dict[str, str]], share: Path, problems: list[str]
) -> None:
    for values in sets:
        try:
            path = Path(evaluate(text, values, share))
        except KeyError:
            return  # reported as an undeclared argument
        if not path.is_file():
            problems.append(f"{where}: {text} -> {path} is not an installed file")
            return


def launch_problems(launch_dir: Path, share: Path, executables: set[str]) -> list[str]:
    """Everything wrong with the launch files in ``launch_dir`` against an installed ``share``
    directory and the package's ``executables``; empty when all is well."""
    problems: list[str] = []
    files = sorted(launch_dir.glob("*.launch.xml"))
    if not files:
        return [f"{launch_dir}: no launch files"]
    for path in files:
        root = ET.parse(path).getroot()
        if root.tag != "launch":
            problems.append(f"{path.name}: root element <{root.tag}>, not <launch>")
            continue
        args = declared_args(root)
        try:
            sets = argument_sets(args, share)
        except KeyError:
            sets = []  # a default uses an undeclared argument: reported below
        known: set[str] = set()
        passed = {id(a) for inc in root.iter("include") for a in inc.findall("arg")}
        for e in root.iter():
            label = e.get("name") or e.get("exec") or ""
            where = f"{path.name} <{e.tag}{' ' + label if label else ''}>"
            for value in e.attrib.values():
                _check_substitutions(where, value, known, problems)
            if e.tag == "arg" and id(e) in passed:
                continue  # an argument passed to an <include>: checked with it
            if e.tag == "arg":
                a = args[e.get("name", "")]
                if not a.name:
                    problems.append(f"{where}: an <arg> without a name")
                if a.default is None or not a.description:
                    problems.append(f"{where}: an <arg> needs a default and a description")
                if a.choices and a.default not in a.choices:
                    problems.append(f"{where}: default {a.default!r} is not one of its choices")
                known.add(a.name)
            elif e.tag == "node":
                _check_condition(where, e, sets, share, problems)
                if e.get("pkg") != PKG:
                    problems.append(f"{where}: pkg {e.get('pkg')!r} is not {PKG}")
                if e.get("exec") not in executables:
                    problems.append(
                        f"{where}: exec {e.get('exec')!r} is not an installed executable"
                    )
                if not e.get("name"):
                    problems.append(f"{where}: a <node> without a name")
            elif e.tag == "param" and e.get("from") is not None:
                _check_file(where, e.get("from", ""), sets, share, problems)
            elif e.tag == "include":
                problems += _include_problems(where, e, sets, share)
            elif e.tag not in {"launch", "choice", "param"}:
                problems.append(f"{where}: element <{e.tag}> not used by these launch files")
    return problems


def _include_problems(
    where: str, e: ET.Element, sets: list[dict[str, str]], share: Path
) -> list[str]:
    """An ``<include file=...>``: the file is installed, its ``<arg>``s are declared there, and a
    value passed to an argument with choices is one of them."""
    problems: list[str] = []
    _check_file(where, e.get("file", ""), sets, share, problems)
    if problems or not sets:
        return problems
    included = declared_args(ET.parse(evaluate(e.get("file", ""), sets[0], share)).getroot())
    for a in e.findall("arg"):
        name = a.get("name", "")
        if name not in included:
            problems.append(f"{where}: <arg {name}> is not declared by the included file")
            continue
        for values in sets:
            v = evaluate(a.get("value", ""), values, share)
            if included[name].choices and v not in included[name].choices:
                problems.append(f"{where}: {name}:={v} is not one of {included[name].choices}")
                break
    return problems


# -- tests --------------------------------------------------------------
@pytest.fixture(scope="module")
def kwargs() -> dict:
    return setup_kwargs()


@pytest.fixture(scope="module")
def share(kwargs: dict, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return lay_out_share(kwargs, tmp_path_factory.mktemp("install"))


def _root(name: str) -> ET.Element:
    return ET.parse(ROOT / "launch" / name).getroot()


def test_setup_installs_the_launch_files(share: Path):
    for name in LAUNCH_FILES:
        assert (share / "launch" / name).is_file(), f"setup.py data_files do not install {name}"


def test_launch_files_name_only_installed_things(kwargs: dict, share: Path):
    assert launch_problems(share / "launch", share, console_scripts(kwargs)) == []


def test_monitor_launch_arguments(share: Path):
    root = _root("monitor.launch.xml")
    args = declared_args(root)
    assert {"vehicle", "use_sim_time", "namespace", "managed"} <= set(args)
    assert args["managed"].default == "false"
    base = argument_sets(args, share)[0]
    for managed in ("false", "true"):
        (node,) = launched_nodes(root, dict(base, managed=managed), share)
        assert node.get("exec") == "pitchstab_monitor"
        assert node.get("namespace") == "$(var namespace)"
        # ros2 launch puts ``args`` before --ros-args: what the console script reads.
        argv = shlex.split(node.get("args", ""))
        assert is_managed([*argv, "--ros-args", "-r", "__node:=x"]) == (managed == "true")
        froms = [p.get("from") for p in node.findall("param") if p.get("from")]
        # The package defaults first, then the vehicle: later files win.
        assert [args[f[len("$(var ") : -1]].default for f in froms] == [
            "$(find-pkg-share pitchstab_ros)/config/pitchstab.yaml",
            "$(find-pkg-share pitchstab_ros)/config/vehicles/$(var vehicle).yaml",
        ]
        sim_time = [
            p.get("value") for p in node.findall("param") if p.get("name") == "use_sim_time"
        ]
        assert sim_time == ["$(var use_sim_time)"]


def test_monitor_parameters_load_for_every_vehicle_choice(share: Path):
    """The params files the monitor gets, for the defaults and each vehicle, make a valid
    configuration of that vehicle (the node's own loader and validation)."""
    root = _root("monitor.launch.xml")
    sets = argument_sets(declared_args(root), share)
    assert {v["vehicle"] for v in sets} == set(declared_args(root)["vehicle"].choices)
    for values in sets:
        (node,) = launched_nodes(root, values, share)
        files = [evaluate(p.get("from", ""), values, share) for p in node.findall("param")]
        config = config_from_parameters(load_params_files([f for f in files if f]))
        assert config.vehicle_name == values["vehicle"], files
        assert values["use_sim_time"] in ("true", "false")


def test_choices_are_the_shipped_vehicles_and_scenarios():
    vehicles = sorted(p.stem for p in (ROOT / "config" / "vehicles").glob("*.yaml"))
    scenarios = sorted(p.stem for p in (ROOT / "config" / "scenarios").glob("*.yaml"))
    assert sorted(declared_args(_root("monitor.launch.xml"))["vehicle"].choices) == vehicles
    sim = declared_args(_root("sim_loop.launch.xml"))
    assert sorted(sim["vehicle"].choices) == vehicles
    assert sorted(sim["scenario"].choices) == scenarios


def test_sim_loop_defaults_fly_the_scenario_vehicle_on_sim_time():
    root = _root("sim_loop.launch.xml")
    args = declared_args(root)
    scenario = yaml.safe_load(
        (ROOT / "config" / "scenarios" / f"{args['scenario'].default}.yaml").read_text()
    )
    assert scenario["vehicle"] == args["vehicle"].default
    (inc,) = root.findall("include")
    passed = {a.get("name"): a.get("value") for a in inc.findall("arg")}
    assert passed == {
        "vehicle": "$(var vehicle)",
        "use_sim_time": "true",
        "namespace": "$(var namespace)",
    }
    (sim,) = root.findall("node")
    assert sim.get("exec") == "pitchstab_sim"
    assert sim.get("namespace") == "$(var namespace)"


def test_sim_loop_simulator_arguments_parse(share: Path, capsys: pytest.CaptureFixture[str]):
    """The simulator's ``args`` (with the defaults, plus what ros2 launch appends) are accepted
    by pitchstab_sim's own parser (``--list`` makes it exit after parsing)."""
    root = _root("sim_loop.launch.xml")
    values = argument_sets(declared_args(root), share)[0]
    (sim,) = root.findall("node")
    argv = shlex.split(evaluate(sim.get("args", ""), values, share))
    assert argv[:2] == ["--scenario", "reentry_probe"]
    assert sim_main([*argv, "--list", "--ros-args", "-r", "__node:=pitchstab_sim"]) == 0
    assert "reentry_probe" in capsys.readouterr().out.split()


def test_the_checker_finds_each_kind_of_problem(tmp_path: Path, kwargs: dict, share: Path):
    bad = tmp_path / "launch"
    bad.mkdir()
    (bad / "bad.launch.xml").write_text(
        """<launch>
  <arg name="vehicle" default="nope" description="x"><choice value="reentry_probe"/></arg>
  <arg name="quiet"/>
  <node pkg="other_pkg" exec="pitchstab_nothing" name="n" namespace="$(var ns)"
        if="$(var vehicle)">
    <param from="$(find-pkg-share pitchstab_ros)/config/vehicles/$(var vehicle).yaml"/>
    <param from="$(find-pkg-share pitchstab_ros)/config/missing.yaml"/>
    <param name="x" value="$(env HOME)"/>
  </node>
  <include file="$(find-pkg-share pitchstab_ros)/launch/monitor.launch.xml">
    <arg name="vehicel" value="reentry_probe"/>
    <arg name="vehicle" value="no_such_vehicle"/>
  </include>
  <group/>
</launch>
"""
    )
    problems = "\n".join(launch_problems(bad, share, console_scripts(kwargs)))
    for expected in (
        "default 'nope' is not one of its choices",
        "<arg quiet>: an <arg> needs a default and a description",
        "pkg 'other_pkg' is not pitchstab_ros",
        "exec 'pitchstab_nothing' is not an installed executable",
        "$(var ns) is not a declared <arg>",
        "nope.yaml is not an installed file",
        "config/missing.yaml is not an installed file",
        "unknown substitution $(env ...)",
        "<arg vehicel> is not declared by the included file",
        "vehicle:=no_such_vehicle is not one of",
        "element <group> not used",
        "if='$(var vehicle)' is 'nope', not true or false",
    ):
        assert expected in problems, f"{expected!r} not reported in:\n{problems}"
    assert launch_problems(tmp_path / "empty", share, set()) == [
        f"{tmp_path / 'empty'}: no launch files"
    ]
