"""``pitchstab_demo``: the main job — watch a flight diverge and be warned in time, over DDS.

``pitchstab_demo [SCENARIO] [--rate-factor X] [--out DIR] [--no-plot]`` starts the simulator
(``pitchstab_ros.sim.cli``) and the monitor node (``pitchstab_ros.ros.node``) as separate
processes on sim time, in their own ROS domain (unless ``ROS_DOMAIN_ID`` is set) on loopback,
with the scenario's vehicle parameters. The whole configuration is checked once before either
starts (a bad value is reported naming its file and key). While the flight runs the console
shows the monitor live (the renderer of :mod:`pitchstab_ros.ros.console`) with a progress bar;
at the end it prints when each warning came, when the true α envelope started to grow (from
``truth/alpha``) and the lead times, and writes a PNG of α truth with the predicted envelopes
and the warning times.

Exit code 0 on success; 1 with a one-line reason when a process fails (its log tail follows);
2 on a bad command line, scenario or configuration; 130 on Ctrl-C. Children are always stopped:
SIGINT, wait, then kill.

Modules: :mod:`.scenario` (the scenario and the configuration check), :mod:`.children` (the
processes), :mod:`.recorder` (what is recorded of the flight), :mod:`.summary` (onset, lead
times), :mod:`.plot` (the PNG), :mod:`.progress` (progress bar and lines), :mod:`.cli` (the
command and the run).
"""

from .children import Child, child_env, monitor_command, sim_command
from .cli import build_parser, main, run
from .plot import amplitude_at, write_plot
from .recorder import DemoRecorder, Envelope, FlightRecord, read_bag_truth
from .scenario import (
    DemoError,
    DemoScenario,
    check_configuration,
    default_rate_factor,
    load_demo_scenario,
)
from .summary import Onset, summary_lines, true_onset

__all__ = [
    "Child",
    "DemoError",
    "DemoRecorder",
    "DemoScenario",
    "Envelope",
    "FlightRecord",
    "Onset",
    "amplitude_at",
    "build_parser",
    "check_configuration",
    "child_env",
    "default_rate_factor",
    "load_demo_scenario",
    "main",
    "monitor_command",
    "read_bag_truth",
    "run",
    "sim_command",
    "summary_lines",
    "true_onset",
    "write_plot",
]
