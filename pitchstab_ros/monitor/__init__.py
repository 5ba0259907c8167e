"""The stateful monitor (pure: imports physics only; never rclpy, mcap or rosbags).

Samples in (:class:`Sample`), an :class:`Assessment` per forecast tick out (the engine
:mod:`.monitor` and its parts). Shared by the node, the replay and the simulator: the parameter
table (:mod:`.parameters`), validated into :class:`MonitorConfig` (:mod:`.config`) and read from
params files (:mod:`.params_file`); message -> sample mapping (:mod:`.messages`); assessment ->
message fields (:mod:`.outputs`).
"""

from .config import MonitorConfig, config_from_parameters
from .messages import (
    INPUT_NAMES,
    INPUT_SIGNAL,
    INPUT_TYPES,
    InputError,
    check_input_type,
    sample_from_message,
    stamp_to_seconds,
)
from .monitor import BOUNDS, CHANNEL_CAPACITY, REASONS, REJECT_REASONS, InputStatus, Monitor
from .outputs import (
    OUTPUT_TOPICS,
    OutputTopic,
    StatusFields,
    WarningGate,
    diagnostic_statuses,
    envelope_points,
    multiarray_fields,
    warning_status,
)
from .parameters import PARAMETERS, PARAMETERS_BY_NAME, ConfigError, ParameterSpec
from .params_file import VEHICLE_KEYS, check_vehicle_complete, load_params_files
from .types import (
    COEFFICIENT_LABELS,
    FORECAST_LABELS,
    Assessment,
    Level,
    Regime,
    Sample,
    Signal,
)

__all__ = [
    "BOUNDS",
    "CHANNEL_CAPACITY",
    "COEFFICIENT_LABELS",
    "FORECAST_LABELS",
    "INPUT_NAMES",
    "INPUT_SIGNAL",
    "INPUT_TYPES",
    "OUTPUT_TOPICS",
    "PARAMETERS",
    "PARAMETERS_BY_NAME",
    "REASONS",
    "REJECT_REASONS",
    "VEHICLE_KEYS",
    "Assessment",
    "ConfigError",
    "InputError",
    "InputStatus",
    "Level",
    "Monitor",
    "MonitorConfig",
    "OutputTopic",
    "ParameterSpec",
    "Regime",
    "Sample",
    "Signal",
    "StatusFields",
    "WarningGate",
    "check_input_type",
    "check_vehicle_complete",
    "config_from_parameters",
    "diagnostic_statuses",
    "envelope_points",
    "load_params_files",
    "multiarray_fields",
    "sample_from_message",
    "stamp_to_seconds",
    "warning_status",
]
