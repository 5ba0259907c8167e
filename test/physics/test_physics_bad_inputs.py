"""One bad-input policy over every public function: NaN, ±inf -> ValueError naming the argument;
zero or negative where the domain excludes it -> ValueError; elsewhere zero and negative give a
result without NaN, or None where documented, or a documented ValueError. Never a silent NaN."""

import math

import numpy as np
import pytest
from vehicles import PROBE

import pitchstab_ros.physics as P  # noqa: N812

V = PROBE
ARR3 = np.array([1000.0, 3000.0, 5000.0])

# name: (function, valid positional args, [(position, argument name, domain)])
# domain: "pos" (> 0), "fin" (any finite), "nz" (nonzero finite)
TABLE = {
    "Vehicle": (
        P.Vehicle,
        [300.0, 36.0, 0.785, 1.0, 0.4, 1.6, -0.1, 0.0, -0.05],
        [
            (0, "mass", "pos"),
            (1, "pitch_inertia", "pos"),
            (2, "reference_area", "pos"),
            (3, "reference_length", "pos"),
            (4, "CL_alpha", "fin"),
            (6, "Cm_alpha", "fin"),
            (7, "Cm_alphadot", "fin"),
            (8, "Cm_q", "fin"),
        ],
    ),
    "a_coefficient": (
        P.a_coefficient,
        [V, 300.0, 1.0, 100.0],
        [(1, "V", "pos"), (2, "rho", "pos"), (3, "T", "fin")],
    ),
    "b_coefficient": (
        P.b_coefficient,
        [V, 300.0, 1.0, 100.0],
        [(1, "V", "pos"), (2, "rho", "pos"), (3, "T", "fin")],
    ),
    "c_coefficient": (
        P.c_coefficient,
        [V, 300.0, 1.0, 100.0, -5.0, 0.01, 3.0],
        [
            (1, "V", "pos"),
            (2, "rho", "pos"),
            (3, "T", "fin"),
            (4, "V_dot", "fin"),
            (5, "rho_dot", "fin"),
            (6, "T_dot", "fin"),
        ],
    ),
    "level_flight_thrust": (
        P.level_flight_thrust,
        [V, 300.0, 1.0, 5.0],
        [(1, "V", "pos"), (2, "rho", "pos"), (3, "V_dot", "fin")],
    ),
    "coasting_constants": (
        P.coasting_constants,
        [V, 1.225, 1 / 7000, -0.7],
        [(1, "rho0", "pos"), (2, "beta", "pos"), (3, "gamma0", "nz")],
    ),
    "critical_altitude_ascent": (
        P.critical_altitude_ascent,
        [3.0, 200.0, 1 / 7000],
        [(0, "k1", "fin"), (1, "k2", "fin"), (2, "beta", "pos")],
    ),
    "critical_altitude_descent": (
        P.critical_altitude_descent,
        [2.0, 40.0, -30.0, 1 / 7000],
        [(0, "k1", "fin"), (1, "k2", "fin"), (2, "k3", "fin"), (3, "beta", "pos")],
    ),
    "sonin_polynomial": (
        P.sonin_polynomial,
        [5.0, 2.0, 40.0, -30.0],
        [(0, "X", "pos"), (1, "k1", "fin"), (2, "k2", "fin"), (3, "k3", "fin")],
    ),
    "allen_solution": (
        P.allen_solution,
        [1.0, 3.0, 200.0, 1.0, 0.5],
        [(0, "Y", "fin"), (1, "k1", "fin"), (2, "k2", "fin"), (3, "C1", "fin"), (4, "C2", "fin")],
    ),
    "allen_basis": (
        P.allen_basis,
        [1.0, 3.0, 200.0],
        [(0, "Y", "fin"), (1, "k1", "fin"), (2, "k2", "fin")],
    ),
    "allen_constants": (
        P.allen_constants,
        [1.0, 0.02, -0.05, 3.0, 200.0],
        [
            (0, "Y0", "fin"),
            (1, "alpha0", "fin"),
            (2, "alpha_Y0", "fin"),
            (3, "k1", "fin"),
            (4, "k2", "fin"),
        ],
    ),
    "kummer_solution": (
        P.kummer_solution,
        [1.0, 2.0, 50.0, 10.0, 1.0],
        [
            (0, "Y", "fin"),
            (1, "k1", "fin"),
            (2, "k2", "fin"),
            (3, "k3", "fin"),
            (4, "alpha_E", "fin"),
        ],
    ),
    "coasting_wkb_envelope": (
        P.coasting_wkb_envelope,
        [np.array([2.0, 2.5, 3.0]), 6.2, 1.3e5, -119.0],
        [(0, "Y", "fin"), (1, "k1", "fin"), (2, "k2", "fin"), (3, "k3", "fin")],
    ),
    "constant_acceleration_parameters": (
        P.constant_acceleration_parameters,
        [V, 300.0, 1.0, 50.0],
        [(1, "V0", "pos"), (2, "rho0", "pos"), (3, "A", "nz")],
    ),
    "constant_velocity_coefficients": (
        P.constant_velocity_coefficients,
        [V, 300.0, 1.0],
        [(1, "V0", "pos"), (2, "rho0", "pos")],
    ),
    "constant_velocity_solution": (
        P.constant_velocity_solution,
        [1.0, 0.5, 20.0],
        [(0, "t", "fin"), (1, "b1", "fin"), (2, "c1", "fin")],
    ),
    "coulomb_solution": (
        P.coulomb_solution,
        [1.5, 2.0, 100.0, 0.3],
        [(0, "u", "pos"), (1, "b0", "fin"), (2, "c0", "fin"), (3, "eta0", "fin")],
    ),
    "coulomb_amplitude_wkb": (
        P.coulomb_amplitude_wkb,
        [0.3, np.array([3.0, 5.0, 8.0])],
        [(0, "eta", "fin"), (1, "rho", "pos")],
    ),
    "coulomb_fg": (P.coulomb_fg, [0.3, 5.0], [(0, "eta", "fin"), (1, "rho", "pos")]),
    "eq28_solution": (
        P.eq28_solution,
        [1.5, 2.0, 100.0],
        [(0, "u", "pos"), (1, "b0", "fin"), (2, "c0", "fin")],
    ),
    "envelope_constant_acceleration": (
        P.envelope_constant_acceleration,
        [1.5, 2.0],
        [(0, "u", "pos"), (1, "b0", "fin")],
    ),
    "sonin_indicator": (
        P.sonin_indicator,
        [0.5, 4.0, -1.0],
        [(0, "b", "fin"), (1, "c", "fin"), (2, "c_dot", "fin")],
    ),
    "envelope_rate": (
        P.envelope_rate,
        [0.5, 4.0, -1.0],
        [(0, "b", "fin"), (1, "c", "fin"), (2, "c_dot", "fin")],
    ),
    "wkb_envelope": (
        P.wkb_envelope,
        [np.array([0.0, 1.0, 2.0]), np.full(3, 0.1), np.full(3, 4.0), np.zeros(3)],
        [(0, "t", "fin"), (1, "b", "fin"), (2, "c", "pos"), (3, "b_dot", "fin")],
    ),
    "rate_derivative_to_L_over_V": (
        P.rate_derivative_to_L_over_V,
        [-20.0, "c/2V"],
        [(0, "rate derivative", "fin")],
    ),
    "exponential_density": (
        P.exponential_density,
        [1000.0, 1.225, 1 / 7000],
        [(0, "y", "fin"), (1, "rho0", "pos"), (2, "beta", "pos")],
    ),
    "fit_exponential_atmosphere": (
        P.fit_exponential_atmosphere,
        [ARR3, 1.225 * np.exp(-ARR3 / 7e3)],
        [(0, "y", "fin"), (1, "rho", "pos")],
    ),
    "density_from_pressure_temperature": (
        P.density_from_pressure_temperature,
        [90000.0, 10.0],
        [(0, "p_Pa", "pos"), (1, "T_degC", "fin")],
    ),
    "standard_atmosphere": (P.standard_atmosphere, [1000.0], [(0, "y", "fin")]),
}

