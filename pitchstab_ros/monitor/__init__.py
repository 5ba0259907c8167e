"""The stateful monitor (pure: imports physics only; never rclpy, mcap or rosbags).

Samples in (:class:`Sample`), an :class:`Assessment` per forecast tick out; the parameter table
(:mod:`.config`), message -> sample mapping (:mod:`.messages`) and assessment -> message fields
(:mod:`.outputs`) shared by the node, the replay and the simulator.
"""

from .config import (
    PARAMETERS,
    PARAMETERS_BY_NAME,
    VEHICLE_KEYS,
    ConfigError,
    MonitorConfig,
    ParameterSpec,
    check_vehicle_complete,
    config_from_parameters,
    load_params_files,
)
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
