"""The nonlinear simulator (Eqs 1-3) against the linear theory and its exact closed forms.

With g = 0 the linear equation (4) is the small-α limit of Eqs (1)-(3) about the straight path
(docs/equations.md §2, §11): along the nominal path the difference is second order in α0 (it shrinks
about 100 times when α0 shrinks 10 times). The closed forms (Eqs 23, 30, the Kummer solution of
Eq 10) are exact solutions of Eq 4 for their flights, so the simulator must approach them the
same way.
"""

import dataclasses
import math

import numpy as np
import pytest
from sim_helpers import linear_alpha_along, nominal_and_perturbed
from vehicles import PROBE, ROCKET

from pitchstab_ros.physics.acceleration import (
    constant_acceleration_parameters,
    constant_velocity_coefficients,
    constant_velocity_solution,
    coulomb_solution,
)
from pitchstab_ros.physics.atmosphere import exponential_density, standard_atmosphere
from pitchstab_ros.physics.coasting import coasting_constants, kummer_solution
from pitchstab_ros.physics.coefficients import level_flight_thrust
from pitchstab_ros.sim.dynamics import (
    ConstantAccelerationThrust,
    ConstantThrust,
    ExponentialAtmosphere,
    FlightModel,
    InitialState,
    PitchKick,
    SimulationError,
    StandardAtmosphere,
    ThrustSchedule,
    simulate,
)

BETA = 1.0 / 7000.0
T_EVAL = np.linspace(0.0, 10.0, 1001)

FLIGHTS = {
    # name: (thrust law, gamma0 deg): coasting climb, Eq 8 level acceleration, powered climb
    "coasting_climb": (ConstantThrust(0.0), 30.0),
    "eq8_level": (ConstantAccelerationThrust(20.0), 0.0),
    "thrust_schedule": (ThrustSchedule((0.0, 5.0, 10.0), (3000.0, 1000.0, 0.0)), 20.0),
}


@pytest.mark.parametrize("flight", list(FLIGHTS))
def test_linear_theory_difference_is_second_order(flight):
    thrust, g0 = FLIGHTS[flight]
    model = FlightModel(ROCKET, ExponentialAtmosphere(1.225, BETA), thrust, gravity=False)
    rel = []
    for alpha0 in (0.01, 0.001):
        nominal, disturbed = nominal_and_perturbed(
            model, 600.0, 3000.0, math.radians(g0), alpha0, 10.0
        )
        assert np.max(np.abs(nominal.alpha(T_EVAL))) == 0.0  # g = 0: the straight path
        alpha_dot0 = float(disturbed.sample(0.0).alpha_dot[0])
        lin = linear_alpha_along(model, nominal, alpha0, alpha_dot0, T_EVAL)
        assert np.max(np.abs(lin)) > 0.5 * alpha0  # it oscillates, it is not all zero
        rel.append(np.max(np.abs(disturbed.alpha(T_EVAL) - lin)) / alpha0)
    print(f"{flight}: |nonlinear - Eq 4|/alpha0 = {rel[0]:.3e} (0.01), {rel[1]:.3e} (0.001)")
    assert rel[0] < 1e-3  # docs/equations.md §11: about 1e-5..1e-3 of alpha0 at alpha0 = 0.01
    # Absolute difference ∝ alpha0²: ratio of absolute errors ~100 (first order would be 10,
    # third order 1000).
    assert 50.0 < 10.0 * rel[0] / rel[1] < 200.0


@pytest.mark.parametrize("flight", list(FLIGHTS))
def test_eq4_coefficients_match_the_simulated_equations(flight):
    """Along the disturbed flight itself, Eq 4 with b, c of Eqs 5-6 reproduces α to third order:
    the simulator's Eqs 2-3 and the physics core's Eqs 5-6 are the same linearisation.
    """
    thrust, g0 = FLIGHTS[flight]
    model = FlightModel(ROCKET, ExponentialAtmosphere(1.225, BETA), thrust, gravity=False)
    alpha0 = 0.01
    _nominal, disturbed = nominal_and_perturbed(
        model, 600.0, 3000.0, math.radians(g0), alpha0, 10.0
    )
    alpha_dot0 = float(disturbed.sample(0.0).alpha_dot[0])
    lin = linear_alpha_along(model, disturbed, alpha0, alpha_dot0, T_EVAL)
    rel = np.max(np.abs(disturbed.alpha(T_EVAL) - lin)) / alpha0
    # Only T sin α ≠ T α remains (α²/6 relative), and the integration error.
    assert rel < 3e-7, rel