CASES = [
    (name, pos, arg, dom, bad)
    for name, (_f, _args, specs) in TABLE.items()
    for pos, arg, dom in specs
    for bad in ("nan", "inf", "-inf", "zero", "negative")
]


def _substitute(value, bad):
    x = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf, "zero": 0.0, "negative": -1.0}[bad]
    if isinstance(value, np.ndarray):
        out = value.astype(float).copy()
        out[1] = x
        return out
    return x


def _has_nan(result):
    if result is None:
        return False
    if isinstance(result, tuple):
        return any(_has_nan(r) for r in result)
    if isinstance(result, P.Vehicle):
        return False
    return bool(np.any(np.isnan(np.asarray(result, dtype=float))))


def test_table_covers_every_public_function():
    public = {n for n in P.__all__ if callable(getattr(P, n))}
    assert public == set(TABLE), public ^ set(TABLE)


def test_valid_calls_give_no_nan():
    for name, (f, args, _specs) in TABLE.items():
        assert not _has_nan(f(*args)), name


@pytest.mark.parametrize(("name", "pos", "arg", "dom", "bad"), CASES)
def test_bad_inputs(name, pos, arg, dom, bad):
    f, args, _specs = TABLE[name]
    args = list(args)
    args[pos] = _substitute(args[pos], bad)
    must_raise = bad in ("nan", "inf", "-inf") or (dom == "pos" and bad in ("zero", "negative"))
    must_raise = must_raise or (dom == "nz" and bad == "zero")
    if must_raise:
        with pytest.raises(ValueError) as exc:
            f(*args)
        assert arg in str(exc.value)
        return
    try:
        result = f(*args)
    except ValueError as exc:  # documented domain errors (e.g. overdamped, Omega^2 <= 0)
        assert len(str(exc)) > 20
        return
    assert not _has_nan(result), result


def test_wrong_vehicle_type():
    with pytest.raises(ValueError, match="vehicle must be a Vehicle"):
        P.b_coefficient({"mass": 1.0}, 300.0, 1.0, 0.0)
