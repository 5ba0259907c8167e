"""The tests' shared synthetic flights (``test/flights.py``) and vehicles (``test/vehicles.py``)
against independent answers: the closed form of a coasting straight path, finite differences of
the dense truth, and the product's own vehicle-file loaders."""

import math

import numpy as np
import pytest
from flights import BETA, RHO0, StraightFlight, constant_acceleration_flight, straight_flight
from vehicles import PROBE, VEHICLES_DIR, load_vehicle, vehicle_block, vehicle_params

from pitchstab_ros.monitor import load_params_files
from pitchstab_ros.sim.scenario import load_vehicle_file

SHIPPED = sorted(p.stem for p in VEHICLES_DIR.glob("*.yaml"))


@pytest.mark.parametrize("gamma_deg", [-45.0, 30.0])
def test_coasting_speed_follows_the_closed_form_in_altitude(gamma_deg):
    # g = 0: dV/dy = -rho S C_D V / (2 m sin g0), so
    # ln(V/V0) = rho0 S C_D / (2 m beta sin g0) (exp(-beta y) - exp(-beta y0)).
    v, g0, y0, V0 = PROBE, math.radians(gamma_deg), 60000.0 if gamma_deg < 0 else 2000.0, 3000.0
    f = StraightFlight(v, V0, y0, g0, 20.0)
    s = f.truth(np.linspace(0.0, 20.0, 401))
    k = RHO0 * v.reference_area * v.CD / (2.0 * v.mass * BETA * math.sin(g0))
    want = V0 * np.exp(k * (np.exp(-BETA * s.y) - math.exp(-BETA * y0)))
    assert np.max(np.abs(s.V / want - 1.0)) < 1e-9
    assert s.V[-1] < 0.9 * V0  # the drag has acted


def test_rates_are_the_derivatives_of_the_dense_truth():
    f = StraightFlight(PROBE, 3000.0, 60000.0, math.radians(-45.0), 20.0, thrust=500.0, g=9.8)
    t, h = np.linspace(1.0, 19.0, 37), 1e-3
    s, up, dn = f.truth(t), f.truth(t + h), f.truth(t - h)
    for name, rate in (("V", "V_dot"), ("y", "y_dot"), ("rho", "rho_dot")):
        fd = (getattr(up, name) - getattr(dn, name)) / (2.0 * h)
        assert np.allclose(getattr(s, rate), fd, rtol=1e-6, atol=0.0), name
    assert np.all(s.T == 500.0) and np.all(s.T_dot == 0.0)


def test_level_acceleration_holds_A_with_the_eq8_thrust():
    v, A = load_vehicle("finned_missile"), 20.0
    f = StraightFlight(v, 250.0, 5000.0, 0.0, 10.0, A=A)
    t, h = np.linspace(0.5, 9.5, 19), 1e-3
    s = f.truth(t)
    assert np.allclose(s.V, 250.0 + A * t, rtol=1e-15) and np.all(s.y == 5000.0)
    drag = 0.5 * s.rho * s.V**2 * v.reference_area * v.CD
    assert np.allclose(s.T - drag, v.mass * A, rtol=1e-12)  # T = m A + D (Eq 8)
    fd = (f.truth(t + h).T - f.truth(t - h).T) / (2.0 * h)
    assert np.allclose(s.T_dot, fd, rtol=1e-8)
    with pytest.raises(ValueError, match="level flight"):
        StraightFlight(v, 250.0, 5000.0, 0.1, 10.0, A=A)


def test_grids_are_exact_sample_times():
    fl = straight_flight(PROBE, 3000.0, 60000.0, math.radians(-45.0), 2.0, dt=0.02)
    assert fl.t.size == 101 and fl.t[-1] == 2.0 and fl.t[1] == 0.02
    assert fl.at(1.0)["V"] == float(fl.V[50])
    with pytest.raises(ValueError, match="no truth sample"):
        fl.at(1.001)
    assert (fl.gamma0, fl.rho0, fl.beta) == (math.radians(-45.0), RHO0, BETA)
    acc = constant_acceleration_flight(PROBE, 300.0, 20.0, 3000.0, 1.0, dt=0.1)
    assert np.allclose(acc.V, 300.0 + 20.0 * acc.t, rtol=1e-15) and acc.gamma0 == 0.0


@pytest.mark.parametrize("name", SHIPPED)
def test_vehicle_files_read_as_the_product_reads_them(name):
    assert vehicle_params(name) == load_params_files([VEHICLES_DIR / f"{name}.yaml"])
    vehicle_name, vehicle = load_vehicle_file(name)
    assert load_vehicle(name) == vehicle and vehicle_block(name)["name"] == vehicle_name
