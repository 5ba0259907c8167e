"""The simulator's pure core in one import: the nonlinear Eqs (1)-(3) with gravity, in time.

The parts live in their own modules: :mod:`.state` (state vector, initial state, kicks, errors),
:mod:`.atmospheres`, :mod:`.thrust` (thrust laws), :mod:`.equations` (the right-hand side of
Eqs 1-3, :class:`FlightModel`), :mod:`.trajectory` (the dense solution and its samples) and
:mod:`.integrate` (:func:`simulate`: DOP853 segments and stop events). With ``gravity=False``
(g = 0) a trajectory started at α = q = 0 stays on the straight path of the linear theory
(Eqs 4-31), which is how the tests compare the two. Pure numpy/scipy: no ROS here.
"""

from .atmospheres import Atmosphere, ExponentialAtmosphere, StandardAtmosphere
from .equations import FlightModel, eqs_1_to_3
from .integrate import simulate
from .state import (
    G0,
    STATE_NAMES,
    FlightState,
    FloatArray,
    InitialState,
    PitchKick,
    SimulationError,
)
from .thrust import ConstantAccelerationThrust, ConstantThrust, Thrust, ThrustSchedule
from .trajectory import Trajectory, TrajectorySamples

__all__ = [
    "G0",
    "STATE_NAMES",
    "Atmosphere",
    "ConstantAccelerationThrust",
    "ConstantThrust",
    "ExponentialAtmosphere",
    "FlightModel",
    "FlightState",
    "FloatArray",
    "InitialState",
    "PitchKick",
    "SimulationError",
    "StandardAtmosphere",
    "Thrust",
    "ThrustSchedule",
    "Trajectory",
    "TrajectorySamples",
    "eqs_1_to_3",
    "simulate",
]
