"""The unclamped fast path of the general envelope (b(τ), c(τ) as quadratics times e^{l1 τ})
against the kernels' Eq 5 and Eq 6 on the same trajectory (forecast._bc_clamped, which calls
physics.kernels.b_coefficient / c_coefficient), on random states of every thrust case."""

from __future__ import annotations

import math

import numpy as np
from monitor_flights import LIGHT_DAMPED

from pitchstab_ros.monitor import config_from_parameters, forecast
from pitchstab_ros.monitor.estimate import State
from pitchstab_ros.physics import kernels as K  # noqa: N812

VEHICLE = LIGHT_DAMPED


def state(V, Vd, rho, l1, T, Td) -> State:
    st = State()
    st.V, st.V_d, st.V_dd, st.rho, st.l1, st.l2 = V, Vd, 0.0, rho, l1, 0.0
    st.T, st.T_d, st.T_dd, st.y, st.y_d = T, Td, 0.0, 1000.0, 10.0
    return st


def test_fast_b_c_match_the_kernels():
    vk = K.VehicleConstants.of(config_from_parameters(VEHICLE).vehicle)
    grid = forecast.ForecastGrid(10.0, 200)
    rng = np.random.default_rng(7)
    used = 0
    for _ in range(3000):
        T = float(rng.choice([0.0, -50.0, rng.uniform(0.0, 5000.0)]))
        st = state(
            rng.uniform(30.0, 2000.0),
            rng.uniform(-20.0, 30.0),
            math.exp(rng.uniform(-9.0, 0.2)),
            rng.uniform(-0.05, 0.02),
            T,
            float(rng.choice([0.0, rng.uniform(-600.0, 100.0)])),
        )
        rho0 = float(rng.choice([1.5, st.rho * 1.05, math.inf]))
        fast = forecast._bc_unclamped(vk, grid, st, rho0)
        ref = forecast._bc_clamped(vk, grid.tau, st, rho0)
        if fast is None:
            continue
        used += 1
        for got, want in zip(fast, ref, strict=True):
            assert got.shape == want.shape
            np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-13 * np.abs(want).max())
    assert used > 1000  # the fast path is the common case


def test_fast_path_declines_every_clamp():
    vk = K.VehicleConstants.of(config_from_parameters(VEHICLE).vehicle)
    grid = forecast.ForecastGrid(10.0, 200)
    # V below 10 % within the horizon; rising density past the ground's (huge rate: no
    # overflow); thrust running out.
    assert forecast._bc_unclamped(vk, grid, state(100.0, -9.5, 1.0, 0.0, 0.0, 0.0), 1.2) is None
    assert forecast._bc_unclamped(vk, grid, state(100.0, 0.0, 0.5, 1e6, 0.0, 0.0), 1.2) is None
    assert forecast._bc_unclamped(vk, grid, state(100.0, 0.0, 0.5, 0.0, 10.0, -2.0), 1.2) is None
    assert (
        forecast._bc_unclamped(vk, grid, state(100.0, 0.0, 0.5, 0.01, 10.0, 0.0), 1.2) is not None
    )