def test_constant_speed_matches_eq30_exact():
    """Level flight, T = drag (Eq 8, A = 0), uniform density, g = 0: Eq 30's exact form."""
    model = FlightModel(
        ROCKET, ExponentialAtmosphere(1.225, 0.0), ConstantAccelerationThrust(0.0), gravity=False
    )
    b1, c1 = constant_velocity_coefficients(ROCKET, 600.0, 1.225)
    assert c1 > b1 * b1 / 4  # underdamped: a real test of the oscillation
    rel = []
    for alpha0 in (0.01, 0.001):
        traj = simulate(model, InitialState(600.0, 3000.0, 0.0, alpha0, alpha_dot0=0.0), 10.0,
                        rtol=1e-11)  # fmt: skip
        exact = alpha0 * constant_velocity_solution(T_EVAL, b1, c1)  # Eq 30
        rel.append(np.max(np.abs(traj.alpha(T_EVAL) - exact)) / alpha0)
        # Thrust = drag only at α = 0: V drifts by the D(cos α − 1)/m of Eq 1, second order.
        drag_per_mass = 0.5 * 1.225 * 600.0**2 * ROCKET.reference_area * ROCKET.CD / ROCKET.mass
        assert np.max(np.abs(traj.velocity(T_EVAL) - 600.0)) < drag_per_mass * alpha0**2 * 10.0
    print(f"Eq 30: {rel}")
    assert rel[0] < 1e-5
    assert rel[1] < rel[0] / 10.0


def test_constant_acceleration_matches_coulomb_eq23():
    """Level flight, Eq 8 thrust, uniform density, g = 0: the Coulomb solution (Eq 23)."""
    A = 30.0
    model = FlightModel(
        ROCKET, ExponentialAtmosphere(1.225, 0.0), ConstantAccelerationThrust(A), gravity=False
    )
    b0, c0, _e0, lam0, eta0 = constant_acceleration_parameters(ROCKET, 600.0, 1.225, A)
    assert lam0 is not None and eta0 != 0.0  # Coulomb, not its η0 = 0 special case
    u = 1.0 + A * T_EVAL / 600.0
    rel = []
    for alpha0 in (0.01, 0.001):
        traj = simulate(model, InitialState(600.0, 3000.0, 0.0, alpha0, alpha_dot0=0.0), 10.0,
                        rtol=1e-11)  # fmt: skip
        exact = alpha0 * coulomb_solution(u, b0, c0, eta0)  # Eq 23
        rel.append(np.max(np.abs(traj.alpha(T_EVAL) - exact)) / alpha0)
    print(f"Eq 23: {rel}")
    assert rel[0] < 1e-5
    assert rel[1] < rel[0] / 10.0


