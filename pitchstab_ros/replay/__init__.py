"""``pitchstab_replay``: recorded flight bags through the same monitor core, offline.

:func:`replay_bag` reads a rosbag2 bag (:mod:`pitchstab_ros.bag`), feeds the samples to
:class:`pitchstab_ros.monitor.Monitor` exactly as the live node does, writes the node's output
topics into an output bag, and returns a :class:`Summary`; :mod:`.report` draws the plots;
:mod:`.cli` is the console script (``pitchstab_ros.replay.cli:main``).
"""

from .core import ReplayOptions, default_output, ns_to_seconds, replay_bag
from .errors import ReplayError
from .mapping import InputBinding, bind_inputs, parse_remaps
from .summary import Summary, Trace, format_summary, one_line

__all__ = [
    "InputBinding",
    "ReplayError",
    "ReplayOptions",
    "Summary",
    "Trace",
    "bind_inputs",
    "default_output",
    "format_summary",
    "ns_to_seconds",
    "one_line",
    "parse_remaps",
    "replay_bag",
]
