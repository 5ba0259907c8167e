"""Pure physics of Laitone's paper (numpy, scipy, mpmath only): docs/equations.md implemented.

Section marks (§N) in this package's docstrings and comments are those of docs/equations.md;
equation numbers (Eq N) are the paper's.

Every public function validates its inputs (non-finite or out-of-range values raise ValueError
saying what, the value and what to do) and returns None only where the paper has no answer.
The formulas themselves are written once, in :mod:`.kernels` (no validation, for callers that
validated already, such as the monitor's forecast tick); the public functions validate and
call them.
"""

from . import kernels
from .acceleration import (
    constant_acceleration_parameters,
    constant_velocity_coefficients,
    constant_velocity_solution,
    coulomb_solution,
    envelope_constant_acceleration,
    eq28_solution,
)
from .atmosphere import (
    R_AIR,
    Y_MAX_STANDARD,
    Y_MIN_STANDARD,
    density_from_pressure_temperature,
    exponential_density,
    fit_exponential_atmosphere,
    standard_atmosphere,
)
from .coasting import (
    allen_basis,
    allen_constants,
    allen_solution,
    coasting_constants,
    coasting_wkb_envelope,
    kummer_solution,
)
from .coefficients import a_coefficient, b_coefficient, c_coefficient, level_flight_thrust
from .coulomb import coulomb_amplitude_wkb, coulomb_fg
from .critical import (
    ASCENT_FACTOR_EXACT,
    J0_FIRST_ZERO_Y0,
    critical_altitude_ascent,
    critical_altitude_descent,
    sonin_polynomial,
)
from .vehicle import RATE_REFERENCES, VEHICLE_FIELDS, Vehicle, rate_derivative_to_L_over_V
from .wkb import envelope_rate, sonin_indicator, wkb_envelope

__all__ = [
    "ASCENT_FACTOR_EXACT",
    "J0_FIRST_ZERO_Y0",
    "RATE_REFERENCES",
    "R_AIR",
    "VEHICLE_FIELDS",
    "Y_MAX_STANDARD",
    "Y_MIN_STANDARD",
    "Vehicle",
    "a_coefficient",
    "allen_basis",
    "allen_constants",
    "allen_solution",
    "b_coefficient",
    "c_coefficient",
    "coasting_constants",
    "coasting_wkb_envelope",
    "constant_acceleration_parameters",
    "constant_velocity_coefficients",
    "constant_velocity_solution",
    "coulomb_amplitude_wkb",
    "coulomb_fg",
    "coulomb_solution",
    "critical_altitude_ascent",
    "critical_altitude_descent",
    "density_from_pressure_temperature",
    "envelope_constant_acceleration",
    "envelope_rate",
    "eq28_solution",
    "exponential_density",
    "fit_exponential_atmosphere",
    "kernels",
    "kummer_solution",
    "level_flight_thrust",
    "rate_derivative_to_L_over_V",
    "sonin_indicator",
    "sonin_polynomial",
    "standard_atmosphere",
    "wkb_envelope",
]