@pytest.mark.parametrize(
    ("vehicle", "gamma0_deg", "y0", "V0"),
    [(PROBE, -30.0, 60000.0, 5000.0), (ROCKET, 40.0, 20000.0, 1500.0)],
    ids=["descent", "ascent"],
)
def test_coasting_exponential_atmosphere_matches_kummer(vehicle, gamma0_deg, y0, V0):
    """T = 0, ρ = ρ0 e^{−βy}, g = 0: α follows the exact Kummer solution of Eq 10 in Y = βy."""
    k1, k2, k3, _d0 = coasting_constants(vehicle, 1.225, BETA, math.radians(gamma0_deg))
    model = FlightModel(vehicle, ExponentialAtmosphere(1.225, BETA), gravity=False)
    Y0, h = BETA * y0, 1e-4
    M0 = kummer_solution(Y0, k1, k2, k3, 1.0)
    M_Y = (kummer_solution(Y0 + h, k1, k2, k3, 1.0) - kummer_solution(Y0 - h, k1, k2, k3, 1.0)) / (
        2 * h
    )
    rel = []
    for alpha0 in (0.01, 0.001):
        alpha_E = alpha0 / M0
        alpha_dot0 = alpha_E * M_Y * BETA * V0 * math.sin(math.radians(gamma0_deg))  # Eq 9
        init = InitialState(V0, y0, math.radians(gamma0_deg), alpha0, alpha_dot0=alpha_dot0)
        traj = simulate(model, init, 25.0, rtol=1e-11)
        t = np.linspace(0.0, traj.t_end, 301)
        exact = alpha_E * kummer_solution(BETA * traj.altitude(t), k1, k2, k3, 1.0)
        assert np.ptp(BETA * traj.altitude(t)) > 2.0  # through more than two scale heights
        rel.append(np.max(np.abs(traj.alpha(t) - exact)) / alpha0)
    print(f"Kummer {gamma0_deg:+} deg: {rel}")
    assert rel[0] < 1e-2
    assert 5.0 < rel[0] / rel[1] < 20.0  # second order in alpha0


def test_eq8_thrust_gives_V0_plus_At_with_gravity_compensation():
    A, V0, g0 = 15.0, 400.0, math.radians(30.0)
    t = np.linspace(0.0, 20.0, 201)
    comp = FlightModel(ROCKET, ExponentialAtmosphere(), ConstantAccelerationThrust(A, True))
    traj = simulate(comp, InitialState(V0, 2000.0, g0, 0.01), 20.0)
    assert np.max(np.abs(traj.velocity(t) - (V0 + A * t))) < 1e-3  # only the cos α − 1 of Eq 1
    # Without the compensation gravity takes g sin θ from the acceleration (θ falls as the
    # path bends): V(t) = V0 + A t − ∫ g sin θ dt.
    plain = FlightModel(ROCKET, ExponentialAtmosphere(), ConstantAccelerationThrust(A, False))
    traj2 = simulate(plain, InitialState(V0, 2000.0, g0, 0.01), 20.0)
    lag = (V0 + A * 20.0) - float(traj2.velocity(20.0))
    tt = np.linspace(0.0, 20.0, 4001)
    assert lag > 50.0
    assert lag == pytest.approx(np.trapezoid(9.80665 * np.sin(traj2.state(tt)[1]), tt), rel=1e-4)


def test_eq8_thrust_is_the_physics_core_level_flight_thrust():
    A = 25.0
    model = FlightModel(
        ROCKET, ExponentialAtmosphere(), ConstantAccelerationThrust(A), gravity=False
    )
    traj = simulate(model, InitialState(300.0, 5000.0, 0.0, 0.0), 10.0)
    s = traj.sample(np.linspace(0.0, 10.0, 11))
    np.testing.assert_allclose(s.T, level_flight_thrust(ROCKET, s.V, s.rho, A), rtol=1e-12)
    np.testing.assert_allclose(s.V_dot, A, rtol=1e-12)
    # dT/dt of the law against a difference of T
    h = 1e-4
    Tp, Tm = traj.sample([5.0 + h]).T[0], traj.sample([5.0 - h]).T[0]
    assert traj.sample([5.0]).T_dot[0] == pytest.approx((Tp - Tm) / (2 * h), rel=1e-6)


def test_pitch_kick_is_an_impulse_in_q():
    model = FlightModel(ROCKET, ExponentialAtmosphere())
    traj = simulate(model, InitialState(600.0, 3000.0, 0.5, 0.0), 4.0, kicks=[PitchKick(2.0, 0.2)])
    before, after = traj.state(2.0 - 1e-9), traj.state(2.0)
    assert after[3] - before[3] == pytest.approx(0.2, abs=1e-6)
    np.testing.assert_allclose(np.delete(after, 3), np.delete(before, 3), rtol=1e-7, atol=1e-9)
    assert np.max(np.abs(traj.alpha(np.linspace(2.0, 4.0, 200)))) > 0.01  # it responds


def test_alpha_dot0_sets_the_initial_rate():
    model = FlightModel(ROCKET, ExponentialAtmosphere(), ConstantThrust(2000.0))
    traj = simulate(model, InitialState(600.0, 3000.0, 0.3, 0.02, alpha_dot0=-0.1), 1.0)
    assert traj.sample(0.0).alpha_dot[0] == pytest.approx(-0.1, abs=1e-12)
    traj_q = simulate(model, InitialState(600.0, 3000.0, 0.3, 0.02, q0=-0.1), 1.0)
    assert traj_q.sample(0.0).q[0] == pytest.approx(-0.1, abs=1e-15)


def test_gravity_bends_the_path_and_g0_keeps_it_straight():
    init = InitialState(300.0, 3000.0, 0.0, 0.0)
    with_g = simulate(FlightModel(ROCKET, ExponentialAtmosphere()), init, 5.0)
    without = simulate(FlightModel(ROCKET, ExponentialAtmosphere(), gravity=False), init, 5.0)
    assert float(without.altitude(5.0)) == 3000.0
    assert float(with_g.altitude(5.0)) < 3000.0 - 0.3 * 0.5 * 9.80665 * 25.0  # it falls


def test_atmospheres_are_the_physics_core_ones():
    y = np.linspace(0.0, 80000.0, 17)
    atm = ExponentialAtmosphere(1.2, 1.0 / 7200.0)
    np.testing.assert_allclose(
        atm.density(y), exponential_density(y, 1.2, 1.0 / 7200.0), rtol=1e-14
    )
    std = StandardAtmosphere()
    np.testing.assert_allclose(std.density(y), standard_atmosphere(y)[2], rtol=1e-14)
    h = 10.0
    fd = (standard_atmosphere(y + h)[2] - standard_atmosphere(y - h)[2]) / (2 * h)
    np.testing.assert_allclose(std.density_gradient(y), fd, rtol=1e-3)


def test_terminal_events():
    veh_model = FlightModel(PROBE, ExponentialAtmosphere())
    ground = simulate(veh_model, InitialState(300.0, 2000.0, -math.pi / 3, 0.0), 100.0)
    assert ground.stop_reason == "altitude" and float(
        ground.altitude(ground.t_end)
    ) == pytest.approx(0.0, abs=1e-6)
    unstable = FlightModel(dataclasses.replace(ROCKET, Cm_alpha=1.0), ExponentialAtmosphere())
    div = simulate(unstable, InitialState(600.0, 3000.0, 0.3, 0.001), 30.0, max_alpha=0.5)
    assert div.stop_reason == "alpha_limit"
    assert abs(float(div.alpha(div.t_end))) == pytest.approx(0.5, rel=1e-6)
    std = FlightModel(ROCKET, StandardAtmosphere(), ConstantThrust(5e4))
    top = simulate(std, InitialState(2000.0, 80000.0, math.pi / 2 - 0.01, 0.0), 30.0)
    assert top.stop_reason == "atmosphere_top"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"V0": -1.0}, "V0 must be > 0"),
        ({"gamma0": 45.0}, "gamma0 must be within"),
        ({"alpha0": math.nan}, "alpha0 must be finite"),
        ({"q0": 0.1, "alpha_dot0": 0.1}, "q0 or alpha_dot0"),
    ],
)
def test_bad_initial_state_is_rejected(kwargs, match):
    base = {"V0": 300.0, "altitude0": 1000.0, "gamma0": 0.1}
    with pytest.raises(SimulationError, match=match):
        InitialState(**{**base, **kwargs})


def test_bad_simulation_arguments_are_rejected():
    model = FlightModel(ROCKET)
    init = InitialState(300.0, 1000.0, 0.1)
    with pytest.raises(SimulationError, match="duration must be > 0"):
        simulate(model, init, 0.0)
    with pytest.raises(SimulationError, match="pitch kick at 5"):
        simulate(model, init, 2.0, kicks=[PitchKick(5.0, 0.1)])
    with pytest.raises(SimulationError, match="outside"):
        simulate(FlightModel(ROCKET, StandardAtmosphere()), InitialState(300.0, 90000.0, 0.1), 1.0)
    with pytest.raises(SimulationError, match="strictly"):
        ThrustSchedule((0.0, 0.0), (1.0, 2.0))
